"""`python -m vio` runs the `vio` command."""

import sys

from vio.cli import main

sys.exit(main())
