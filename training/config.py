"""The named training configurations: `street` (the shipped default weights: real CamVid streets, the EuRoC
excerpt and synthetic streets, the cpu-street network, <= 90 min on 2 cores), `quick` and `quick-street` (the
test suite, synthetic and real, < 2 min each), `hires`, `default` and `fine` (the synthetic-only cpu-hires, cpu and
cpu-fine networks, <= 60 min; they made the earlier defaults) and `paper` (the paper's network and schedule, for
a GPU).

Every value can be overridden from `vio train` flags through `dataclasses.replace`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

from mdvio.errors import InvalidValueError, MdvioError
from mdvio.shared_data import shared_data
from mdvio.training.synthetic_source import SequenceSpec

_STYLES = ("handheld", "car", "mav")


def _specs(worlds: tuple[str, ...], seeds: range, duration_s: float) -> tuple[SequenceSpec, ...]:
    """Sequences cycling through worlds and motion styles, one per seed."""
    return tuple(
        SequenceSpec(worlds[i % len(worlds)], seed, _STYLES[i % len(_STYLES)], duration_s)
        for i, seed in enumerate(seeds)
    )


@dataclass(frozen=True)
class TeacherConfig:
    """HardNet training on patch pairs mined from synthetic view pairs."""

    sequences: tuple[SequenceSpec, ...]
    views_per_sequence: int  # view pairs rendered per sequence
    pairs_per_view: int  # corners kept per view pair
    heldout_sequences: tuple[SequenceSpec, ...]
    steps: int
    batch_size: int = 128  # pairs per batch (HardNet's hardest-in-batch mining needs many)
    lr: float = 1e-3
    weight_decay: float = 1e-4
    margin: float = 1.0  # HardNet's triplet margin
    max_rot_deg: float = 12.0  # second view: random rotation up to this
    max_trans_m: float = 0.6  # and translation up to this (scaled per axis, forward x2)
    warp_rot_deg: float = 0.0  # second patch also cut rotated by up to this about its centre, deg
    warp_log2_scale: float = 0.0  # ... and scaled by 2^(+-this)
    seed: int = 0
    max_minutes: float | None = None  # wall-clock cap on the optimisation; the lr decay follows time then
    input_scale: float | None = None  # image resize before mining patches; None = the student preset's
    real_folders: tuple[str, ...] = ()  # real frames for homography pairs (`real_patches.image_paths`)
    real_views_per_folder: int = 0  # frames warped per folder
    real_pairs_per_view: int = 120
    real_warp: tuple[float, float, float] = (25.0, 0.4, 0.12)  # max rotation deg, log2 scale, perspective share


@dataclass(frozen=True)
class TrainConfig:
    """MD-Net training: data, the paper's loss and schedule, and the teacher used when none is given."""

    name: str
    preset: str  # frontend.mdnet.PRESETS key: network width and input scale
    sequences: tuple[SequenceSpec, ...]
    frames_per_sequence: int
    heldout_sequences: tuple[SequenceSpec, ...]
    heldout_frames_per_sequence: int
    teacher: TeacherConfig
    scales: tuple[float, ...] = (1.0, 0.75)  # scale augmentation, on top of the preset's input scale
    epochs: int = 100  # E of the schedule
    batches_per_epoch: int = 25
    batch_size: int = 16
    crop_hw: tuple[int, int] = (96, 128)  # training crops at network resolution, multiples of 8
    lr0: float = 0.01
    lr_decay_base: float = 0.01  # b in l_e = l_0 b^(e/E)
    weight_decay: float = 1e-6
    lambda_motion: float = 1.0
    lambda_desc: float = 1.0
    reweight: bool = True
    reweight_scale: str = "paper"  # or "unit-mean": see `losses.class_weights`
    reweight_power: float = 1.0  # w_j ~ N_j^-p: 1 the paper's, 0.5 its square root (`losses.class_weights`)
    seed: int = 0
    max_minutes: float | None = None  # wall-clock cap: the lr schedule follows the clock and stops at its end
    extra_data: tuple[str, ...] = field(default=())  # labelled folders (`datasets.labelled.images`), split train
    extra_scales: tuple[float, ...] = (1.0,)  # their scale augmentation, on top of the preset's input scale
    heldout_data: tuple[str, ...] = field(default=())  # labelled folders scored on their val split, never trained on
    distil_data: tuple[str, ...] = field(default=())  # unlabelled real frames: descriptor targets only (void labels)
    frames_per_folder: int | None = None  # cap per extra / held-out / distil folder, evenly spaced (None: all)

    def __post_init__(self) -> None:
        if self.reweight_scale not in ("paper", "unit-mean"):
            raise InvalidValueError(
                f"TrainConfig.reweight_scale: {self.reweight_scale!r}, expected 'paper' or 'unit-mean'"
            )
        if not 0.0 <= self.reweight_power <= 2.0:
            raise InvalidValueError(f"TrainConfig.reweight_power: {self.reweight_power}, expected a value in [0, 2]")


