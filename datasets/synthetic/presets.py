"""Named sequence presets for `vio synth`: which world, whether the motion loops, the default length."""

from __future__ import annotations

from dataclasses import dataclass

from mdvio.datasets.synthetic.world import PRESETS as WORLD_PRESETS
from mdvio.errors import MdvioError


@dataclass(frozen=True)
class Preset:
    """A world preset of `make_world`, whether the trajectory is a closed loop, and a default duration."""

    world: str
    loop: bool
    default_duration_s: float


LAP_DURATION_S = 90.0  # the loop preset drives exactly one closed lap in its duration
STREET_DURATION_S = 20.0

# One sequence preset per world preset, so a new street needs naming once (in `world.PRESETS`).
PRESETS = {
    name: Preset(name, loop=name == "loop", default_duration_s=LAP_DURATION_S if name == "loop" else STREET_DURATION_S)
    for name in WORLD_PRESETS
}


def get_preset(name: str) -> Preset:
    """The preset called `name`; MdvioError naming the known ones otherwise."""
    if name not in PRESETS:
        raise MdvioError(f"--preset {name!r}: not one of {', '.join(PRESETS)}")
    return PRESETS[name]
