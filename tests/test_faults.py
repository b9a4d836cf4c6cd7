"""Faults in the loop: each one injected, the learning or the run goes on, and the summary and the log name it.

Truth is independent of what is tested: analytic parabolas and the plant's own
record for the camera, plants with known maps for the learner, the part's
distance from the pivot for the grasp, and the injected faults themselves.
"""

from __future__ import annotations

import dataclasses
import json

import jsonschema
import numpy as np
import pytest

from cell.learn import LearnOptions, StopReason, learn
from cell.learn import issues as K
from cell.learn.faults import FaultyPlanner, InjectedPlannerError, PlannerFault, with_faults
from cell.log.read import iter_log
from cell.plan import PlanStatus
from cell.plan.planner import plan, raised, timed_out
from cell.sim.camera import Frames, fit_ballistic, observe, project_markers, with_outliers

from conftest import PAPER_GOAL, ROOT, hand_model
from fakes import BIAS, AffinePlant, fake_plan

PAPER_JOB = ROOT / "tasks" / "paper_throw.yaml"


def kinds(trial) -> list[str]:
    return [i.kind for i in trial.issues]


# --------------------------------------------------------------------------- 1. the planner fails or runs out of time


def test_the_convex_planner_stops_at_its_time_limit():
    model = hand_model()
    out_of_time = plan(model, PAPER_GOAL, time_limit_s=0.0)  # checked before the first solve: always out of time
    assert out_of_time.status is PlanStatus.SOLVER_FAILED and not out_of_time.feasible and timed_out(out_of_time)
    assert "planning time limit of 0 s" in out_of_time.reason
    generous, unlimited = plan(model, PAPER_GOAL, time_limit_s=600.0), plan(model, PAPER_GOAL)
    assert generous.feasible and not timed_out(generous)
    # the same plan (to the last bits a warm program cache leaves, 3e-16 s of release time)
    assert generous.objective == pytest.approx(unlimited.objective, abs=1e-12)
    np.testing.assert_allclose(dataclasses.astuple(generous.release), dataclasses.astuple(unlimited.release), rtol=0, atol=1e-12)


class _BrokenModel:
    """A model whose flight inverse raises: a bug inside the planner, as the planner sees it."""

    def releases(self, goal):
        raise ZeroDivisionError("a solver bug")

    feasible_releases = releases


def test_a_planner_that_raises_gives_a_failed_plan_not_an_exception():
    result = plan(_BrokenModel(), PAPER_GOAL)
    assert result.status is PlanStatus.SOLVER_FAILED and raised(result) and not timed_out(result)
    assert "ZeroDivisionError: a solver bug" in result.reason


def test_a_planner_exception_while_learning_is_a_failed_trial():
    calls = []

    def planner(model, z):
        calls.append(z.copy())
        return fake_plan(model, z)

    run = learn(hand_model(), PAPER_GOAL, AffinePlant(), FaultyPlanner(planner, [PlannerFault(call=2)]))
    assert not run.converged and len(run.trials) == 2
    first, failed = run.trials
    assert first.error_measured is not None and kinds(first) == []
    assert failed.observation is None and kinds(failed) == [K.PLANNER_ERROR]
    assert failed.plan.status is PlanStatus.SOLVER_FAILED and "InjectedPlannerError" in failed.plan.reason
    assert run.reason.startswith("cannot plan the virtual goal: the planner raised InjectedPlannerError")
    assert len(calls) == 1  # the fault replaced call 2; no step halving was tried on a broken planner
    # the goal itself
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(), FaultyPlanner(fake_plan, [PlannerFault(call=1)]))
    assert len(run.trials) == 1 and run.reason.startswith("cannot plan the goal: the planner raised")


def test_an_injected_timeout_is_reported_as_one():
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(), with_faults(fake_plan, [PlannerFault(call=3, kind="timeout", goal=1)], goal=1))
    assert [kinds(t) for t in run.trials] == [[], [], [K.PLANNER_TIMEOUT]]
    assert timed_out(run.trials[-1].plan) and "planning time limit" in run.reason
    assert with_faults(fake_plan, [PlannerFault(call=1, goal=2)], goal=1) is fake_plan  # a fault for another goal
    with pytest.raises(ValueError):
        PlannerFault(call=1, kind="hang")


