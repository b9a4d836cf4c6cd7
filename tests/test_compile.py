"""`cell compile`: the paper's sorting and assembly demos as goals, their ẏ windows, and optimal assignment."""

from __future__ import annotations

import itertools
import json
import re

import numpy as np
import pytest

from cell.model import flight_map, wrap_angle
from cell.task import load_layout, load_part, throw_model
from cell.task.compile.assign import assign
from cell.task.geometry.clearance import Motion, sweep
from cell.task.compile.compiler import CompileOptions, flying_pieces
from cell.task.compile.job import load_job
from conftest import ROOT, cell_process, run_cli


def compiled(job: str) -> dict:
    """``cell compile JOB --json`` as a user runs it, in a process of its own."""
    done = cell_process("compile", ROOT / job, "--json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def sort_three():
    return compiled("tasks/sort_three.yaml")


@pytest.fixture(scope="module")
def assemble_ht():
    return compiled("tasks/assemble_ht.yaml")


KEYS = {"order", "part", "resting_pose", "target", "x", "y", "phi", "ydot", "ydot_window", "rule", "clearance_m",
        "bounded_by", "release"}


def reproduces(goal, d) -> float:
    """The release, flown by the model, reproduces the goal: the largest residual."""
    r = goal["release"]
    z = flight_map([r["theta"], r["theta_dot"], r["radius"], r["flight_time"]], d, 9.81)
    res = z - [goal["x"], goal["y"], goal["phi"], goal["ydot"]]
    res[2] = wrap_angle(res[2])
    return float(np.max(np.abs(res)))


def model_for(part_file, pose):
    return throw_model(load_layout(), load_part(ROOT / part_file), pose)


@pytest.mark.slow
def test_sort_three_is_figure_10(sort_three):
    goals = sort_three["goals"]
    assert sort_three["job"] == "sort_three" and sort_three["feasible"] is True
    assert [g["order"] for g in goals] == [1, 2, 3] and all(KEYS <= set(g) for g in goals)
    assert [g["target"] for g in goals] == ["pallet_A[0]", "pallet_B[0]", "pallet_C[0]"]
    first, second, third = goals
    # the first at the apex
    assert first["rule"] == "apex" and first["ydot"] == 0.0
    assert (first["x"], first["y"], np.degrees(first["phi"])) == pytest.approx((0.0, 0.4, 150.0), abs=1e-6)
    # the second descending
    assert second["ydot"] < 0
    # the third inside a window bounded below by one pallet and above by the other
    lo_name, hi_name = third["bounded_by"]
    assert {p for p in ("pallet_A", "pallet_B") if p in lo_name} ^ {p for p in ("pallet_A", "pallet_B") if p in hi_name} \
        == {"pallet_A", "pallet_B"}
    [lo, hi] = next(w for w in third["ydot_window"] if w[0] <= third["ydot"] <= w[1])
    assert lo < third["ydot"] < hi
    arm = next(w for w in third["arm_ydot_window"] if w[0] <= third["ydot"] <= w[1])
    assert arm[0] < lo - 0.01 and hi + 0.01 < arm[1]  # the pallets bound it, well inside what the arm can do
    d = model_for("parts/block.yaml", "flat").d
    for g in goals:
        assert g["feasible"] and g["clearance_m"] >= 0 and g["target_clearance_m"] >= 0
        assert reproduces(g, d) < 1e-6


def not_bounded_as_named(job, goal: dict, bodies) -> list[tuple[float, str]]:
    """(ẏ, body) just outside each end of the goal's chosen window where the flight of the release the planner
    would use is NOT closest to the body that end names, or is clear of it by more than the compiler's probe
    tolerance (a window keeps only flights certified clear at that tolerance). Empty: ``bounded_by`` is right."""
    model = model_for("parts/block.yaml", "flat")
    [lo, hi] = next(w for w in goal["ydot_window"] if w[0] <= goal["ydot"] <= w[1])
    wrong = []
    for ydot, name in ((lo - 0.01, goal["bounded_by"][0]), (hi + 0.01, goal["bounded_by"][1])):
        [root] = [r for r in model.releases([goal["x"], goal["y"], goal["phi"], ydot]) if r.feasible]
        got = sweep(flying_pieces(job.parts["block"], "flat"), Motion.flight(root.u, model.d, 9.81), bodies)
        if got.bounding.name != name or got.bounding.slack >= CompileOptions().probe_tol:
            wrong.append((ydot, name))
    return wrong


@pytest.mark.slow
def test_third_window_edges_are_the_named_pallets(sort_three):
    """Just outside each end of the third window, the flight hits the body that end names — the whole claim of bounded_by."""
    job = load_job(ROOT / "tasks/sort_three.yaml")
    third = sort_three["goals"][2]
    assert not_bounded_as_named(job, third, _bodies_of_third(job)) == []
    names = {b["name"] for b in third["bodies"]}
    assert {"block in pallet_A[0]", "block in pallet_B[0]"} <= names  # the parts placed before are obstacles
    assert not any(b["name"].startswith("block in") for b in sort_three["goals"][0]["bodies"])


def _bodies_of_third(job):
    from cell.task.geometry.scene import Placed, held_in

    block = job.parts["block"]
    placed = [Placed(f"block in {n.name}", block, held_in(block, n, n.name).X_WF, n.R_NP) for n in job.scene.nests[:2]]
    return job.scene.bodies(job.margin, job.scene.nests[2], placed)


@pytest.mark.slow
def test_assemble_ht_steepest_insertions(assemble_ht):
    goals = assemble_ht["goals"]
    assert [g["target"] for g in goals] == ["h_on_t", "t_into_h"] and [g["part"] for g in goals] == ["h_part", "t_part"]
    for g, part, pose in zip(goals, ("parts/h_part.yaml", "parts/t_part.yaml"), ("upright", "inverted")):
        assert g["feasible"] and g["rule"] == "vertical" and g["ydot"] < 0
        # the steep side of its window is the arm's own limit, and the chosen ẏ sits at it
        assert g["bounded_by"][0] == "arm"
        arm_lo = min(w[0] for w in g["arm_ydot_window"])
        [lo, _] = next(w for w in g["ydot_window"] if w[0] <= g["ydot"] <= w[1])
        assert lo == pytest.approx(arm_lo, abs=1e-9) and g["ydot"] - lo <= 0.01 + 1e-9
        assert g["approach_deg"] > 80
        assert reproduces(g, model_for(part, pose).d) < 1e-6
        # no other ẏ of any window comes down more steeply
        model = model_for(part, pose)
        for w in g["ydot_window"]:
            for v in np.linspace(w[0], w[1], 7):
                for r in model.releases([g["x"], g["y"], g["phi"], v]):
                    if r.feasible:
                        vx = Motion.flight(r.u, model.d, 9.81).v0[0]
                        assert np.degrees(np.arctan2(-v, abs(vx))) <= g["approach_deg"] + 0.3
    h, t = goals
    assert t["y"] > h["y"] and t["x"] == pytest.approx(h["x"])  # the T goes on top of the H
    assert "h_on_t" in {b["name"] for b in t["bodies"]} and "inverted_t" in {b["name"] for b in h["bodies"]}


@pytest.mark.slow
def test_paper_throw_plans_the_paper_goal():
    [g] = compiled("tasks/paper_throw.yaml")["goals"]
    assert (g["x"], g["y"], np.degrees(g["phi"]), g["ydot"]) == pytest.approx((0.0, 0.4, 150.0, 0.0), abs=1e-6)
    assert g["release"]["theta"] == pytest.approx(0.346, abs=0.01) and g["release"]["theta_dot"] == pytest.approx(9.28, abs=0.15)


@pytest.mark.slow
def test_a_goal_without_a_throw_exits_1(tmp_path, capsys):
    """ẏ = 2.5 m/s into pallet_A: exit 1, and the table and stderr say the window it lies outside — the paper
    throw's own window, whose ends are where its flight starts to hit what they name."""
    for f in ("layouts/paper_cell.yaml", "parts/block.yaml", "parts/meshes/block.obj", "parts/t_part.yaml",
              "parts/meshes/t_part.obj"):
        (tmp_path / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f).write_text((ROOT / f).read_text())
    (tmp_path / "tasks").mkdir()
    job = tmp_path / "tasks" / "too_fast.yaml"
    job.write_text((ROOT / "tasks/paper_throw.yaml").read_text().replace("ydot: apex", "ydot_mps: 2.5"))
    code, out, err = run_cli(capsys, "compile", job)
    assert code == 1
    m = re.search(r"NO THROW: ẏ = 2.5 m/s lies outside the feasible, clear window\(s\) \[(-?[0-9.]+), (-?[0-9.]+)\] m/s", out)
    assert m, out
    assert "throw 1 (block to pallet_A[0]): ẏ = 2.5 m/s lies outside" in err and err.count("\n") == 1
    [paper] = compiled("tasks/paper_throw.yaml")["goals"]
    [[lo, hi]] = paper["ydot_window"]
    assert (float(m.group(1)), float(m.group(2))) == (round(lo, 3), round(hi, 3)) and lo < 0.0 < hi < 2.5
    paper_job = load_job(ROOT / "tasks/paper_throw.yaml")
    assert not_bounded_as_named(paper_job, paper, paper_job.scene.bodies(paper_job.margin, paper_job.scene.nests[0])) == []


# --------------------------------------------------------------------------- assignment


def best_by_brute_force(scores):
    """(parts placed, weakest score, sum) of the best of every way to give parts distinct nests (or none)."""
    n, m = scores.shape
    best = None
    for cols in itertools.product([None, *range(m)], repeat=n):
        taken = [c for c in cols if c is not None]
        if len(taken) != len(set(taken)) or any(c is not None and not np.isfinite(scores[r, c]) for r, c in enumerate(cols)):
            continue
        vals = [scores[r, c] for r, c in enumerate(cols) if c is not None]
        key = (len(vals), min(vals) if vals else np.inf, sum(vals))
        if best is None or key[0] > best[0] or (key[0] == best[0] and (key[1], key[2]) > (best[1], best[2])):
            best = key
    return best


def test_assign_is_optimal_against_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n, m = rng.integers(1, 5), rng.integers(1, 5)
        scores = np.round(rng.uniform(0, 1, (n, m)), 2)
        scores[rng.uniform(size=(n, m)) < 0.35] = -np.inf
        got = assign(scores)
        vals = [scores[r, c] for r, c in enumerate(got) if c is not None]
        assert all(np.isfinite(vals)) and len({c for c in got if c is not None}) == len(vals)
        n_, lo, total = best_by_brute_force(scores)
        assert len(vals) == n_ and (not vals or (min(vals) == pytest.approx(lo) and sum(vals) == pytest.approx(total)))


def test_assign_is_not_first_come():
    # the first part could take nest 0, but only it can take nest 1: first come, first served would strand the second
    scores = np.array([[0.9, 0.2], [0.5, -np.inf]])
    assert assign(scores) == (1, 0)
    # equal scores: arrival order follows nest order
    assert assign(np.ones((3, 3))) == (0, 1, 2)


def test_sorting_assigns_then_throws_in_order_with_placed_parts_as_obstacles(monkeypatch):
    """The sorting loop with the planner stubbed out: optimal assignment, earlier parts as obstacles, re-assignment."""
    import cell.task.compile.compiler as C

    job = load_job(ROOT / "tasks/sort_three.yaml")
    nests = ("pallet_A[0]", "pallet_B[0]", "pallet_C[0]")
    table = {"pallet_A[0]": [0.5, 0.9, 0.8], "pallet_B[0]": [0.4, 0.8, 0.6], "pallet_C[0]": [0.3, -np.inf, -np.inf]}
    scores = np.array([[table[n][a] for n in nests] for a in range(3)])
    calls = []

    def fake_solve(ctx, order, arrival, part, placed, bodies, rule):
        names = {b.name for b in bodies}
        calls.append((order, placed.name, names))
        blocked = order == 3 and placed.name == "pallet_A[0]" and "block in pallet_B[0]" in names
        return C.ThrowGoal(order=order, part=part.name, resting_pose=arrival.pose, target=placed.name, rule=str(rule),
                           x=0.0, y=0.0, phi=0.0, ydot=0.0, windows=(), arm_windows=(), clearance=None, plan=None,
                           reason="blocked by block in pallet_B[0]" if blocked else None)

    monkeypatch.setattr(C, "_score", lambda ctx, arrival, nest, rule, cache, hints=None: table[nest.name][arrival.where[-1]])
    monkeypatch.setattr(C, "solve_goal", fake_solve)
    goals = C._sort(C._Context(job, C.CompileOptions(workers=1)))  # (here, where the stubs are: no throw solved ahead)
    # first come, first served would give the first block pallet_A and strand it: the best assignment gives it pallet_C,
    # and the weakest throw of the other two as strong as can be (0.8 and 0.8, not 0.9 and 0.6)
    assert assign(scores) == (2, 1, 0)
    assert [c[1] for c in calls[:3]] == ["pallet_C[0]", "pallet_B[0]", "pallet_A[0]"]
    # the third throw, into pallet_A, is blocked by the part in pallet_B: that pair is struck, the job assigned again
    assert [g.target for g in goals] == ["pallet_C[0]", "pallet_A[0]", "pallet_B[0]"] and all(g.feasible for g in goals)
    # every throw sees the parts placed before it, and only those; the restart solves again only the throws whose
    # cell changed (the first, into pallet_C with nothing placed, is the same throw: reused, not solved twice)
    assert [(c[0], c[1]) for c in calls] == [(1, "pallet_C[0]"), (2, "pallet_B[0]"), (3, "pallet_A[0]"),
                                             (2, "pallet_A[0]"), (3, "pallet_B[0]")]
    assert not any(n.startswith("block in") for n in calls[0][2])
    assert {n for n in calls[3][2] if n.startswith("block in")} == {"block in pallet_C[0]"}
    assert {n for n in calls[4][2] if n.startswith("block in")} == {"block in pallet_C[0]", "block in pallet_A[0]"}
    assert [g.order for g in goals] == [1, 2, 3]
