"""`cell sweep`: the sampled plants, the statistics, the ranges file, and a campaign on a real Dask scheduler."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cell.sweep import DEFAULT_RANGES, Range, draw, perturbed, run_sweep
from cell.task import load_ranges
from cell.sweep.sample import run_sample
from cell.sweep.stats import associations, failure_counts, success_interval
from cell.task.files.errors import CellInputError
from cell.task import load_layout
from cell.sim.settings import plant_spec
from conftest import ROOT, run_cli

PAPER = ROOT / "tasks" / "paper_throw.yaml"


def test_a_draw_changes_the_plant_in_si_and_nothing_else():
    spec = plant_spec(load_layout())
    contact = {"friction": 0.8, "restitution": 0.0}
    values = {"part_mass_factor": 1.1, "kp_factor": 0.5, "stopper_height_offset_mm": 0.3, "camera_noise_mm": 0.2,
              "camera_outlier_probability": 0.01,
              "plate_friction_factor": 1.1, "landing_friction_factor": 1.25}
    got, landing = perturbed(spec, contact, values)
    assert got.part_error.mass_factor == pytest.approx(spec.part_error.mass_factor * 1.1)
    assert got.tracking.kp == pytest.approx(spec.tracking.kp * 0.5) and got.tracking.kd == spec.tracking.kd
    assert got.arm.stopper_height == pytest.approx(spec.arm.stopper_height + 0.3e-3)
    assert got.camera.noise == pytest.approx(0.2e-3) and got.camera.drop_probability == spec.camera.drop_probability
    assert got.camera.outlier_probability == 0.01
    assert got.contact.plate_friction == pytest.approx(spec.contact.plate_friction * 1.1)
    assert landing == {"friction": pytest.approx(1.0), "restitution": 0.0} and contact["friction"] == 0.8
    assert perturbed(spec, contact, {}) == (spec, contact)  # no values: the layout's plant
    with pytest.raises(KeyError, match="massfactor"):
        perturbed(spec, contact, {"massfactor": 1.0})


def test_latin_hypercube_fills_every_stratum_of_every_range_once():
    n = 40
    samples = draw(DEFAULT_RANGES, n, seed=3)
    assert samples == draw(DEFAULT_RANGES, n, seed=3) and samples != draw(DEFAULT_RANGES, n, seed=4)
    for r in DEFAULT_RANGES:
        u = np.array([(s[r.name] - r.low) / (r.high - r.low) for s in samples])
        assert np.all((u >= 0) & (u <= 1))
        assert sorted(np.floor(u * n).astype(int)) == list(range(n)), r.name


def test_clopper_pearson_matches_its_closed_forms():
    # all or none succeeded: the one-sided ends have closed forms
    n = 200
    lo, hi = success_interval(n, n)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / n), rel=1e-9)
    lo, hi = success_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 10), rel=1e-9)
    lo, hi = success_interval(198, 200)
    assert lo < 0.99 < hi and hi < 1.0


def test_association_finds_the_parameter_failures_depend_on():
    rng = np.random.default_rng(0)
    results = []
    for _ in range(300):
        p = {"a": rng.uniform(), "b": rng.uniform(), "c": 0.5}
        results.append({"params": p, "success": bool(p["a"] > 0.15 or rng.uniform() < 0.1), "failure": "x"})
    top, *rest = associations(results)
    assert top.name == "a" and top.side == "low" and top.auc < 0.2 and top.p < 1e-6
    assert [a.name for a in rest] == ["b"] and rest[0].p > 1e-3  # c was pinned: not tested


def test_ranges_file_narrows_pins_and_names_its_errors(tmp_path):
    good = tmp_path / "r.yaml"
    good.write_text("ranges:\n  part_mass_factor: {low: 0.8, high: 1.2}\n  camera_noise_mm: 0.2\n")
    got = {r.name: r for r in load_ranges(good)}
    assert (got["part_mass_factor"].low, got["part_mass_factor"].high) == (0.8, 1.2)
    assert got["camera_noise_mm"].low == got["camera_noise_mm"].high == 0.2
    assert got["kp_factor"] == next(r for r in DEFAULT_RANGES if r.name == "kp_factor")
    bad = tmp_path / "bad.yaml"
    bad.write_text("ranges:\n  kp_factor: {low: 1.2, high: 0.8}\n  part_mas_factor: 1.0\n")
    with pytest.raises(CellInputError) as e:
        load_ranges(bad)
    text = str(e.value)
    assert f"{bad}:2:15: ranges.kp_factor.low: is above high (1.2 > 0.8)" in text
    assert f"{bad}:3:3: ranges.part_mas_factor: unknown key (did you mean 'part_mass_factor'?" in text


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


@pytest.mark.slow
def test_a_campaign_on_a_running_scheduler_is_the_samples_run_here(cluster, tmp_path):
    """Three samples on a Dask scheduler: the results file, the summary, and each sample as run in this process."""
    ranges = tuple(Range(r.name, r.low, r.high) for r in DEFAULT_RANGES)
    out = tmp_path / "paper.sweep.jsonl"
    result = run_sweep(PAPER, 3, ranges, results_path=out, scheduler=cluster.scheduler_address, seed=7)
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert [line["kind"] for line in lines] == ["sweep", "sample", "sample", "sample", "summary"]
    samples = sorted(lines[1:4], key=lambda r: r["index"])
    assert result.samples == 3 and result.successes == sum(s["success"] for s in samples) and result.workers == 1
    assert lines[-1]["success_rate"] == result.success_rate and lines[-1]["ci95"] == list(result.ci95)
    assert result.ci95 == success_interval(result.successes, 3)
    from cell.blas import one_blas_thread
    from cell.plan import reset_caches
    from cell.task.compile.compiler import compile_job
    from cell.task.compile.job import load_job

    job = load_job(PAPER)
    reset_caches()
    with one_blas_thread():  # compiled as the sweep's client compiles it
        compiled = compile_job(job)
    params = draw(ranges, 3, 7)
    for s in samples:
        assert s["params"] == params[s["index"]]
        here = run_sample(s["index"], params[s["index"]], 7, job, compiled)
        # bit for bit: the sample runs on one BLAS thread here as on the worker (OMP_NUM_THREADS=1)
        assert {k: v for k, v in here.items() if k != "wall_time_s"} == {k: v for k, v in s.items() if k not in ("wall_time_s", "kind")}
        assert s["trials"] >= 1 and (s["success"] or s["reason"])
        if s["success"]:
            assert s["max_position_error_mm"] < 5.0
    # the same sweep again on the same workers: the same results, bit for bit, apart from wall times
    again = tmp_path / "again.jsonl"
    run_sweep(PAPER, 3, ranges, results_path=again, scheduler=cluster.scheduler_address, seed=7)
    strip = lambda rows: sorted(({k: v for k, v in r.items() if k != "wall_time_s"} for r in rows if r["kind"] == "sample"),  # noqa: E731
                                key=lambda r: r["index"])
    assert strip(json.loads(line) for line in again.read_text().splitlines()) == strip(lines)


def test_cli_refuses_bad_input_in_one_line(tmp_path, capsys):
    taken = tmp_path / "taken.jsonl"
    taken.write_text("mine")
    code, _, err = run_cli(capsys, "sweep", str(PAPER), "--samples", "2", "-o", str(taken))
    assert code == 2 and taken.read_text() == "mine" and "--force" in err and err.count("\n") == 1
    code, _, err = run_cli(capsys, "sweep", str(PAPER), "--samples", "0")
    assert code == 2 and "--samples" in err and err.count("\n") == 1
    code, _, err = run_cli(capsys, "sweep", str(tmp_path / "nope.yaml"), "--samples", "2", "-o", str(tmp_path / "o.jsonl"))
    assert code == 2 and "file not found" in err and not (tmp_path / "o.jsonl").exists()
    code, _, err = run_cli(capsys, "sweep", str(PAPER), "--samples", "2", "--ranges", str(tmp_path / "r.yaml"))
    assert code == 2 and "r.yaml: file not found" in err


def test_a_sample_that_raises_is_a_failed_sample_not_a_lost_sweep():
    from cell.task.compile.job import load_job

    got = run_sample(0, {}, 0, load_job(PAPER), compiled=None)
    assert got["success"] is False and got["reason"].startswith("error: AttributeError") and got["parts"] == []
    assert got["failure"] == "error" and math.isfinite(got["wall_time_s"])


def test_a_failed_sample_counts_by_the_kind_of_its_first_failure():
    """The failure kind is the part outcome's typed failure, not its reason's words: a goal the compiler had no
    throw for fails as ``no_throw`` (numbers and names stay in the reason)."""
    from cell.task.compile.compiler import CompiledJob, GoalFailure, ThrowGoal
    from cell.task.compile.job import load_job

    nothing = ThrowGoal(order=1, part="block", resting_pose="flat", target="", rule="", x=math.nan, y=math.nan,
                        phi=math.nan, ydot=None, windows=(), arm_windows=(), clearance=None, plan=None,
                        reason="no nest takes it", failure=GoalFailure.UNASSIGNED)
    got = run_sample(0, {}, 0, load_job(PAPER), CompiledJob("paper_throw", (nothing,), 0.0))
    assert got["success"] is False and got["failure"] == "no_throw" and got["trials"] == 0
    assert got["reason"] == "#1 block: no throw: no nest takes it"
    assert failure_counts([got, {**got, "success": True}]) == {"no_throw": 1}


def test_the_null_logger_takes_every_call_a_run_logger_takes_and_no_other():
    """A sample runs a job with a logger that drops everything: it must take each of RunLogger's calls (a new one
    must be added to it), and a misspelt call must fail, not vanish."""
    from cell.run.emit import RunLogger
    from cell.sweep.sample import NullLogger

    calls = {n for n in vars(RunLogger) if not n.startswith("_") and callable(getattr(RunLogger, n))}
    assert calls <= {n for n in vars(NullLogger) if callable(getattr(NullLogger, n))}
    with pytest.raises(AttributeError):
        NullLogger().evnt("info", "run", "misspelt")