# --------------------------------------------------------------------------- 2. a virtual goal out of reach


def test_an_unreachable_virtual_goal_halves_the_step_and_says_so():
    y_limit = PAPER_GOAL[1] + 0.002
    reachable = lambda model, z: fake_plan(model, z, feasible=z[1] <= y_limit)  # noqa: E731
    # the plant throws 8 mm short: eq (27) asks for 8 mm more than the planner can reach, then less
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(bias=[0.0, -0.008, 0.0, 0.0]), reachable, LearnOptions(max_trials=4))
    second = run.trials[1]
    assert kinds(second) == [K.VIRTUAL_GOAL_UNREACHABLE] and "step halved 2×" in second.issues[0].detail
    assert second.virtual_goal[1] == pytest.approx(y_limit, abs=1e-12) and second.observation is not None  # 8 mm / 4
    # when halving cannot reach it either, learning stops with the planner's reason
    never = lambda model, z: fake_plan(model, z, feasible=np.allclose(z, PAPER_GOAL))  # noqa: E731
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(), never, LearnOptions(backtracks=2))
    last = run.trials[-1]
    assert kinds(last) == [K.VIRTUAL_GOAL_UNREACHABLE, K.PLAN_FAILED] and "and still is" in last.issues[0].detail
    assert run.reason == "cannot plan the virtual goal: out of reach"


# --------------------------------------------------------------------------- 5. divergence


def test_learning_that_diverges_stops_and_keeps_the_best_trial():
    from cell.run.orchestrate import _production_trial

    # a plant that answers each step by missing further (its response has the wrong sign)
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(slope=-1.0), fake_plan, LearnOptions(max_trials=10))
    ratios = [t.error_measured.ratio(run.options.tolerance) for t in run.trials]
    assert run.diverged and run.reason.startswith("diverged: the measured error grew on 2 trials in a row")
    assert len(run.trials) == 3 and ratios[0] < ratios[1] < ratios[2]  # stopped at once, not after 10 throws
    assert kinds(run.trials[-1]) == [K.DIVERGED] and "best" in run.trials[-1].issues[0].detail
    assert _production_trial(run).index == 1  # the best trial is the one thrown
    # an overshooting plant (error grows once, the halved gain then converges) is not divergence
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(slope=2.5), fake_plan, LearnOptions(max_trials=20))
    assert run.converged and not any(K.DIVERGED in kinds(t) for t in run.trials)


def test_a_lost_grasp_is_kept_for_eq_27_but_never_counted_as_on_target():
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(grasp="slipped"), fake_plan, LearnOptions(max_trials=4, grasp_lost_after=5))
    assert not run.converged and len(run.trials) == 4
    np.testing.assert_allclose(run.trials[1].virtual_goal, PAPER_GOAL - BIAS)  # the step was taken from it
    assert all("not counted as on target" in t.note and not t.clean for t in run.trials)
    assert "grasp was lost in trials 1, 2, 3, 4" in run.reason
    # by default learning stops once the grasp gave way twice in a row: no virtual goal learns a throw it does not hold
    run = learn(hand_model(), PAPER_GOAL, AffinePlant(grasp="slipped"), fake_plan, LearnOptions(max_trials=4))
    assert run.stop is StopReason.GRASP_LOST and len(run.trials) == 2 and "2 trials in a row (slipped)" in run.reason
    np.testing.assert_allclose(run.trials[1].virtual_goal, PAPER_GOAL - BIAS)


# --------------------------------------------------------------------------- 3. the camera: drops and outliers

G = 9.81
LAYOUT = np.array([[-0.025, 0.01], [0.025, 0.01], [0.025, -0.01], [-0.025, -0.01]])
START = np.array([0.20, 0.15, 0.40, -0.9, 2.4, 9.3])
T_F = 0.245


def parabola(t):
    x0, y0, p0, vx, vy, w = START
    return np.column_stack([x0 + vx * t, y0 + vy * t - 0.5 * G * t**2, p0 + w * t])


