"""HardNet: official-layout checkpoints, the patch network, and the dense teacher matching it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch
from torch import nn

from mdvio.errors import InputError
from mdvio.frontend.sampling import sample_descriptors
from mdvio.training.hardnet import (
    HardNetDense,
    HardNetPatch,
    dense_cell_to_pixel,
    load_hardnet,
    local_normalize,
    save_official_checkpoint,
)
from tests.helpers import shared_path

EUROC_FRAME = "1403715273262142976.png"


def _euroc_crop() -> torch.Tensor:
    """A 224x320 crop of a real EuRoC frame, `(1, 1, H, W)` in [0, 1]."""
    img = cv2.imread(str(shared_path("euroc_v101_micro", "mav0", "cam0", "data", EUROC_FRAME)), cv2.IMREAD_GRAYSCALE)
    return torch.from_numpy(img[100:324, 200:520].copy()).float()[None, None] / 255.0


def _calibrated_patch_net(image: torch.Tensor) -> HardNetPatch:
    """A seeded HardNet whose BatchNorm statistics were estimated on real patches (as training leaves them)."""
    torch.manual_seed(0)
    net = HardNetPatch()
    for m in net.modules():
        if isinstance(m, nn.BatchNorm2d):
            m.momentum = None  # cumulative average over the one calibration batch
    patches = image.unfold(2, 32, 16).unfold(3, 32, 16).reshape(-1, 1, 32, 32)
    net.train()
    with torch.no_grad():
        net(patches)
    return net.eval()


def test_official_layout_checkpoint_loads_into_both_networks(tmp_path):
    image = _euroc_crop()
    patch_net = _calibrated_patch_net(image)
    path = save_official_checkpoint(tmp_path / "checkpoint_liberty.pth", patch_net, epoch=10)
    ckpt = torch.load(path, weights_only=True)
    assert {"features.0.weight", "features.1.running_mean", "features.19.weight", "features.20.running_var"} <= set(
        ckpt["state_dict"]
    )
    dense = load_hardnet(path)
    patch = load_hardnet(path, dense=False)
    assert isinstance(dense, HardNetDense) and not dense.training and isinstance(patch, HardNetPatch)
    torch.testing.assert_close(dense.features[20].running_var, patch_net.features[20].running_var)
    # DataParallel checkpoints carry a "module." prefix
    torch.save({"state_dict": {f"module.{k}": v for k, v in patch_net.state_dict().items()}}, tmp_path / "dp.pth")
    torch.testing.assert_close(load_hardnet(tmp_path / "dp.pth").features[0].weight, patch_net.features[0].weight)


def test_bad_hardnet_checkpoints_raise_input_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_hardnet(tmp_path / "none.pth")
    torch.save({"state_dict": {"conv.weight": torch.zeros(1)}}, tmp_path / "other.pth")
    with pytest.raises(InputError, match="features"):
        load_hardnet(tmp_path / "other.pth")
    torch.save({"state_dict": {"features.0.weight": torch.zeros(3, 3)}}, tmp_path / "shape.pth")
    with pytest.raises(InputError, match="do not fit"):
        load_hardnet(tmp_path / "shape.pth")


def test_patch_network_gives_unit_128d_descriptors_independent_of_brightness():
    image = _euroc_crop()
    net = _calibrated_patch_net(image)
    patches = image[:, :, :64, :64].unfold(2, 32, 32).unfold(3, 32, 32).reshape(-1, 1, 32, 32)
    with torch.inference_mode():
        d = net(patches)
        d_bright = net(0.5 * patches + 0.3)  # per-patch normalisation removes gain and offset
    assert d.shape == (4, 128)
    torch.testing.assert_close(d.norm(dim=1), torch.ones(4))
    torch.testing.assert_close(d, d_bright, atol=1e-4, rtol=0)


def test_dense_teacher_on_a_single_patch_equals_the_patch_network_exactly():
    image = _euroc_crop()
    patch_net = _calibrated_patch_net(image)
    dense = HardNetDense().eval()
    dense.load_state_dict(patch_net.state_dict())
    patches = image.unfold(2, 32, 48).unfold(3, 32, 48).reshape(-1, 1, 32, 32)[:8]
    with torch.inference_mode():
        expected = patch_net(patches)
        for k, patch in enumerate(patches):
            dense_map = dense(patch[None])
            assert dense_map.shape == (1, 128, 8, 8)
            # cell 3 sees the whole 32x32 image: the patch centred at pixel 16
            assert dense_cell_to_pixel(3) == 16
            torch.testing.assert_close(dense_map[0, :, 3, 3], expected[k], atol=1e-5, rtol=0)
            sampled = sample_descriptors(dense_map, np.array([[16.0, 16.0]]), stride=4, offset=4)[0]
            torch.testing.assert_close(sampled, expected[k], atol=1e-5, rtol=0)


def test_local_normalisation_is_per_patch_normalisation_in_each_window(rng):
    image = torch.from_numpy(rng.uniform(0, 1, (1, 1, 40, 48))).float()
    normed = local_normalize(image)
    v, u = 20, 25  # an interior pixel: its window is rows 4..35, cols 9..40
    window = image[0, 0, v - 16 : v + 16, u - 16 : u + 16]
    expected = (image[0, 0, v, u] - window.mean()) / (window.std() + 1e-7)
    torch.testing.assert_close(normed[0, 0, v, u], expected, atol=1e-5, rtol=0)


def test_dense_teacher_on_a_real_image_approximates_the_patch_network():
    """Inside an image the dense net sees real neighbours where the patch net sees zero padding, and a
    per-pixel instead of a per-patch normalisation: close, not equal. Its descriptor at a pixel must still be
    nearer the patch descriptor than the dense descriptors one cell away, and usually the nearest of all."""
    image = _euroc_crop()
    patch_net = _calibrated_patch_net(image)
    dense = HardNetDense().eval()
    dense.load_state_dict(patch_net.state_dict())
    gen = np.random.default_rng(3)
    with torch.inference_mode():
        dense_map = dense(image)[0]
        h, w = dense_map.shape[1:]
        cells = np.stack([gen.integers(4, h - 5, 60), gen.integers(4, w - 5, 60)], axis=1)
        centres = dense_cell_to_pixel(cells)
        patches = torch.stack([image[0, :, v - 16 : v + 16, u - 16 : u + 16] for v, u in centres])
        d_patch = patch_net(patches)
        flat = dense_map.reshape(128, -1)
        sims = d_patch @ flat  # (60, h*w)
    own = sims[np.arange(60), cells[:, 0] * w + cells[:, 1]]
    shifted = sims[np.arange(60), cells[:, 0] * w + cells[:, 1] + 1]
    nearest = sims.argmax(dim=1).numpy()
    hits = np.mean(nearest == cells[:, 0] * w + cells[:, 1])
    assert float(own.median()) > 0.4
    assert float((own > shifted).float().mean()) > 0.8
    assert hits > 0.6  # among ~4500 cells, chance is 0.02 %
