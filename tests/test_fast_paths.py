"""The fast paths of issue 14 against the slow ones they stand in for, in the same process.

* ``ThrowModel.feasible_releases`` skips refining roots far beyond the arm's box: it must return exactly
  the feasible roots of the full ``releases``, in the same order, on goals of every kind (the paper's,
  seeded random releases, the floor cell's deep goals, goals near the reach).
* The phase-plane LP handed to Clarabel directly (``phase_plane.DIRECT_LP``) must give the optimum the
  cvxpy program gives, at every start angle (feasible or not) and on both grids.
"""

from __future__ import annotations

import numpy as np
import pytest

import cell.plan.phase_plane as pp
from cell.model import flight_map, throw_constraints


def goals(model, rng, n=120):
    out = [np.array([0.0, 0.4, np.radians(150.0), v]) for v in np.linspace(-4.0, 3.0, 15)]
    out += [np.array([x, -1.0, np.pi, v]) for x in (-0.7, 0.62, 1.4) for v in np.linspace(-6.0, -1.0, 6)]
    for _ in range(n):
        u = rng.uniform([-1.2, 0.5, 0.12, 0.05], [1.6, 13.0, 0.3, 1.2])
        out.append(flight_map(u, model.d, model.gravity))
    return out


def test_feasible_releases_are_the_feasible_roots_of_the_full_inverse(model):
    rng = np.random.default_rng(21)
    found = 0
    for z in goals(model, rng):
        full = [r for r in model.releases(z) if r.feasible]
        fast = model.feasible_releases(z)
        assert len(fast) == len(full), z
        for a, b in zip(fast, full):
            assert np.max(np.abs(a.u - b.u)) < 1e-12 and a.revolutions == b.revolutions
        found += len(full)
    assert found > 60


@pytest.mark.parametrize("cells", [15, 100])
def test_the_direct_lp_gives_the_cvxpy_optimum(model, cells, monkeypatch):
    root = model.feasible_releases(np.array([0.0, 0.4, np.radians(150.0), 0.0]))[0]
    cons = throw_constraints(model, float(root.u[2]))
    options = pp.PhasePlaneOptions(cells=cells)
    feasible = 0
    for theta0 in np.linspace(-1.0, 1.8, 8):
        got = {}
        for direct in (True, False):
            monkeypatch.setattr(pp, "DIRECT_LP", direct)
            got[direct] = pp.solve_phase_plane(model, root.u, theta0, options, cons)
        a, b = got[True], got[False]
        assert a.status == b.status and a.rounds == b.rounds
        assert a.objective == pytest.approx(b.objective, abs=1e-7 * max(1.0, abs(b.objective)))
        assert np.allclose(a.margins, b.margins, atol=1e-6 * max(1.0, abs(b.objective)))
        feasible += a.smallest > 0
    assert 0 < feasible < 8  # feasible and infeasible starts both
