"""Where the project's shared real data lives: `$MDVIO_SHARED_DATA`, or `../shared/data` beside the checkout.

The one definition the training configurations, the tests and the benches read (a copy of this path in a file
that later moved once pointed one folder too high, and CI trained on a folder that was not the data).
"""

from __future__ import annotations

import os
from pathlib import Path

SHARED_DATA_ENV = "MDVIO_SHARED_DATA"

# this file is <checkout>/mdvio/shared_data.py: two parents up is the folder that holds the checkout
_BESIDE_CHECKOUT = Path(__file__).resolve().parents[2] / "shared" / "data"


def shared_data_root() -> Path:
    """The shared data folder: `$MDVIO_SHARED_DATA` when set, else `../shared/data` beside the checkout."""
    return Path(os.environ.get(SHARED_DATA_ENV, _BESIDE_CHECKOUT))


def shared_data(*parts: str) -> str:
    """A path under the shared data folder, as a string (it need not exist)."""
    return str(shared_data_root().joinpath(*parts))
