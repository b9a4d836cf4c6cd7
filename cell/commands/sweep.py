"""`cell sweep JOB --samples N [--ranges FILE] [--scheduler ADDRESS] [--json]`: a Monte Carlo campaign on Dask."""

from __future__ import annotations

import json
import math
import os
import sys

from ..limits import MAX_SAMPLES
from .common import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, add_strict, at_most, seed


def _scheduler(text: str) -> str:
    """--scheduler's type: a tcp address, checked before anything else is done (cell.sweep.scheduler)."""
    from ..sweep.scheduler import scheduler_address

    return scheduler_address(text)


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="Monte Carlo over plant uncertainty: run a job on many sampled plants (Dask)")
    p.add_argument("job", metavar="JOB", nargs="?", help="the job file (default: the bundled tasks/sort_three.yaml)")
    p.add_argument("--samples", type=at_most(MAX_SAMPLES), default=100, help=f"sampled plants (default 100, at most {MAX_SAMPLES})")
    p.add_argument("--ranges", metavar="FILE", help="YAML that changes the default parameter ranges (see docs/sweep.md)")
    p.add_argument("--scheduler", metavar="ADDRESS", type=_scheduler,
                   help="a running dask.distributed scheduler, tcp://HOST:PORT (default: a local cluster)")
    cpus = os.cpu_count() or 1
    p.add_argument("--workers", type=at_most(cpus), help=f"local worker processes (default: 2, at most the CPU count, {cpus})")
    p.add_argument("--seed", type=seed, default=0, help="seed of the samples and of every run in them (default 0)")
    p.add_argument("-o", "--output", metavar="RESULTS.jsonl", help="the results file (default: <job name>.sweep.jsonl here)")
    p.add_argument("--force", action="store_true", help="overwrite an existing results file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    p.add_argument("--no-cache", action="store_true",
                   help="compile from scratch, without reading or writing the compile cache (.cell-cache/ in the project)")
    add_strict(p)
    p.set_defaults(run=run)


class _Progress:
    """A rich bar of samples done and the success rate so far; silent when not a TTY."""

    def __init__(self, enabled: bool):
        self.enabled, self._bar, self._task, self._stage = enabled, None, None, ""

    def __enter__(self):
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                                 TimeRemainingColumn(), console=Console(stderr=True))
            self._bar.start()
            self._task = self._bar.add_task("loading", total=None)
        return self

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.stop()

    def __call__(self, event, **info):
        if self._bar is None:
            return
        if event == "stage":
            self._stage = info["text"]
            self._bar.update(self._task, description=self._stage)
        elif event == "compile":
            what = "scoring nests" if info["step"] == "score" else "solving throws"
            self._bar.update(self._task, total=info["total"], completed=info["done"], description=f"{self._stage}: {what}")
        elif event == "start":
            self._bar.reset(self._task, total=info["total"], description="sampling")
        elif event == "sample":
            done, ok = info["done"], info["successes"]
            self._bar.update(self._task, completed=done, description=f"sampling: {ok}/{done} succeeded")


def format_summary(result) -> str:
    lo, hi = result.ci95
    lines = [f"{result.job}: {result.successes}/{result.samples} sampled plants succeeded — {100 * result.success_rate:.1f} % "
             f"(95 % CI {100 * lo:.1f}–{100 * hi:.1f} %, Clopper–Pearson)"
             + (f"; INTERRUPTED after {result.samples} of {result.requested}" if result.interrupted else "")]
    rate = result.samples / result.sampling_time_s * 60 if result.sampling_time_s > 0 else math.nan
    lines.append(f"{result.wall_time_s:.0f} s in all; sampling {result.sampling_time_s:.0f} s on {result.workers} worker(s): "
                 f"{rate:.1f} runs/min (the compile and the workers' start not counted)")
    for reason, count in result.failures.items():
        lines.append(f"  {count:>4} × {reason}")
    if result.faults_seen:
        lines.append("faults met on the way (samples): " + ", ".join(f"{k} {n}" for k, n in result.faults_seen.items()))
    strong = [a for a in result.associated if a.p < 0.05]
    if strong:
        lines.append("parameters most associated with failure: " + "; ".join(
            f"{a.name} (failures at {a.side} values, AUC {a.auc:.2f}, p = {a.p:.2g})" for a in strong[:3]))
    elif result.failures:
        lines.append("no parameter is associated with failure at p < 0.05")
    lines.append(f"results: {result.results_path}")
    return "\n".join(lines)


def run(args) -> int:
    if args.output:  # a second sweep onto one results file stops here, before the imports and the job's loading
        from ..output_files import refuse_early

        refuse_early(args.output, args.force, "results file")
    from ..log import interrupts_between_records
    from ..run.runner import DEFAULT_JOB
    from ..sweep import run_sweep
    from ..task import load_ranges

    ranges = load_ranges(args.ranges)
    with interrupts_between_records(), _Progress(sys.stderr.isatty() and not args.json) as progress:
        result = run_sweep(args.job or DEFAULT_JOB, args.samples, ranges, results_path=args.output,
                           scheduler=args.scheduler, workers=args.workers, seed=args.seed, force=args.force,
                           progress=progress, compile_cache=not args.no_cache)
    if args.json:
        print(json.dumps(result.to_dict(), allow_nan=False, ensure_ascii=False))
    else:
        print(format_summary(result))
    if result.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.samples == result.requested else EXIT_FAILED