def z_true():
    x, y, p = parabola(np.array([T_F]))[0]
    return np.array([x, y, p, START[4] - G * T_F])


def test_the_robust_fit_sees_through_ten_percent_gross_outliers():
    """10 % of the markers 20 mm off: the robust fit stays within 4σ of the truth, ordinary least squares does not."""
    worst_robust, best_ols = 0.0, np.inf
    for seed in range(12):
        rng = np.random.default_rng(seed)
        t = np.arange(0.030, T_F + 1e-9, 0.001)
        t = t[rng.random(t.size) >= 0.05]
        pose = parabola(t)
        clean = project_markers(pose[:, :2], pose[:, 2], LAYOUT) + rng.normal(0.0, 1e-4, (t.size, 4, 2))
        seen = with_outliers(clean, 0.1, 0.02, rng)
        injected = np.linalg.norm(seen - clean, axis=-1) > 0
        frames = Frames(t, seen, LAYOUT)
        robust, ols = fit_ballistic(frames, T_F), fit_ballistic(frames, T_F, robust=False)
        sigma = fit_ballistic(Frames(t, clean, LAYOUT), T_F).z_std  # what the camera resolves without outliers
        assert robust.ok and robust.outliers == injected.sum() and np.array_equal(robust.rejected, injected)
        assert robust.noise == pytest.approx(1e-4, rel=0.15)
        worst_robust = max(worst_robust, np.max(np.abs(robust.z - z_true()) / sigma))
        best_ols = min(best_ols, np.max(np.abs(ols.z - z_true()) / sigma))
        assert np.all(robust.z_std < 1.2 * sigma)  # rejecting 10 % costs ~5 % of precision
    assert worst_robust < 4.0 and best_ols > 10.0, (worst_robust, best_ols)


def test_without_outliers_the_robust_fit_is_ordinary_least_squares():
    rng = np.random.default_rng(3)
    t = np.arange(0.030, T_F + 1e-9, 0.001)
    pose = parabola(t)
    frames = Frames(t, project_markers(pose[:, :2], pose[:, 2], LAYOUT) + rng.normal(0.0, 2e-4, (t.size, 4, 2)), LAYOUT)
    robust, ols = fit_ballistic(frames, T_F), fit_ballistic(frames, T_F, robust=False)
    assert robust.outliers == 0 and not robust.rejected.any()
    np.testing.assert_allclose(robust.z, ols.z, rtol=0, atol=1e-12)
    np.testing.assert_allclose(robust.z_std, ols.z_std, rtol=1e-9)


def test_a_flight_that_stops_being_free_is_cut_not_counted_as_outliers():
    """The part hits something 20 ms before the flight time (it stops dead): those frames are left out whole."""
    rng = np.random.default_rng(5)
    t = np.arange(0.030, T_F + 1e-9, 0.001)
    pose = parabola(t)
    hit = t > T_F - 0.020
    pose[hit] = parabola(np.array([T_F - 0.020]))[0]
    seen = project_markers(pose[:, :2], pose[:, 2], LAYOUT) + rng.normal(0.0, 1e-4, (t.size, 4, 2))
    fit = fit_ballistic(Frames(t, seen, LAYOUT), T_F)
    # the first frames after the hit are still within a few σ of the free flight (it departs with the time since)
    assert hit.sum() - 3 <= fit.disturbed_frames <= hit.sum() and 0 <= fit.disturbed_from - t[hit][0] <= 0.003
    assert fit.outliers <= 4
    assert np.all(np.abs(fit.z - z_true()) < 4 * fit.z_std)  # the free flight, extrapolated to the flight time
    ols = fit_ballistic(Frames(t, seen, LAYOUT), T_F, robust=False)
    assert np.max(np.abs(ols.z - z_true()) / fit.z_std) > 10


@pytest.fixture(scope="module")
def paper_throw_record(paper_trial):
    result, record = paper_trial
    return record, result.release.flight_time


