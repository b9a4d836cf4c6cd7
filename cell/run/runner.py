"""`run_job`: load and compile a job, run it on the plant, log everything to one MCAP file, return the verdicts.

The log is opened only once the job has loaded (bad input leaves no file)
and is finished whatever happens: on success, on an error, and on Ctrl-C
(the result then says ``interrupted`` and the log holds everything up to the
throw under way). An existing log is never overwritten without ``force``, and
the log is created exclusively (another run cannot take the same file). A disk
that fills up (or any write the machine refuses) stops the run: the result holds
the verdicts so far and says where the log is cut (``log_error``).
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import sys
import time
from importlib import metadata as importlib_metadata
from pathlib import Path

from cell.blas import one_blas_thread
from cell.log import LogExistsError, LogWriteError, McapLog
from cell.plan import reset_caches
from cell.signals import protected
from cell.task.files.errors import CellInputError

from .emit import RunLogger
from .orchestrate import IMAGE_GOALS, JobRun, RunOptions
from .result import PartOutcome, RunResult, Timing

DEFAULT_JOB = Path(__file__).resolve().parents[2] / "tasks" / "sort_three.yaml"


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("throwcell", "numpy", "scipy", "cvxpy", "clarabel", "pybullet", "mcap", "protobuf",
                 "foxglove-schemas-protobuf", "pydantic"):
        try:
            out[dist] = importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _attach_files(log: McapLog, job) -> None:
    """The job's YAML files (job, layout, parts, fixtures' parts), as written, named by their paths."""
    paths = [Path(job.path), Path(job.layout.path)] + [Path(p.path) for p in job.parts.values()]
    paths += [Path(f.part.path) for f in job.scene.fixtures]
    resolved = list(dict.fromkeys(p.resolve() for p in paths if p.is_file()))
    root = Path(os.path.commonpath([str(p.parent) for p in resolved])) if resolved else Path(".")
    for p in resolved:  # named relative to the folder that holds them all: tasks/sort_three.yaml, parts/block.yaml
        log.attach(p.relative_to(root).as_posix(), p.read_bytes(), "application/yaml")


def run_job(job_path=None, out=None, options: RunOptions = RunOptions(), force: bool = False, progress=None,
            command_line=(), compile_cache: bool = False) -> RunResult:
    """Run a job file (None: ``tasks/sort_three.yaml``); log to ``out`` (None: ``<job name>.mcap`` here).

    ``compile_cache``: compile through the job's compile cache (:mod:`cell.task.compile.cache`), as ``cell run`` does.

    Raises :class:`~cell.task.files.errors.CellInputError` for bad input (the job, or an existing log without ``force``).
    """
    with one_blas_thread():  # faster, and the same bits from the library as from the command line
        return _run_job(job_path, out, options, force, progress, command_line, compile_cache)


def _run_job(job_path, out, options: RunOptions, force: bool, progress, command_line, compile_cache: bool) -> RunResult:
    from cell.task.compile.job import load_job

    progress = progress or (lambda *a, **k: None)
    reset_caches()  # a run never depends on what its process solved before
    wall0 = time.perf_counter()
    job = load_job(job_path or DEFAULT_JOB)
    t_load = time.perf_counter() - wall0
    out = _log_path(out, job.name, force)
    images = options.images if options.images is not None else len(job.feed) <= IMAGE_GOALS
    log, started = None, False
    try:
        with protected():  # a signal while the log is created lands after ``log`` is set, inside this try
            log = _open_log(out, force)
        logger = RunLogger(log, None, images)
        stages = _Stages(job, options, log, logger, progress, wall0, t_load, compile_cache)
        try:
            started = True
            _start_log(log, job, out, options, images, command_line)
            result = stages.run(str(out))
        except LogWriteError:  # the disk is full (or the like): the verdicts so far, the log as far as it went
            result = stages.so_far(str(out))
        except BaseException as err:
            if not isinstance(err, KeyboardInterrupt):
                try:
                    logger.event("error", "run", f"the run failed: {type(err).__name__}: {err}")
                except Exception:
                    pass
            raise
    finally:
        if log is not None:
            log.close()
            if not started:  # stopped before the log held anything: no file at all rather than an empty log
                out.unlink(missing_ok=True)
    return dataclasses.replace(result, timing=dataclasses.replace(result.timing, total=time.perf_counter() - wall0),
                               log_error=log.failure)


def _log_path(out, job_name: str, force: bool) -> Path:
    """The log to write (None: ``<job name>.mcap`` here); CellInputError for a folder, or a log that exists."""
    out = Path(out) if out is not None else Path(f"{job_name}.mcap")
    if out.is_dir():
        raise CellInputError(f"{out}: is a folder, not a log file")
    if out.exists() and not force:
        raise CellInputError(f"{out}: the log exists (use --force to overwrite it)")
    return out


def _open_log(out: Path, force: bool) -> McapLog:
    """The run's log. A signal while it is being created (before it holds anything, so before the ``finally`` that
    finishes it) leaves no file at all rather than an empty one."""
    try:
        return McapLog(out, force=force)
    except LogExistsError as e:  # another run took the name since the check, or it is a device (/dev/full)
        raise CellInputError(str(e)) from None
    except KeyboardInterrupt:
        if out.is_file() and out.stat().st_size == 0:
            out.unlink()
        raise


def _start_log(log: McapLog, job, out: Path, options: RunOptions, images: bool, command_line) -> None:
    """The run's metadata (job, seed, capture, command line, versions) and the job's files as attachments."""
    log.metadata("run", {"job": job.name, "job_file": str(job.path), "log_file": str(out), "seed": options.seed,
                         "capture": job.layout.data.capture, "images": images, "max_trials": options.max_trials,
                         "command_line": json.dumps(list(command_line) or sys.argv),
                         "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
    log.metadata("versions", _versions())
    _attach_files(log, job)


class _Stages:
    """A loaded job run into its open log: compile, throw every goal, then the verdicts."""

    def __init__(self, job, options: RunOptions, log: McapLog, logger: RunLogger, progress, wall0: float, t_load: float,
                 compile_cache: bool = False):
        self.job, self.options, self.log, self.logger, self.progress = job, options, log, logger, progress
        self.compile_cache = compile_cache
        self.wall0, self.t_load, self.t_compile = wall0, t_load, 0.0
        self.jr: JobRun | None = None

    def run(self, log_path: str) -> RunResult:
        compiled = self.compile()
        outcomes, interrupted = self.throw_all(compiled)
        result = RunResult(self.job.name, log_path, self.job.layout.data.capture, tuple(outcomes), self.timing(),
                           self.options.seed, interrupted, self.jr.throughput if self.jr is not None else None)
        self.verdicts(result, len(compiled.goals))
        return result

    def compile(self):
        """The compiled job, logged (the cell, the goals, a warning per goal without a throw) and flushed."""
        from cell.task.compile.cache import CompileCache
        from cell.task.compile.compiler import compile_job
        from cell.task.compile.output import goal_to_dict

        job, logger = self.job, self.logger
        self.progress("stage", text=f"compiling {job.name}")
        t = time.perf_counter()
        compiled = compile_job(job, progress=self.progress, cache=CompileCache.for_job(job) if self.compile_cache else None)
        self.t_compile = time.perf_counter() - t
        self.jr = JobRun(job, compiled, logger, self.options, self.progress)
        logger.spec = self.jr.spec
        logger.event("info", "run", f"job {job.name}: {len(compiled.goals)} throws, capture {job.layout.data.capture}, "
                                    f"seed {self.options.seed}")
        logger.cell(self.jr.statics, self.jr.fixtures)
        logger.goals(compiled, [goal_to_dict(g) for g in compiled.goals])
        for g in compiled.goals:
            if not g.feasible:
                logger.event("warning", "compile", f"#{g.order} {g.part}: no clear, feasible throw ({g.reason})")
        self.log.flush()
        return compiled

    def throw_all(self, compiled) -> tuple[list[PartOutcome], bool]:
        """Every goal's outcome, in order; on Ctrl-C those finished so far (and True)."""
        try:
            return self.jr.run(), False
        except KeyboardInterrupt:
            outcomes = self.finished(compiled)
            self.logger.event("warning", "run", f"interrupted after {len(outcomes)} of {len(compiled.goals)} throws")
            return outcomes, True

    def finished(self, compiled) -> list[PartOutcome]:
        """The outcomes of the goals thrown so far, in order."""
        return [self.jr.outcomes[g.order] for g in compiled.goals if g.order in self.jr.outcomes]

    def so_far(self, log_path: str) -> RunResult:
        """The result of a run its log could not follow (the disk filled up): the verdicts of the throws done."""
        outcomes = self.finished(self.jr.compiled) if self.jr is not None else []
        return RunResult(self.job.name, log_path, self.job.layout.data.capture, tuple(outcomes), self.timing(),
                         self.options.seed, False)

    def verdicts(self, result: RunResult, goals: int) -> None:
        """/outcome per part, /summary, the closing event and the outcome and timing metadata."""
        logger = self.logger
        for p in result.parts:
            logger.json("/outcome", "cell.PartOutcome", {**p.to_dict(), "order": p.order, "capture": p.capture,
                                                         "learned": p.learned, "details": p.details})
        logger.json("/summary", "cell.RunSummary", summary_payload(result))
        logger.event("info" if result.success else "error", "run", f"{sum(p.success for p in result.parts)}/{goals} placed")
        self.log.metadata("outcome", {"success": result.success, "interrupted": result.interrupted,
                                      "parts": json.dumps([p.to_dict() for p in result.parts], allow_nan=False)})
        self.log.metadata("timing", {f"{k}_s": f"{v:.3f}" for k, v in self.timing().to_dict().items()})

    def timing(self) -> Timing:
        jr, logger = self.jr, self.logger
        return Timing(load=self.t_load, compile=self.t_compile, plan=jr.wall_plan if jr else 0.0,
                      simulate=jr.wall_sim if jr else 0.0, log=logger.wall_log, render=logger.wall_render,
                      total=time.perf_counter() - self.wall0)


def summary_payload(result: RunResult) -> dict:
    """The run's verdict as logged on /summary: the `--json` object without the wall clock and the log's own path.

    Those two differ between runs that are otherwise the same; they are in the
    ``timing`` and ``run`` metadata instead, so two runs of one job and seed log
    the same payloads byte for byte.
    """
    out = {k: v for k, v in result.to_dict().items() if k not in ("log", "wall_time_s", "timing_s")}
    return {**out, "interrupted": result.interrupted}
