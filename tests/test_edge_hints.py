"""Window edges looked for where they are expected, and throws solved ahead: the same compile, less work.

A pallet's nests differ by a pitch, so their ẏ windows' edges lie close together: the compiler scores a nest
between two others after them and starts each edge's bisection where their edges put it
(:func:`cell.model.bisection.bisect_edge` with a ``guess``), and solves the assignment's throws on its
workers before the throws in order look them up. Neither may change what the compile says.
"""

from __future__ import annotations

import random
import sys

import numpy as np
import pytest

from cell.model.bisection import bisect_edge
from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))


def test_a_guided_bisection_gives_the_plain_answer_with_fewer_calls():
    """On any interval edge the guided search returns the plain bisection's two lattice points, bit for bit;
    from a guess in the right cell it needs two calls where the plain one halves eight times."""
    rng = random.Random(3)
    calls = {"plain": 0, "near": 0, "any": 0}
    for _ in range(3000):
        lo = round(rng.uniform(-6, 6) / 0.2) * 0.2
        step = rng.choice([0.2, -0.2, 0.05, -0.05])
        v_out, v_in = lo, lo + step  # outside at v_out, inside at v_in, in either direction
        edge = rng.uniform(min(v_out, v_in), max(v_out, v_in))
        tol = rng.choice([1e-3, 5e-4])

        def inside(v, kind):
            calls[kind] += 1
            return v >= edge if v_in > v_out else v <= edge

        plain = bisect_edge(lambda v: inside(v, "plain"), v_out, v_in, tol)
        near = bisect_edge(lambda v: inside(v, "near"), v_out, v_in, tol, guess=edge + rng.gauss(0, 1e-5))
        anywhere = bisect_edge(lambda v: inside(v, "any"), v_out, v_in, tol, guess=rng.uniform(-7, 7))
        assert near == plain and anywhere == plain
    assert calls["near"] <= 0.4 * calls["plain"]
    # steps (the flight-time edges) or no tolerance: the plain bisection, whatever the guess
    assert bisect_edge(lambda v: v > 0.3, 0.0, 1.0, steps=5, guess=0.3) == bisect_edge(lambda v: v > 0.3, 0.0, 1.0, steps=5)


@pytest.fixture(scope="module")
def floor_job(tmp_path_factory):
    """Three blocks into one pallet of three nests on the floor (the 27-block job's cell, one pallet of it)."""
    from bench_run import write_project

    from cell.task.compile.job import load_job

    return load_job(write_project(tmp_path_factory.mktemp("floor"), 3, [("floor_0", -730.0)]))


def _summary(compiled):
    return [(g.target, g.ydot, g.windows, g.arm_windows) for g in compiled.goals]


@pytest.mark.slow
def test_neighbours_hints_and_throws_solved_ahead_leave_the_compile_as_it_is(floor_job, monkeypatch):
    import cell.plan.windows as windows
    import cell.task.compile.compiler as C
    from cell.plan import reset_caches

    asked = []
    feasible_at = windows.feasible_at
    monkeypatch.setattr(windows, "feasible_at", lambda *a: asked.append(a[4]) or feasible_at(*a))

    reach = C.NEIGHBOUR_M

    def compile_(workers: int, hints: bool):
        monkeypatch.setattr(C, "NEIGHBOUR_M", reach if hints else 0.0)
        asked.clear()
        reset_caches()
        return C.compile_job(floor_job, C.CompileOptions(workers=workers)), len(asked)

    plain, plain_calls = compile_(1, hints=False)
    hinted, hinted_calls = compile_(1, hints=True)
    ahead, _ = compile_(2, hints=True)
    assert plain.feasible and len(plain.goals) == 3
    # the middle nest's windows found from its neighbours' edges: the same windows to the bit, fewer feasibility tests
    assert _summary(hinted) == _summary(plain) and hinted_calls < plain_calls
    # the throws solved ahead on two workers, as the throws in order would have solved them
    assert _summary(ahead) == _summary(plain)
    for a, b in zip(ahead.goals, plain.goals):
        assert a.plan.objective == pytest.approx(b.plan.objective, abs=1e-9)
        assert a.clearance.slack == pytest.approx(b.clearance.slack, abs=1e-9)
    assert np.isfinite([g.plan.objective for g in ahead.goals]).all()
