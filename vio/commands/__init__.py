"""Sub-commands of `vio`: one module each, exposing `HELP`, `add_arguments(parser)` and `run(args) -> int`.

`vio.cli` discovers every module in this package, so adding a command never edits a shared file.
"""
