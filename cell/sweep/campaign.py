"""`run_sweep`: a Monte Carlo campaign over plant uncertainty, one seeded job run per sample, on Dask.

The client loads and compiles the job once, draws the samples (a Latin
hypercube over the ranges), sends the job to every worker once
(``scatter(broadcast=True)``) and maps :func:`cell.sweep.sample.run_sample`
over the samples; a local cluster of worker *processes* unless a scheduler
address is given (PyBullet and the solvers hold the GIL: threads would not
run in parallel). Results are appended to a JSON-lines file as they arrive
(a header line, one line per sample, a summary line at the end), so a sweep
that is stopped keeps every sample it finished.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from cell.blas import one_blas_thread
from cell.plan import reset_caches
from cell.task.files.errors import CellInputError

from .ranges import Range
from .sample import failed_sample, run_sample, sample_seed
from .stats import associations, failure_counts, success_interval


@dataclass
class SweepResult:
    job: str
    samples: int  # finished samples
    requested: int
    successes: int
    ci95: tuple[float, float]
    results_path: str
    failures: dict[str, int]
    faults_seen: dict[str, int] = field(default_factory=dict)  # fault kind → samples that met it (placed or not)
    associated: list = field(default_factory=list)  # Association, most associated with failure first
    wall_time_s: float = 0.0
    sampling_time_s: float = 0.0  # from the first sample sent to the last result: the runs/min counts only this
    workers: int = 0
    interrupted: bool = False

    @property
    def success_rate(self) -> float:
        return self.successes / self.samples if self.samples else 0.0

    def to_dict(self) -> dict:
        """The `cell sweep --json` object (the issue's keys first)."""
        return {"job": self.job, "samples": self.samples, "success_rate": self.success_rate, "ci95": list(self.ci95),
                "results": self.results_path, "failures": self.failures, "wall_time_s": self.wall_time_s,
                "sampling_time_s": self.sampling_time_s,
                "requested": self.requested, "workers": self.workers, "interrupted": self.interrupted,
                "faults_seen": self.faults_seen, "associated_with_failure": [a.to_dict() for a in self.associated]}


def _client(scheduler: str | None, workers: int):
    """A dask.distributed client: to ``scheduler``, or to a new local cluster of ``workers`` processes."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as e:
            raise CellInputError(f"--scheduler {scheduler}: no Dask scheduler answers there ({type(e).__name__}: {e})") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_sweep(job_path, samples: int, ranges: tuple[Range, ...], *, results_path=None, scheduler: str | None = None,
              workers: int | None = None, seed: int = 0, force: bool = False, progress=None,
              compile_cache: bool = False) -> SweepResult:
    """Run ``samples`` seeded samples of the job; see the module docstring. Raises CellInputError for bad input.

    ``compile_cache``: compile through the job's compile cache (:mod:`cell.task.compile.cache`), as ``cell sweep`` does.
    """
    from cell.task.compile.cache import CompileCache
    from cell.task.compile.compiler import compile_job
    from cell.task.compile.job import load_job

    from .ranges import draw

    progress = progress or (lambda *a, **k: None)
    wall0 = time.perf_counter()
    job = load_job(job_path)
    path = Path(results_path) if results_path is not None else Path(f"{job.name}.sweep.jsonl")
    if path.is_dir():
        raise CellInputError(f"{path}: is a folder, not a results file")
    if path.exists() and not force:
        raise CellInputError(f"{path}: the results file exists (use --force to overwrite it)")
    workers = workers or min(2, os.cpu_count() or 1)
    progress("stage", text=f"compiling {job.name}")
    reset_caches()  # the same goals whatever this process solved before
    with one_blas_thread():  # as `cell compile` and `run_job` compile it
        compiled = compile_job(job, progress=progress, cache=CompileCache.for_job(job) if compile_cache else None)
    params = draw(ranges, samples, seed)
    progress("stage", text="starting Dask workers" if not scheduler else f"connecting to {scheduler}")
    client, cluster = _client(scheduler, workers)
    results: list[dict] = []
    interrupted = False
    try:
        n_workers = len(client.scheduler_info().get("workers", {})) or workers
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", encoding="utf-8") as out:
            header = {"kind": "sweep", "job": job.name, "job_file": str(job.path), "samples": samples, "seed": seed,
                      "ranges": {r.name: [r.low, r.high] for r in ranges}, "workers": n_workers,
                      "scheduler": scheduler or "local"}
            out.write(json.dumps(header, allow_nan=False) + "\n")
            out.flush()
            t_sampling = time.perf_counter()
            results, interrupted = _map(client, job, compiled, params, seed, out, progress)
            summary = _summary(job.name, samples, results, path, n_workers, interrupted, wall0,
                               time.perf_counter() - t_sampling)
            out.write(json.dumps({"kind": "summary", **summary.to_dict()}, allow_nan=False) + "\n")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return summary


def _map(client, job, compiled, params, seed, out, progress) -> tuple[list[dict], bool]:
    """Every sample through the cluster; each result written as it arrives. (results, interrupted)."""
    from distributed import as_completed

    job_f, compiled_f = client.scatter([job, compiled], broadcast=True)
    futures = client.map(run_sample, range(len(params)), params, [seed] * len(params), job=job_f, compiled=compiled_f,
                         pure=False)
    by_key = {f.key: (i, p) for i, (f, p) in enumerate(zip(futures, params))}
    progress("start", total=len(params))
    results: list[dict] = []
    try:
        for future in as_completed(futures):
            try:
                r = future.result()
            except Exception as err:  # the worker died under it: a failed sample
                i, p = by_key[future.key]
                r = {"index": i, "seed": sample_seed(seed, i), "params": p, **failed_sample(err), "wall_time_s": None}
            results.append(r)
            out.write(json.dumps({"kind": "sample", **r}, allow_nan=False) + "\n")
            out.flush()
            progress("sample", result=r, done=len(results), successes=sum(x["success"] for x in results))
    except KeyboardInterrupt:
        client.cancel(futures)
        return sorted(results, key=lambda r: r["index"]), True
    return sorted(results, key=lambda r: r["index"]), False


def _summary(job_name, requested, results, path, workers, interrupted, wall0, sampling_s) -> SweepResult:
    ok = sum(r["success"] for r in results)
    seen = Counter(kind for r in results for kind in r.get("faults", {}))
    return SweepResult(job_name, len(results), requested, ok, success_interval(ok, len(results)), str(path),
                       failure_counts(results), dict(seen.most_common()), associations(results), time.perf_counter() - wall0,
                       sampling_s, workers, interrupted)
