"""`socs`: run SOCS scenarios from the command line.

Bad input (a broken scenario, an impossible parameter) ends with one line on
stderr naming what is wrong, and exit code 2; nothing already written is touched.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "disable")

from socs_mj.cli.errors import InputError
from socs_mj.cli.parser import build_parser
from socs_mj.config import ScenarioError


def main(argv: list[str] | None = None) -> int:
    """Returns the exit code instead of exiting, so tests can call it."""
    try:
        args = build_parser().parse_args(argv)
        return args.handler(args)
    except (InputError, ScenarioError) as error:
        print(str(error).splitlines()[0] if str(error) else type(error).__name__, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("socs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