def seen_truth(z, spec):
    """The true z as a parabola through the positions shows it: PyBullet's semi-implicit Euler moves each step
    with the velocity at its end, so the positions' slope is the recorded ẏ less ½ g Δt (2.5 mm/s)."""
    return np.asarray(z, float) - [0.0, 0.0, 0.0, 0.5 * spec.gravity * spec.sim.time_step]


def test_outliers_on_the_plant_camera(paper_cell, paper_throw_record):
    """The layout's camera with 10 % outliers, on a real throw: measured z within a few σ of the record's truth."""
    spec, body = paper_cell.spec, paper_cell.body
    record, t_f = paper_throw_record
    camera = dataclasses.replace(spec.camera, outlier_probability=0.1, outlier=0.02)
    truth = record.goal_state(t_f)
    for seed in range(3):
        frames = observe(record, body, camera, t_f, np.random.default_rng(seed))
        robust, ols = fit_ballistic(frames, t_f), fit_ballistic(frames, t_f, robust=False)
        wrap = lambda e: np.array([e[0], e[1], (e[2] + np.pi) % (2 * np.pi) - np.pi, e[3]])  # noqa: E731 (φ mod 2π)
        assert 0.06 * frames.markers < robust.outliers < 0.14 * frames.markers
        assert np.all(np.abs(wrap(robust.z - seen_truth(truth, spec))) < 4 * robust.z_std)
        assert np.max(np.abs(wrap(ols.z - seen_truth(truth, spec))) / robust.z_std) > 10
    # 0 (the default) draws nothing more: the frames are the camera's as they always were
    a = observe(record, body, spec.camera, t_f, np.random.default_rng(7))
    b = observe(record, body, dataclasses.replace(spec.camera, outlier=0.5), t_f, np.random.default_rng(7))
    assert np.array_equal(a.points, b.points)


def test_frame_drops_are_counted_and_too_many_end_learning_not_the_run(paper_cell):
    from cell.run.sim_thrower import SimThrower
    from cell.sim.plant import Plant

    model, spec, body = paper_cell.model, paper_cell.spec, paper_cell.body
    lossy = dataclasses.replace(spec, camera=dataclasses.replace(spec.camera, drop_probability=0.5))
    with Plant(lossy, body) as plant:
        run = learn(model, PAPER_GOAL, SimThrower(plant, model, 0), options=LearnOptions(max_trials=1))
    (trial,) = run.trials
    camera = trial.observation.details["camera"]
    window = camera["frames"] + camera["dropped"]
    assert 0.4 * window < camera["dropped"] < 0.6 * window  # independent: half the frames of the window
    assert kinds(trial) == [K.FRAMES_DROPPED] and trial.error_measured is not None  # still measured
    blind = dataclasses.replace(spec, camera=dataclasses.replace(spec.camera, drop_probability=0.995))
    with Plant(blind, body) as plant:
        run = learn(model, PAPER_GOAL, SimThrower(plant, model, 0), options=LearnOptions(max_trials=3))
    assert len(run.trials) == 1 and K.NO_MEASUREMENT in kinds(run.trials[0]) and "no measurement" in run.reason


# --------------------------------------------------------------------------- 4. the part slips on the arm


def _radius_change(record) -> float:
    """How far the part's CoM moved toward or away from the pivot between the motion start and the release [m].

    A part held on the arm keeps its distance from the pivot; this reads the plant's
    record directly, not the grasp classifier.
    """
    r = np.hypot(record.state[:, 0], record.state[:, 1])
    start = int(np.searchsorted(record.t, record.motion_start))
    return float(np.max(np.abs(r[start:record.release_index] - r[start])))


