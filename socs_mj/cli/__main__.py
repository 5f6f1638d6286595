import sys

from socs_mj.cli import main

sys.exit(main())