def _quick() -> TrainConfig:
    teacher = TeacherConfig(
        sequences=_specs(("dynamic",), range(101, 102), 10.0),
        views_per_sequence=3,
        pairs_per_view=64,
        heldout_sequences=_specs(("dynamic",), range(901, 902), 10.0),
        steps=12,
        batch_size=32,
    )
    return TrainConfig(
        name="quick",
        preset="cpu",
        sequences=_specs(("dynamic",), range(101, 103), 10.0),
        frames_per_sequence=4,
        heldout_sequences=_specs(("dynamic",), range(901, 902), 10.0),
        heldout_frames_per_sequence=3,
        teacher=teacher,
        scales=(1.0,),
        lr0=1e-3,  # as default: the paper's 0.01 makes these 50 steps erratic
        epochs=10,
        batches_per_epoch=5,
        batch_size=8,
        crop_hw=(96, 128),
    )


def _default() -> TrainConfig:
    teacher = TeacherConfig(
        sequences=_specs(("dynamic", "loop", "static"), range(201, 213), 20.0),
        views_per_sequence=8,
        pairs_per_view=120,
        heldout_sequences=_specs(("dynamic", "loop"), range(951, 953), 20.0),
        steps=400,
        batch_size=128,
        max_minutes=9.0,
    )
    return TrainConfig(
        name="default",
        preset="cpu",
        sequences=_specs(("dynamic", "loop", "static", "dynamic"), range(1, 13), 20.0),
        frames_per_sequence=16,  # more streets, fewer frames each: held-out streets are new ones
        heldout_sequences=_specs(("dynamic", "loop"), range(901, 905), 20.0),
        heldout_frames_per_sequence=8,
        teacher=teacher,
        # the paper's Adam lr 0.01 stalls on this data, and with lambda_D = 1 the (1/K)-scaled MSE barely moves
        # the backbone (bench/train_compare_weights.py scores held-out IoU and the student-teacher cosine)
        lr0=1e-3,
        lambda_desc=128.0,  # = sum over the K = 128 dimensions instead of their mean
        epochs=60,
        batches_per_epoch=25,
        batch_size=16,
        crop_hw=(96, 128),
        max_minutes=20.0,
    )


def _paper() -> TrainConfig:
    teacher = TeacherConfig(
        sequences=_specs(("dynamic", "loop", "static"), range(201, 261), 30.0),
        views_per_sequence=20,
        pairs_per_view=200,
        heldout_sequences=_specs(("dynamic", "loop"), range(951, 955), 30.0),
        steps=20000,
        batch_size=512,
    )
    return TrainConfig(
        name="paper",
        preset="paper",
        sequences=_specs(("dynamic", "loop", "static", "dynamic"), range(1, 61), 30.0),
        frames_per_sequence=40,
        heldout_sequences=_specs(("dynamic", "loop"), range(901, 911), 30.0),
        heldout_frames_per_sequence=10,
        teacher=teacher,
        epochs=100,
        batches_per_epoch=150,
        batch_size=16,
        crop_hw=(240, 320),
    )


