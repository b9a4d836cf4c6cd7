"""`cell compile JOB [--json]`: a job and its layout compiled into an ordered list of throw goals."""

from __future__ import annotations

import json
import sys

from .common import EXIT_FAILED, EXIT_OK, add_strict


def add_parser(sub) -> None:
    p = sub.add_parser("compile", help="compile a job into throw goals (nests, ẏ windows, plans, clearances)")
    p.add_argument("job", metavar="JOB", help="the job file, e.g. tasks/sort_three.yaml")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    p.add_argument("--no-cache", action="store_true",
                   help="compile from scratch, without reading or writing the compile cache (.cell-cache/ in the project)")
    add_strict(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..run.progress import Progress
    from ..task.compile.cache import CompileCache
    from ..task.compile.compiler import compile_job
    from ..task.compile.job import load_job
    from ..task.compile.output import format_table, job_to_dict

    job = load_job(args.job)
    cache = None if args.no_cache else CompileCache.for_job(job)
    with Progress(enabled=sys.stderr.isatty() and not args.json) as progress:  # nothing when not a terminal
        progress("stage", text=f"compiling {job.name}")
        compiled = compile_job(job, progress=progress, cache=cache)
    if args.json:
        print(json.dumps(job_to_dict(compiled), allow_nan=False, ensure_ascii=False))
    else:
        print(format_table(compiled))
    if not compiled.feasible:
        for g in compiled.goals:
            if not g.feasible:
                print(f"cell compile: throw {g.order} ({g.part} to {g.target or 'no nest'}): {g.reason}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
