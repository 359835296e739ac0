"""MD-Net's sizes (`MDNetConfig`) and its named presets, apart from the network so that the configuration (and the
command line's choices) can name them without loading torch."""

from __future__ import annotations

from dataclasses import dataclass

STRIDE = 8  # three 2x2 max-pools


@dataclass(frozen=True)
class MDNetConfig:
    """Size of an MD-Net.

    `width` multiplies every hidden channel count (64, 128, 256); `input_scale` resizes the image before the
    network (1.0 = full resolution). The descriptor stays 128-d and the motion head 3 classes at any width.
    `desc_upsample` sub-divides each descriptor cell (pixel shuffle): the descriptor map's stride is
    `STRIDE / desc_upsample` network pixels. `stem_width` (None = `width`) multiplies the channels of the two
    full-resolution convolutions alone, the costliest layers by far at a large input scale.
    `motion_dilations` puts residual dilated 3x3 convolutions (one per dilation) before the motion head: the
    backbone sees ~60 px, less than a car door, and "car or wall" needs the context around it.
    """

    width: float = 1.0
    input_scale: float = 1.0
    desc_upsample: int = 1
    stem_width: float | None = None
    motion_dilations: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.desc_upsample < 1 or STRIDE % self.desc_upsample:
            raise ValueError(f"desc_upsample {self.desc_upsample}: must divide the stride {STRIDE} (1, 2, 4 or 8)")
        object.__setattr__(self, "motion_dilations", tuple(int(d) for d in self.motion_dilations))
        if any(d < 1 for d in self.motion_dilations):
            raise ValueError(f"motion_dilations {self.motion_dilations}: every dilation must be >= 1")

    @property
    def desc_stride(self) -> int:
        """Network pixels between descriptor cells."""
        return STRIDE // self.desc_upsample

    def channels(self, base: int, width: float | None = None) -> int:
        """`base` channels scaled by `width` (default: the width multiplier), at least 8."""
        return max(8, int(round(base * (self.width if width is None else width))))

    def stem_channels(self) -> int:
        """Channels of the two full-resolution convolutions (SuperPoint: 64)."""
        return self.channels(64, self.stem_width)


# The paper's network, and the cpu net: half the channels on a half-resolution image (~16x fewer FLOPs).
# `cpu-fine` splits each descriptor cell in four, so its descriptor grid is the paper's 8 full-resolution pixels
# again (the cpu net's is 16): sampled on that coarse grid even the teacher's own map loses HPatches accuracy
# and corner cosine, a ceiling for any student (bench/train_input_scale.py scores MD-Net against its teacher).
PRESETS: dict[str, MDNetConfig] = {
    "paper": MDNetConfig(width=1.0, input_scale=1.0),
    "cpu": MDNetConfig(width=0.5, input_scale=0.5),
    "cpu-fine": MDNetConfig(width=0.5, input_scale=0.5, desc_upsample=2),
    # cpu-fine at 0.75 of the image size, where the cpu-fine weights beat ORB on HPatches; the full-resolution pair
    # of convolutions thinned to 16 channels, since at 32 they alone take half the pass (bench/bench_frontend.py)
    "cpu-hires": MDNetConfig(width=0.5, input_scale=0.75, desc_upsample=2, stem_width=0.25),
    # cpu-hires with dilated context before the motion head (~60 -> ~280 px seen): on real streets "car or
    # wall" is decided by the surroundings (bench/mdnet_real_checks.py scores it on CamVid val)
    "cpu-street": MDNetConfig(
        width=0.5, input_scale=0.75, desc_upsample=2, stem_width=0.25, motion_dilations=(2, 4, 8)
    ),
}
# The preset whose packaged weights `vio run` uses: cpu-street, the first trained on real streets as well
# (frontend/weights/MODEL_CARD.md; bench/mdnet_real_checks.py measures it on real data).
DEFAULT_PRESET = "cpu-street"
