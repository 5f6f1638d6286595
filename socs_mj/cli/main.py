"""`socs`: run SOCS scenarios from the command line.

Bad input (a broken scenario, an impossible parameter, a path that cannot be
written) ends with one line on stderr naming what is wrong, and exit code 2; nothing
already written is touched. SIGINT and SIGTERM end a command with 130 and 143.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.cli.errors import InputError
from socs_mj.cli.parser import build_parser
from socs_mj.cli.signals import signals_handled
from socs_mj.config import ScenarioError
from socs_mj.core.text import MAX_ECHO, shown


def main(argv: list[str] | None = None) -> int:
    """Returns the exit code instead of exiting, so tests can call it."""
    with signals_handled() as stop:
        try:
            args = build_parser().parse_args(argv)
            return args.handler(args)
        except (InputError, ScenarioError) as error:
            line = str(error).splitlines()[0] if str(error) else type(error).__name__
            print(shown(line, 6 * MAX_ECHO), file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("socs: interrupted", file=sys.stderr)
            return stop.exit_code


if __name__ == "__main__":
    sys.exit(main())
