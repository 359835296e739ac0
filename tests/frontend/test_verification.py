"""Descriptor verification of live tracks: a track that KLT lets drift is caught against its first descriptor."""

from __future__ import annotations

import glob

import cv2
import numpy as np
import pytest

from mdvio.calib.camera import make_camera
from mdvio.calib.euroc_defaults import EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION
from mdvio.errors import InvalidValueError
from mdvio.frontend.config import FrontendConfig, VerificationConfig
from mdvio.frontend.frontend import build_frontend
from mdvio.tunables import replaced

DRIFT_PX_PER_FRAME = 2.0
FRAMES = 12


def _camera():
    return make_camera("radtan", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION)


def _survivors(image: np.ndarray, reference: str) -> tuple[float, float]:
    """Share of drifting and of steady tracks alive after `FRAMES` frames of one still image.

    Every other track is pushed `DRIFT_PX_PER_FRAME` to the right after each frame, as a KLT track sliding along
    an edge; KLT on the identical next image keeps the pushed position, so only verification can catch it."""
    config = replaced(
        FrontendConfig(),
        filter={"motion_filter": False},
        classification={"classify_every_n": 1},  # classifier mdnet, the shipped default weights
        verification={"verify_reference": reference, "descriptor_max_distance": 0.7},
    )
    frontend = build_frontend(_camera(), config)
    frontend.process(0, image)
    inside = (frontend.tracks.uv[:, 0] > 60) & (frontend.tracks.uv[:, 0] < image.shape[1] - 60)
    drifting = set(frontend.tracks.ids[inside][::2].tolist())
    steady = set(frontend.tracks.ids[inside][1::2].tolist())
    for k in range(1, FRAMES):
        push = np.isin(frontend.tracks.ids, list(drifting))
        frontend.tracks.uv[push, 0] += DRIFT_PX_PER_FRAME
        frontend.process(k * 50_000_000, image)
    alive = set(frontend.tracks.ids.tolist())
    return len(alive & drifting) / len(drifting), len(alive & steady) / len(steady)


@pytest.mark.parametrize("reference", ["first", "last"])
def test_verification_against_the_first_descriptor_drops_drifting_tracks(synthetic_dynamic_3s, reference):
    first = sorted(glob.glob(str(synthetic_dynamic_3s / "mav0" / "cam0" / "data" / "*.png")))[0]
    image = cv2.imread(first, cv2.IMREAD_GRAYSCALE)
    drifting, steady = _survivors(image, reference)
    # 22 px of drift: against the first descriptor it shows, between checks 2 px apart it never does
    assert steady > 0.95
    if reference == "first":
        assert drifting < 0.3
    else:
        assert drifting > 0.95


def test_an_unknown_verification_reference_is_refused_when_the_config_is_built():
    with pytest.raises(InvalidValueError, match="verify_reference: 'birth' is not one of last, first"):
        VerificationConfig(verify_reference="birth")
