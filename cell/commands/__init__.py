"""One module per `cell` subcommand: each has ``add_parser(subparsers)`` and ``run(args) -> int``."""
