"""Every tunable of the frontend, with its unit and what it does, in one section per stage; defaults are for a
752x480, 20 Hz camera on 2 CPU cores."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from mdvio.frontend.mdnet_presets import DEFAULT_PRESET, PRESETS
from mdvio.frontend.motion_filter import DropRule
from mdvio.tunables import Tunables, section, tunable

# oracle: the label images of a synthetic sequence; motion-oracle: its truth of motion (moving_now images)
ClassifierName = Literal["mdnet", "oracle", "motion-oracle", "none"]
Descriptor = Literal["mdnet", "orb", "freak", "none"]
VerifyReference = Literal["last", "first"]
MDNetRuntime = Literal["torch", "onnxruntime"]
CLASSIFIERS: tuple[str, ...] = get_args(ClassifierName)
DESCRIPTORS: tuple[str, ...] = get_args(Descriptor)


@dataclass
class DetectionConfig(Tunables):
    """FAST corners: how many, spread how, and on which frames."""

    fast_threshold: int = tunable(20, "FAST intensity difference", unit="grey levels", le=255)
    max_features: int = tunable(200, "cap on live tracks per frame", gt=0)
    grid_rows: int = tunable(6, "rows of the bucketing grid that spreads corners evenly", gt=0)
    grid_cols: int = tunable(8, "... and its columns", gt=0)
    min_distance_px: int = tunable(12, "new corners keep this far from existing tracks", unit="px")
    border_px: int = tunable(16, "no corner closer to the image border (half a HardNet window)", unit="px")
    redetect_ratio: float = tunable(0.7, "detect new corners when live tracks < ratio * max_features", le=1)
    detect_interval_frames: int = tunable(
        3, "... but at most every this many frames (each detection runs MD-Net)", gt=0
    )
    starved_ratio: float = tunable(0.3, "... unless live tracks < ratio * max_features: then detect at once", le=1)


@dataclass
class TrackingConfig(Tunables):
    """KLT tracking from frame to frame."""

    klt_win_px: int = tunable(21, "KLT window side", unit="px", gt=0)
    klt_levels: int = tunable(3, "pyramid levels above the base image")
    fb_max_px: float = tunable(0.5, "forward-backward tolerance", unit="px", gt=0)


@dataclass
class StereoConfig(Tunables):
    """Left -> right matches of the live tracks (only when the caller gives a right image)."""

    stereo_win_px: int = tunable(15, "KLT window left -> right", unit="px", gt=0)
    stereo_max_epipolar_px: float = tunable(1.5, "Sampson distance bound of a left/right pair", unit="px", gt=0)
    # looser than the temporal one: the two exposures differ and the right image is only brightness-matched
    stereo_fb_max_px: float = tunable(1.0, "forward-backward tolerance of a left -> right match", unit="px", gt=0)


@dataclass
class RansacConfig(Tunables):
    """The two-view RANSAC that rejects tracks inconsistent with the camera's motion."""

    ransac_threshold_px: float = tunable(1.0, "Sampson distance bound (divided by the focal length)", unit="px", gt=0)
    ransac_confidence: float = tunable(0.999, "success probability of the 5-point RANSAC", gt=0, le=1)
    use_rotation_prior: bool = tunable(True, "use the IMU rotation (2-point RANSAC) when the caller gives it")


@dataclass
class ClassificationConfig(Tunables):
    """The corner classifier (MD-Net or a label oracle), its weights, and on which frames it runs."""

    classifier: ClassifierName = tunable(
        "mdnet", "corner classifier: mdnet | oracle (synthetic label images) | motion-oracle (their motion) | none"
    )
    weights: str | None = tunable(None, "MD-Net weights file; null: the packaged default")
    preset: str = tunable(
        DEFAULT_PRESET, f"MD-Net preset of the packaged weights: {' | '.join(PRESETS)}", choices=tuple(PRESETS)
    )
    input_scale: float | None = tunable(None, "image scale MD-Net runs at; null: its weights' own", ge=0.1, le=2.0)
    classify_every_n: int = tunable(5, "also classify on every n-th frame (re-check tracks); 0 = only when detecting")
    prob_smoothing: float = tunable(
        0.5, "weight of the newest class probabilities when a track is re-classified", gt=0, le=1
    )


