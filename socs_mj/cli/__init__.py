"""cli: the `socs` command line, the top layer. One parser per subcommand, and the
commands that load scenarios, run, replay, compare and sweep.

May import: every layer below it."""

from socs_mj.cli.main import main

__all__ = ["main"]
