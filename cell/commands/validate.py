"""`cell validate FILE...`: check part, layout and job files; every problem, one line each."""

from __future__ import annotations

import sys

from .common import EXIT_BAD_INPUT, EXIT_OK, FILE_KINDS, add_strict


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="check part, layout and job files (every problem, file:line:col)")
    p.add_argument("files", nargs="+", metavar="FILE", help="YAML files: parts/*.yaml, layouts/*.yaml, tasks/*.yaml")
    p.add_argument("--kind", choices=FILE_KINDS,
                   help="the kind of every file (default: told by its folder, else by its keys)")
    add_strict(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..task.validate import check

    bad = []
    for path in args.files:
        kind, problems = check(path, args.kind)
        if problems:
            bad.append(path)
            for line in problems:
                print(line)
        else:
            print(f"{path}: ok ({kind})")
    if bad:
        named = ", ".join(bad[:3]) + (f" and {len(bad) - 3} more" if len(bad) > 3 else "")
        print(f"cell validate: {len(bad)} of {len(args.files)} file(s) have problems: {named}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK
