"""`run_sweep`: a Monte Carlo campaign over plant uncertainty, one seeded job run per sample, on Dask.

The client loads the job, creates the results file (exclusively, before any
work: a second sweep onto the same file is refused at once), checks the ranges
against the layout they perturb, compiles the job once, draws the samples (a
Latin hypercube over the ranges), sends the job to every worker once
(``scatter(broadcast=True)``) and runs :func:`cell.sweep.sample.run_sample` on
the samples, a few per worker ahead of the results (the cluster's memory grows
with the workers, not the samples); a local cluster of worker *processes* unless
a scheduler address is given (PyBullet and the solvers hold the GIL: threads
would not run in parallel), reached with bounded waits (:mod:`.scheduler`).
Results are appended to a JSON-lines file as they arrive (a header line, one
line per sample, a summary line at the end), so a sweep that is stopped keeps
every sample it finished; one that fails before its first sample leaves no file.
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
from cell.limits import MAX_IN_FLIGHT_PER_WORKER
from cell.output_files import OutputExistsError, create
from cell.plan import reset_caches
from cell.signals import protected
from cell.task.files.errors import CellInputError

from .ranges import Range, check_ranges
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


def quiet_dask() -> None:
    """Dask's own log lines (a worker removed, scattered data lost as a sweep is stopped) are not cell's messages:
    the sweep says what happened to its samples itself, one line at a time."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def _client(scheduler: str | None, workers: int):
    """A dask.distributed client: to ``scheduler`` (bounded waits, :mod:`.scheduler`), or to a new local cluster of
    ``workers`` processes."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        from .scheduler import client

        return client(scheduler), None
    # protected: a signal while the cluster starts waits for it to be up (~3 s), and then closes it whole; cut in
    # the middle, Dask's own atexit hook fails on the half-made cluster. The dashboard on a free port: no warning
    # that 8787 is taken (dashboard_address=None still serves it there).
    with protected():
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.CRITICAL)
        try:
            return Client(cluster), cluster
        except BaseException:
            cluster.close()
            raise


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
    quiet_dask()
    job = load_job(job_path)
    path = Path(results_path) if results_path is not None else Path(f"{job.name}.sweep.jsonl")
    check_ranges(ranges, job)  # the layout's own rules, at each range's ends: before anything is made
    if scheduler is not None:
        from .scheduler import probe

        probe(scheduler)  # a scheduler that does not answer: said before the compile, not after it
    out = None
    try:
        with protected():  # a signal meanwhile lands once ``out`` is set, inside this try (which removes the file)
            try:
                fd = create(path, force, "results file")  # now, not after the compile: a second sweep stops here
            except OutputExistsError as e:
                raise CellInputError(str(e)) from None
            out = _Results(fd, path)
        workers = workers or min(2, os.cpu_count() or 1)
        progress("stage", text=f"compiling {job.name}")
        reset_caches()  # the same goals whatever this process solved before
        with one_blas_thread():  # as `cell compile` and `run_job` compile it
            compiled = compile_job(job, progress=progress, cache=CompileCache.for_job(job) if compile_cache else None)
        params = draw(ranges, samples, seed)
        progress("stage", text="starting Dask workers" if not scheduler else f"connecting to {scheduler}")
        client, cluster = _client(scheduler, workers)
        try:
            n_workers = len(client.scheduler_info().get("workers", {})) or workers
            header = {"kind": "sweep", "job": job.name, "job_file": str(job.path), "samples": samples, "seed": seed,
                      "ranges": {r.name: [r.low, r.high] for r in ranges}, "workers": n_workers,
                      "scheduler": scheduler or "local"}
            out.line(header)
            t_sampling = time.perf_counter()
            results, interrupted = _map(client, job, compiled, params, seed, out, progress, n_workers)
            summary = _summary(job.name, samples, results, path, n_workers, interrupted, wall0,
                               time.perf_counter() - t_sampling)
            out.line({"kind": "summary", **summary.to_dict()})
        finally:
            with protected():  # a signal while the cluster closes waits for its end
                client.close()
                if cluster is not None:
                    cluster.close()
    except BaseException:
        if out is not None:
            out.close(keep=out.samples > 0)  # a sweep stopped before its first sample leaves no file
        raise
    out.close(keep=True)
    return summary


class _Results:
    """The results file, created exclusively: one JSON line at a time, each whole on disk (a full disk says so)."""

    def __init__(self, fd: int, path: Path):
        self.fd, self.path, self.samples = fd, path, 0

    def line(self, obj: dict) -> None:
        data = (json.dumps(obj, allow_nan=False) + "\n").encode()
        with protected():  # a signal never cuts a line in half
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(self.fd, view):]
            except OSError as e:
                raise OSError(e.errno, f"cannot write the results ({e.strerror}): the file holds {self.samples} "
                                       f"samples", str(self.path)) from None
        self.samples += obj.get("kind") == "sample"

    def close(self, keep: bool) -> None:
        os.close(self.fd)
        if not keep:
            self.path.unlink(missing_ok=True)


def _map(client, job, compiled, params, seed, out: _Results, progress, workers: int) -> tuple[list[dict], bool]:
    """Every sample through the cluster, at most MAX_IN_FLIGHT_PER_WORKER per worker ahead of the results; each
    result written as it arrives. (results, interrupted)."""
    from distributed import as_completed

    job_f, compiled_f = client.scatter([job, compiled], broadcast=True)
    by_key: dict = {}  # the futures under way: key → (sample index, future)

    def submit(i: int):
        future = client.submit(run_sample, i, params[i], seed, job=job_f, compiled=compiled_f, pure=False)
        by_key[future.key] = (i, future)
        return future

    ahead = min(len(params), MAX_IN_FLIGHT_PER_WORKER * max(workers, 1))
    running = as_completed([submit(i) for i in range(ahead)])
    next_index = ahead
    progress("start", total=len(params))
    results: list[dict] = []
    try:
        for future in running:
            i, _ = by_key.pop(future.key)
            try:
                r = future.result()
            except Exception as err:  # the worker died under it: a failed sample
                r = {"index": i, "seed": sample_seed(seed, i), "params": params[i], **failed_sample(err), "wall_time_s": None}
            if next_index < len(params):
                running.add(submit(next_index))
                next_index += 1
            results.append(r)
            out.line({"kind": "sample", **r})
            progress("sample", result=r, done=len(results), successes=sum(x["success"] for x in results))
    except KeyboardInterrupt:
        client.cancel([f for _, f in by_key.values()])
        return sorted(results, key=lambda r: r["index"]), True
    return sorted(results, key=lambda r: r["index"]), False


def _summary(job_name, requested, results, path, workers, interrupted, wall0, sampling_s) -> SweepResult:
    ok = sum(r["success"] for r in results)
    seen = Counter(kind for r in results for kind in r.get("faults", {}))
    return SweepResult(job_name, len(results), requested, ok, success_interval(ok, len(results)), str(path),
                       failure_counts(results), dict(seen.most_common()), associations(results), time.perf_counter() - wall0,
                       sampling_s, workers, interrupted)
