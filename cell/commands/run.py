"""`cell run [JOB] [-o OUT.mcap] [--seed S] [--json] [--no-images] [--force]`: a whole job on the simulated cell."""

from __future__ import annotations

import json
import sys

from .common import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, add_strict, seed



def add_parser(sub) -> None:
    p = sub.add_parser("run", help="run a job on the simulated cell: learn, throw, land; log everything to MCAP")
    p.add_argument("job", metavar="JOB", nargs="?", help="the job file (default: the bundled tasks/sort_three.yaml)")
    p.add_argument("-o", "--output", metavar="OUT.mcap", help="the log (default: <job name>.mcap in this folder)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the camera noise, frame drops and planner starts (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians) instead of the table")
    p.add_argument("--no-images", action="store_true", help="leave the camera images out of the log (on by default for short jobs)")
    p.add_argument("--force", action="store_true", help="overwrite an existing log")
    p.add_argument("--no-cache", action="store_true",
                   help="compile from scratch, without reading or writing the compile cache (.cell-cache/ in the project)")
    add_strict(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..log import interrupts_between_records
    from ..run import RunOptions, format_table, run_job
    from ..run.progress import Progress

    options = RunOptions(seed=args.seed, images=False if args.no_images else None)
    # SIGTERM finishes the log like Ctrl-C does; neither cuts a record in half
    with interrupts_between_records(), Progress(enabled=sys.stderr.isatty() and not args.json) as progress:
        result = run_job(args.job, args.output, options, force=args.force, progress=progress,
                         command_line=["cell", *sys.argv[1:]], compile_cache=not args.no_cache)
    if args.json:
        print(json.dumps(result.to_dict(), allow_nan=False, ensure_ascii=False))
    else:
        print(format_table(result))
    if result.log_error:
        print(f"cell run: {result.log}: {result.log_error}; the run stopped there", file=sys.stderr)
        return EXIT_FAILED
    if result.interrupted:
        print(f"cell run: interrupted; the log {result.log} holds the run so far", file=sys.stderr)
        return EXIT_INTERRUPTED
    for p in result.parts:
        if not p.success:
            print(f"cell run: #{p.order} {p.part} → {p.target or 'no target'}: {p.reason}", file=sys.stderr)
    return EXIT_OK if result.success else EXIT_FAILED