def _fine() -> TrainConfig:
    """`default` on the cpu-fine network (8 px descriptor grid), trained longer since `default` stops short of
    convergence; its teacher trains 3x longer, on second patches also rotated (+-20 deg) and scaled (2^+-0.3): the
    rendered pairs hardly rotate in the image, HPatches' pairs do (bench/train_input_scale.py scores HPatches)."""
    base = _default()
    teacher = replace(base.teacher, steps=1200, max_minutes=12.0, warp_rot_deg=20.0, warp_log2_scale=0.3)
    return replace(base, name="fine", preset="cpu-fine", epochs=140, teacher=teacher)


def _hires() -> TrainConfig:
    """`fine` on the cpu-hires network: 0.75 of the image size for the student's frames, the full-resolution stem
    thinned to 16 channels; the teacher as `fine`'s, patches mined at 0.5. The student gets 30 minutes and
    l_0 3e-3: it is short of steps, not of data."""
    base = _fine()
    teacher = replace(base.teacher, input_scale=0.5)
    return replace(base, name="hires", preset="cpu-hires", max_minutes=30.0, lr0=3e-3, teacher=teacher)


def _street() -> TrainConfig:
    """Real streets and the synthetic ones: CamVid's train split (480x360 street video) at three scales for
    both heads, the EuRoC excerpt's frames for the descriptor head only, `hires`'s synthetic streets for exact
    labels and EuRoC's 752x480 geometry; the teacher also learns from homographic pairs of those real frames.
    The cpu-street network (dilated context), larger crops for that context, half-strength class weights
    (w^0.5: the paper's full weights cost the smallest class, bench/train_reweight_ablation.py). CamVid's val split
    is scored, never trained on."""
    base = _hires()
    real = (shared_data("camvid"), shared_data("euroc_v101_micro"))
    teacher = replace(base.teacher, real_folders=real, real_views_per_folder=80)
    return replace(
        base,
        name="street",
        preset="cpu-street",
        teacher=teacher,
        extra_data=(shared_data("camvid"),),
        extra_scales=(0.75, 1.0, 4.0 / 3.0),
        heldout_data=(shared_data("camvid"),),
        distil_data=(shared_data("euroc_v101_micro"),),
        reweight_power=0.5,
        crop_hw=(160, 224),
        batch_size=8,
        epochs=400,
        max_minutes=40.0,
    )


def _quick_street() -> TrainConfig:
    """`quick` on a few CamVid frames (train for both heads, val scored) and the cpu-street network: the test
    suite's check that real-data training runs end to end and learns."""
    base = _quick()
    return replace(
        base,
        name="quick-street",
        preset="cpu-street",
        extra_data=(shared_data("camvid"),),
        heldout_data=(shared_data("camvid"),),
        frames_per_folder=12,
        reweight_power=0.5,
    )


Config = TypeVar("Config", TrainConfig, TeacherConfig)

CONFIGS = {
    "quick": _quick,
    "quick-street": _quick_street,
    "default": _default,
    "fine": _fine,
    "hires": _hires,
    "street": _street,
    "paper": _paper,
}


def override(cfg: Config, **values: object) -> Config:
    """`cfg` (a `TrainConfig` or `TeacherConfig`) with every non-None value of `values` replaced."""
    # field types vary per key (CLI values), so the dataclass constructor is what checks them
    changes: dict[str, Any] = {k: v for k, v in values.items() if v is not None}
    return replace(cfg, **changes)


def get_config(name: str) -> TrainConfig:
    """The configuration called `name` (`CONFIGS`)."""
    if name not in CONFIGS:
        raise MdvioError(f"--config {name!r}: not one of {', '.join(CONFIGS)}")
    return CONFIGS[name]()
