"""`cell schema [KIND]`: print the JSON Schema of the files (for editors, through a `$schema` comment)."""

from __future__ import annotations

import json

from .common import EXIT_OK, FILE_KINDS


def add_parser(sub) -> None:
    p = sub.add_parser("schema", help="print the JSON Schema of part, layout and job files")
    p.add_argument("kind", nargs="?", choices=FILE_KINDS,
                   help="one kind of file (default: a schema that accepts any of them)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..task.files.schema import json_schema

    print(json.dumps(json_schema(args.kind), indent=2, ensure_ascii=False))
    return EXIT_OK
