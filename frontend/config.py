"""Frontend tunables, each with its unit; defaults are for a 752x480, 20 Hz camera on 2 CPU cores."""

from __future__ import annotations

from dataclasses import dataclass

from mdvio.frontend.motion_filter import DropRule

VERIFY_REFERENCES = ("last", "first")


@dataclass
class FrontendConfig:
    """Every knob of the frontend pipeline."""

    # FAST detection
    fast_threshold: int = 20  # FAST intensity difference, grey levels (0-255)
    max_features: int = 200  # cap on live tracks per frame
    grid_rows: int = 6  # bucketing grid (rows x cols) for an even spread
    grid_cols: int = 8
    min_distance_px: int = 12  # new corners keep this far from existing tracks, pixels
    border_px: int = 16  # no corner closer to the image border, pixels (half a HardNet window)
    redetect_ratio: float = 0.7  # detect new corners when live tracks < ratio * max_features
    detect_interval_frames: int = 3  # ... but at most every this many frames (each detection runs MD-Net)
    starved_ratio: float = 0.3  # ... unless live tracks < ratio * max_features: then detect at once

    # KLT tracking
    klt_win_px: int = 21  # window side, pixels
    klt_levels: int = 3  # pyramid levels above the base image
    fb_max_px: float = 0.5  # forward-backward tolerance, pixels

    # stereo (only when the caller gives a right image)
    stereo_win_px: int = 15  # KLT window left -> right, pixels
    stereo_max_epipolar_px: float = 1.5  # Sampson distance bound of a left/right pair, pixels

    # two-view RANSAC
    ransac_threshold_px: float = 1.0  # Sampson distance bound, pixels (divided by the focal length)
    ransac_confidence: float = 0.999  # success probability of the 5-point RANSAC
    use_rotation_prior: bool = True  # use the IMU rotation (2-point RANSAC) when the caller gives it

    # classification (MD-Net or the label oracle) and the motion filter
    classify_every_n: int = 5  # also classify on every n-th frame (re-check tracks); 0 = only when detecting
    motion_filter: bool = True  # drop corners not classified static (False = ablation "off")
    # drop a corner whose P(unstable) / P(moving) reaches these (both None: the paper's argmax rule); picked on
    # half of CamVid val by bench/filter_rule_sweep.py, see frontend/motion_filter.py for why two bounds
    drop_unstable_at: float | None = 0.75
    drop_moving_at: float | None = 0.25
    prob_smoothing: float = 0.5  # weight of the newest class probabilities when a track is re-classified (0-1]

    # descriptors, for track verification on classified frames
    descriptor: str = "mdnet"  # mdnet | orb | freak | none
    # KLT tracks drift and views change as a track ages; a reference that follows the track is blind to both
    # (bench/bench_track_drift.py), but whether "first" buys accuracy depends on the weights and the bound
    # (bench/bench_pipeline_seeds.py), so the default keeps "last"
    verify_reference: str = "last"  # last | first: compare with the track's last check or its first descriptor
    descriptor_max_distance: float | None = None  # drop bound; None = the descriptor's own (MD-Net: L2 1.0)

    # inference
    torch_threads: int = 2  # torch.set_num_threads for MD-Net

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
