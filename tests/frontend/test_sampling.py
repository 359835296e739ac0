"""Bilinear sampling of network maps at pixel positions."""

from __future__ import annotations

import numpy as np
import torch

from mdvio.frontend.sampling import sample_descriptors, sample_map


def _ramp_map(h: int, w: int) -> torch.Tensor:
    """Channel 0 = column index, channel 1 = row index, `(1, 2, h, w)`."""
    rows, cols = torch.meshgrid(
        torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij"
    )
    return torch.stack([cols, rows])[None]


def test_sampling_a_linear_map_recovers_the_cell_coordinate(rng):
    fmap = _ramp_map(12, 20)
    uv = rng.uniform([10, 10], [140, 80], (50, 2))
    got = sample_map(fmap, uv, stride=8, offset=3.5).numpy()
    np.testing.assert_allclose(got, (uv - 3.5) / 8, atol=1e-4)


def test_input_scale_maps_original_pixels_to_the_resized_image(rng):
    fmap = _ramp_map(12, 20)
    uv = rng.uniform([20, 20], [300, 160], (50, 2))
    got = sample_map(fmap, uv, stride=8, offset=3.5, input_scale=0.5).numpy()
    resized = (uv + 0.5) * 0.5 - 0.5
    np.testing.assert_allclose(got, (resized - 3.5) / 8, atol=1e-4)


def test_outside_positions_clamp_to_the_border_and_empty_input_works():
    fmap = _ramp_map(4, 5)
    got = sample_map(fmap, np.array([[-50.0, -50.0], [500.0, 500.0]]), stride=8, offset=3.5).numpy()
    np.testing.assert_allclose(got, [[0, 0], [4, 3]], atol=1e-5)
    assert sample_map(fmap, np.zeros((0, 2)), 8, 3.5).shape == (0, 2)


def test_sampled_descriptors_are_unit_and_interpolate_between_cells():
    desc = torch.zeros(1, 4, 2, 2)
    desc[0, 0, :, 0] = 1.0  # left column points along e0
    desc[0, 1, :, 1] = 1.0  # right column along e1
    mid = sample_descriptors(desc, np.array([[7.5, 3.5]]), stride=8, offset=3.5)[0].numpy()
    np.testing.assert_allclose(mid, [np.sqrt(0.5), np.sqrt(0.5), 0, 0], atol=1e-5)