def test_a_part_slipping_on_the_arm_is_reported_per_trial(paper_cell):
    from cell.run.sim_thrower import SimThrower
    from cell.sim.plant import Plant

    model, spec, body = paper_cell.model, paper_cell.spec, paper_cell.body
    slippery = dataclasses.replace(spec, contact=dataclasses.replace(spec.contact, plate_friction=0.5))
    with Plant(slippery, body) as plant:
        thrower = SimThrower(plant, model, 0)
        run = learn(model, PAPER_GOAL, thrower, options=LearnOptions(max_trials=2))
    thrown = [t for t in run.trials if t.observation is not None]
    assert thrown and not run.converged
    for trial, record in zip(thrown, (t.record for t in thrower.thrown)):
        assert _radius_change(record) > 0.5e-3  # the truth: it slid along the arm before the release
        assert K.GRASP_LOST in kinds(trial) and trial.observation.grasp == "slipped"
        assert "grasp lost before release (slipped)" in trial.note and not trial.clean
        assert trial.observation.details["issues"][0]["kind"] == K.GRASP_LOST  # in `cell throw --json` too
    # the layout's rubber-lined plate holds it: no such report
    with Plant(spec, body) as plant:
        thrower = SimThrower(plant, model, 0)
        run = learn(model, PAPER_GOAL, thrower, options=LearnOptions(max_trials=1))
    assert _radius_change(thrower.thrown[0].record) < 0.5e-3 and kinds(run.trials[0]) == []


# --------------------------------------------------------------------------- in a job: the outcome and the log


def _events(messages) -> list[str]:
    return [e.message for e in messages.get("/events", [])]


@pytest.fixture(scope="module")
def paper_job():
    from cell.task.compile.compiler import compile_job
    from cell.task.compile.job import load_job

    from cell.sim.settings import plant_spec

    job = load_job(PAPER_JOB)
    return job, compile_job(job), plant_spec(job.layout)


def _job_run(paper_job, tmp_path, name, spec_change=None, **options):
    """The compiled paper job run on the plant (changed by ``spec_change``), logged; (outcome, messages by topic)."""
    from cell.log import McapLog
    from cell.run.emit import RunLogger
    from cell.run.orchestrate import JobRun, RunOptions

    job, compiled, spec = paper_job
    spec = spec_change(spec) if spec_change else spec
    out = tmp_path / f"{name}.mcap"
    with McapLog(out) as log:
        run = JobRun(job, compiled, RunLogger(log, spec, images=False), RunOptions(images=False, **options), spec=spec)
        (outcome,) = run.run()
    return outcome, _by_topic(out)


def _by_topic(path) -> dict[str, list]:
    """Every message of a log by topic, each JSON payload checked against the JSON Schema its channel carries."""
    from mcap.reader import make_reader

    validators: dict[int, jsonschema.Draft202012Validator] = {}
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if channel.message_encoding == "json":
                if schema.id not in validators:
                    validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
                validators[schema.id].validate(json.loads(message.data))
    out: dict[str, list] = {}
    for m in iter_log(path):
        out.setdefault(m.topic, []).append(m.message)
    return out


@pytest.mark.slow
def test_camera_outliers_in_a_job_are_rejected_and_reported(paper_job, tmp_path):
    outlying = lambda s: dataclasses.replace(s, camera=dataclasses.replace(s.camera, outlier_probability=0.1))  # noqa: E731
    outcome, log = _job_run(paper_job, tmp_path, "outliers", outlying)
    assert outcome.success and outcome.learned  # learned as with a clean camera
    assert {f["kind"] for f in outcome.faults} == {K.CAMERA_OUTLIERS}
    assert outcome.details["camera"]["outliers"] > 0.06 * outcome.details["camera"]["markers"]
    spec = paper_job[2]
    for fit in log["/camera/fit"]:  # learning trials and the production throw: measured within a few σ of the truth
        assert fit["outliers"] > 0 and fit["markers"] > fit["outliers"]
        true = seen_truth([fit["true"][k] for k in ("x", "y", "phi", "ydot")], spec)
        for i, k in enumerate(("x", "y", "ydot")):
            assert abs(fit["measured"][k] - true[[0, 1, 3][i]]) < 5 * fit["measured_std"][k]
    assert all(t["camera"]["outliers"] > 0 and t["issues"][0]["kind"] == K.CAMERA_OUTLIERS for t in log["/learning"])
    rejected = sum(len(f["outliers"]) for f in log["/camera/markers"])  # per frame: every marker the fit left out
    assert rejected == sum(f["outliers"] + 4 * f["disturbed_frames"] for f in log["/camera/fit"])
    assert any(K.CAMERA_OUTLIERS in e for e in _events(log))


