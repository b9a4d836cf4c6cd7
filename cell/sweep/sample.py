"""One sample of a sweep: the compiled job run on a perturbed plant, without a log; what a worker executes.

A sample needs no files: the loaded job and its compiled goals arrive from the
client (compiled once — the nominal model, and so every plan, is the same for
every sample), so a remote worker needs only ``cell`` installed. A sample that
raises is a failed sample with the error as its reason, never a lost sweep.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from enum import Enum

from cell.run.emit import load_end_ns, segment_end_ns
from cell.run.result import PartFailure

from .ranges import perturbed

# What a failed sample failed of: the first failed part's failure, or an error of the sample itself (it raised,
# or its worker died). The JSON's "failure" and the summary's counts are these values.
SampleFailure = Enum("SampleFailure", [(f.name, f.value) for f in PartFailure] + [("ERROR", "error")], type=str)


class NullLogger:
    """The :class:`cell.run.emit.RunLogger` calls a run makes, each dropping what it is given (a sample keeps only
    verdicts). Spelt out, not caught by ``__getattr__``: a call the logger does not have must fail here too."""

    spec = None
    wall_log = wall_render = 0.0
    belt = None

    def __init__(self) -> None:
        self.clock = 0  # ns: the run's clock, kept as RunLogger keeps it (the production cell's arrivals need it)

    def event(self, level, name, text) -> None: ...

    def json(self, topic, schema, payload, t_ns=None) -> None: ...

    def cell(self, statics, fixtures) -> None: ...

    def goals(self, compiled, goal_dicts) -> None: ...

    def goal_done(self, outcome) -> None: ...

    def throw(self, **kwargs) -> None:
        self.clock = segment_end_ns(self.clock, kwargs["record"], kwargs.get("load"))

    def loading(self, **kwargs) -> None:
        self.clock = load_end_ns(self.clock, kwargs["load"])

    def wait(self, until_ns) -> None:
        self.clock = max(self.clock, until_ns)

    def failed_plan(self, **kwargs) -> None: ...

    def placed_frame(self, order, where) -> None: ...


def sample_seed(seed: int, index: int) -> int:
    """The run seed of sample ``index`` of a sweep seeded ``seed`` (distinct for distinct pairs)."""
    return seed * 1_000_003 + index


def run_sample(index: int, params: dict, seed: int, job, compiled, max_trials: int = 10) -> dict:
    """Sample ``index``: ``job`` (loaded) with ``compiled`` goals on the plant changed by ``params``; a JSON-ready dict."""
    from cell.blas import one_blas_thread

    with one_blas_thread():  # as a Dask worker runs it: the same bits here and there
        return _run_sample(index, params, seed, job, compiled, max_trials)


def _run_sample(index: int, params: dict, seed: int, job, compiled, max_trials: int) -> dict:
    from cell.plan import reset_caches
    from cell.run import RunOptions
    from cell.run.orchestrate import JobRun

    wall = time.perf_counter()
    run_seed = sample_seed(seed, index)
    out = {"index": index, "seed": run_seed, "params": params}
    try:
        reset_caches()  # a sample's result must not depend on which samples its worker ran before
        options = RunOptions(seed=run_seed, images=False, max_trials=max_trials)
        probe = JobRun(job, compiled, NullLogger(), options)
        spec, contact = perturbed(probe.spec, probe.contact, params)
        run = JobRun(job, compiled, NullLogger(), options, spec=spec)
        run.contact = contact
        parts = run.run()
    except Exception as err:  # a bug or a plant that blew up: this sample failed, the sweep goes on
        return {**out, **failed_sample(err), "wall_time_s": time.perf_counter() - wall}
    failed = [p for p in parts if not p.success]
    reason = None if not failed else f"#{failed[0].order} {failed[0].part}: {failed[0].reason}"
    pos = [p.position_error * 1e3 for p in parts if math.isfinite(p.position_error)]
    ang = [abs(math.degrees(p.angle_error)) for p in parts if math.isfinite(p.angle_error)]
    return {**out, "success": bool(parts) and not failed, "trials": sum(p.trials for p in parts),
            "parts": [p.to_dict() for p in parts], "reason": reason,
            "faults": dict(Counter(f["kind"] for p in parts for f in p.faults)),
            "failure": None if not failed else SampleFailure(failed[0].failure).value,
            "max_position_error_mm": max(pos, default=None), "max_phi_error_deg": max(ang, default=None),
            "wall_time_s": time.perf_counter() - wall}


def failed_sample(err: BaseException) -> dict:
    """The verdict of a sample that raised, or whose worker died: its error is its reason."""
    return {"success": False, "trials": 0, "parts": [], "reason": f"error: {type(err).__name__}: {err}", "faults": {},
            "failure": SampleFailure.ERROR.value, "max_position_error_mm": None, "max_phi_error_deg": None}
