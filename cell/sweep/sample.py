"""One sample of a sweep: the compiled job run on a perturbed plant, without a log; what a worker executes.

A sample needs no files: the loaded job and its compiled goals arrive from the
client (compiled once — the nominal model, and so every plan, is the same for
every sample), so a remote worker needs only ``cell`` installed. A sample that
raises is a failed sample with the error as its reason, never a lost sweep.
"""

from __future__ import annotations

import math
import re
import time
from collections import Counter

from .ranges import perturbed


class NullLogger:
    """Takes every message a :class:`cell.run.emit.RunLogger` takes and drops it (a sample keeps only verdicts)."""

    spec = None
    wall_log = wall_render = 0.0

    def __getattr__(self, name):
        return lambda *args, **kwargs: None


def sample_seed(seed: int, index: int) -> int:
    """The run seed of sample ``index`` of a sweep seeded ``seed`` (distinct for distinct pairs)."""
    return seed * 1_000_003 + index


def run_sample(index: int, params: dict, seed: int, job, compiled, max_trials: int = 10) -> dict:
    """Sample ``index``: ``job`` (loaded) with ``compiled`` goals on the plant changed by ``params``; a JSON-ready dict."""
    from cell.blas import one_blas_thread

    with one_blas_thread():  # as a Dask worker runs it: the same bits here and there
        return _run_sample(index, params, seed, job, compiled, max_trials)


def _run_sample(index: int, params: dict, seed: int, job, compiled, max_trials: int) -> dict:
    from cell.run import RunOptions
    from cell.run.orchestrate import JobRun
    from cell.plan import reset_caches
    from cell.sim.settings import plant_spec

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
        reason = f"error: {type(err).__name__}: {err}"
        return {**out, "success": False, "trials": 0, "parts": [], "reason": reason, "faults": {}, "failure": failure_kind(reason),
                "max_position_error_mm": None, "max_phi_error_deg": None, "wall_time_s": time.perf_counter() - wall}
    failed = [p for p in parts if not p.success]
    reason = None if not failed else f"#{failed[0].order} {failed[0].part}: {failed[0].reason}"
    pos = [p.position_error * 1e3 for p in parts if math.isfinite(p.position_error)]
    ang = [abs(math.degrees(p.angle_error)) for p in parts if math.isfinite(p.angle_error)]
    return {**out, "success": bool(parts) and not failed, "trials": sum(p.trials for p in parts),
            "parts": [p.to_dict() for p in parts], "reason": reason,
            "faults": dict(Counter(f["kind"] for p in parts for f in p.faults)),
            "failure": None if not failed else failure_kind(failed[0].reason or "unknown"),
            "max_position_error_mm": max(pos, default=None), "max_phi_error_deg": max(ang, default=None),
            "wall_time_s": time.perf_counter() - wall}


_NUMBER = re.compile(r"[-+−]?\d+(?:\.\d+)?(?:e[-+]?\d+)?\s*(?:mm/s|m/s|mm|ms|rad/s|rad|deg|°|s|%)?")


def failure_kind(reason: str) -> str:
    """A reason with its numbers and throw numbers taken out, so the same failure counts as one kind."""
    text = re.sub(r"#\d+", "#n", reason)
    text = re.sub(r"\([^()]*\)", "", text)  # details in brackets
    text = _NUMBER.sub("…", text)
    return re.sub(r"\s+", " ", text).strip(" :;,")[:100]