@pytest.mark.slow
def test_a_slipping_part_in_a_job_is_a_reported_fault(paper_job, tmp_path):
    # 0.6: the plate still holds the part at the load pose (tan 30° = 0.58; at 0.5 it slides onto the outer stopper and
    # is misloaded), but not under the carry and the throw, planned for the arm's 1.2
    slippery = lambda s: dataclasses.replace(s, contact=dataclasses.replace(s.contact, plate_friction=0.6))  # noqa: E731
    outcome, log = _job_run(paper_job, tmp_path, "slip", slippery, max_trials=3)
    kinds_seen = [f["kind"] for f in outcome.faults]
    assert K.GRASP_LOST in kinds_seen and not outcome.learned
    # every trial slipped and ended far off: the part is not thrown into the cell at all (it would miss its nest)
    assert outcome.reason.startswith("not thrown: learning did not converge") and "landing tolerance" in outcome.reason
    assert not outcome.success and "thrown_trial" not in outcome.details
    assert not [p for p in log["/plan"] if p["throw"] == "production"]
    assert outcome.details["faults"] == list(outcome.faults)  # as /outcome logs it
    learning = log["/learning"]
    assert all(t["grasp"] == "slipped" and not t["on_target"] for t in learning if "measured" in t)
    assert any("grasp_lost: slipped" in e for e in _events(log))
    # the grasp gave way twice in a row: learning stops there, and the outcome says why
    assert "the grasp was lost in 2 trials in a row (slipped)" in outcome.reason and len(learning) == 2


@pytest.mark.slow
def test_a_whole_job_survives_an_injected_planner_failure(tmp_path):
    from cell.run import RunOptions, format_table, run_job
    from cell.run.runner import summary_payload

    out = tmp_path / "fault.mcap"
    result = run_job(PAPER_JOB, out, RunOptions(images=False, planner_faults=(PlannerFault(call=2, goal=1),)))
    (part,) = result.parts
    assert part.trials == 2 and part.success  # trial 1's plan was thrown and caught
    (fault,) = result.to_dict()["faults"]
    assert fault == {"order": 1, "part": "block", "kind": K.PLANNER_ERROR, "trial": 2,
                     "detail": "the planner raised InjectedPlannerError: injected planner failure on call 2"}
    assert "planner_error" in format_table(result) and summary_payload(result)["faults"] == [fault]
    log = _by_topic(out)
    failed = [t for t in log["/learning"] if t["trial"] == 2]
    assert failed and failed[0]["plan_status"] == "solver_failed" and failed[0]["issues"][0]["kind"] == K.PLANNER_ERROR
    assert [p["plan"]["status"] for p in log["/plan"] if p["throw"] == "trial 2"] == ["solver_failed"]
    assert any("trial 2: planner_error" in e for e in _events(log))
    assert any("throwing trial 1's plan" in e for e in _events(log))
    assert log["/outcome"][0]["details"]["faults"][0]["kind"] == K.PLANNER_ERROR
    assert log["/summary"][0]["faults"] == [fault]


@pytest.mark.slow
def test_a_planner_exception_while_compiling_makes_the_goal_infeasible(tmp_path, monkeypatch):
    """The compiler has no fault hook of its own: a solver bug is simulated under the planner's entry point."""
    import cell.plan.planner as planner_module
    from cell.run import RunOptions, run_job

    def broken(*args, **kwargs):
        raise InjectedPlannerError("the solver broke while compiling")

    monkeypatch.setattr(planner_module, "plan_convex", broken)
    out = tmp_path / "compile.mcap"
    result = run_job(PAPER_JOB, out, RunOptions(images=False))
    (part,) = result.parts
    assert not part.success and part.trials == 0
    assert part.reason.startswith("no throw: ") and "the planner raised InjectedPlannerError" in part.reason
    assert [f["kind"] for f in part.faults] == [K.PLANNER_ERROR]
    events = _events(_by_topic(out))
    assert any("no clear, feasible throw" in e and "InjectedPlannerError" in e for e in events)
