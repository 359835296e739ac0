"""`python -m mdvio.vio` runs the `vio` command."""

import sys

from mdvio.vio.cli import main

sys.exit(main())