@dataclass
class FilterConfig(Tunables):
    """The motion filter: which classified corners are dropped, and whether the motion belief has a say."""

    motion_filter: bool = tunable(True, "drop corners not classified static (false: the ablation's 'off')")
    # both None: the paper's argmax rule; picked on half of CamVid val by bench/filter_rule_sweep.py, see
    # frontend/motion_filter.py for why two bounds
    drop_unstable_at: float | None = tunable(
        0.75, "drop a corner whose P(unstable) reaches this; null: never for this class", le=1
    )
    drop_moving_at: float | None = tunable(
        0.25, "drop a corner whose P(moving) reaches this; null: never (both null: argmax)", le=1
    )
    # the motion belief: backend/motion_belief.py says how looks and geometry combine, backend.motion tunes it;
    # off by default until it beats looks alone on the streets (bench/bench_motion_belief.py, docs/results.md)
    motion_evidence: bool = tunable(
        False,
        "moving-looking corners are tracked too and each track's geometry decides with its looks (false: looks alone)",
    )

    @property
    def drop_rule(self) -> DropRule | None:
        """The motion filter's threshold rule, or None for argmax (a bound left None never drops its class)."""
        if self.drop_unstable_at is None and self.drop_moving_at is None:
            return None
        never = float("inf")
        return DropRule(
            never if self.drop_unstable_at is None else self.drop_unstable_at,
            never if self.drop_moving_at is None else self.drop_moving_at,
        )

    @property
    def belief_decides(self) -> bool:
        """Whether the motion belief judges motion: the filter is on and `motion_evidence` too."""
        return self.motion_filter and self.motion_evidence

    @property
    def unstable_only_rule(self) -> DropRule:
        """The tracker's rule with `motion_evidence`: drop unstable corners only (whether a track moves is the
        belief's call); under the argmax rule, those more likely unstable than not."""
        return DropRule(0.5 if self.drop_unstable_at is None else self.drop_unstable_at, float("inf"))


@dataclass
class VerificationConfig(Tunables):
    """Descriptors that verify tracks on classified frames."""

    descriptor: Descriptor = tunable("mdnet", "descriptor verifying tracks: mdnet | orb | freak | none")
    # KLT tracks drift and views change as a track ages; a reference that follows the track is blind to both
    # (bench/bench_track_drift.py), but whether "first" buys accuracy depends on the weights and the bound
    # (bench/bench_pipeline_seeds.py), so the default keeps "last"
    verify_reference: VerifyReference = tunable(
        "last", "compare with the track's last check (last) or its first descriptor (first)"
    )
    descriptor_max_distance: float | None = tunable(
        None, "drop bound of the descriptor distance; null: the descriptor's own (MD-Net: L2 1.0)", gt=0
    )


@dataclass
class InferenceConfig(Tunables):
    """How MD-Net runs."""

    torch_threads: int = tunable(2, "torch.set_num_threads for MD-Net (and ONNX Runtime's threads)", gt=0)
    # the same outputs to float rounding; on this project's 2-core CPU neither is faster inside the pipeline
    # (docs/results.md, "MD-Net runtimes and CPU per process"), so torch, which needs no export, stays;
    # onnxruntime needs `pip install mdvio[onnx]` and exports the graph of a set of weights on its first run
    runtime: MDNetRuntime = tunable("torch", "who runs MD-Net's pass: torch | onnxruntime")
    # the frames go on being tracked while the pass runs (frontend/frontend.py says how its corners wait);
    # bench/bench_pipeline.py --config times it against 0
    verdict_latency_frames: int = tunable(
        0, "frames MD-Net's pass may take, in a thread, before its verdict applies; 0: the frame waits for it", ge=0
    )


@dataclass
class FrontendConfig(Tunables):
    """Every knob of the frontend pipeline, one section per stage."""

    detection: DetectionConfig = section(DetectionConfig, "FAST corners")
    tracking: TrackingConfig = section(TrackingConfig, "KLT tracking")
    stereo: StereoConfig = section(StereoConfig, "left -> right matches (stereo runs only)")
    ransac: RansacConfig = section(RansacConfig, "two-view RANSAC")
    classification: ClassificationConfig = section(ClassificationConfig, "corner classifier, weights, schedule")
    filter: FilterConfig = section(FilterConfig, "motion filter, motion belief")
    verification: VerificationConfig = section(VerificationConfig, "descriptors verifying tracks")
    inference: InferenceConfig = section(InferenceConfig, "MD-Net inference")
