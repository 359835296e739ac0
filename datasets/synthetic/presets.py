"""Named sequence presets for `vio synth`: which world, whether the motion loops, the default length."""

from __future__ import annotations

from dataclasses import dataclass

from vio.errors import MdvioError


@dataclass(frozen=True)
class Preset:
    """A world preset of `make_world`, whether the trajectory is a closed loop, and a default duration."""

    world: str
    loop: bool
    default_duration_s: float


PRESETS = {
    "static": Preset("static", loop=False, default_duration_s=20.0),
    "dynamic": Preset("dynamic", loop=False, default_duration_s=20.0),
    "loop": Preset("loop", loop=True, default_duration_s=90.0),
    "quiet": Preset("quiet", loop=False, default_duration_s=20.0),
    "canyon": Preset("canyon", loop=False, default_duration_s=20.0),
}


def get_preset(name: str) -> Preset:
    """The preset called `name`; MdvioError naming the known ones otherwise."""
    if name not in PRESETS:
        raise MdvioError(f"--preset {name!r}: not one of {', '.join(PRESETS)}")
    return PRESETS[name]
