"""Training data: true correspondences between rendered views, cell-aligned crops and their teacher targets."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mdvio.errors import InputError
from mdvio.training.augment import photometric, random_cell_crop
from mdvio.training.data import PreparedSet, folder_frames, prepare, sample_batch, teacher_targets
from mdvio.training.hardnet import HardNetDense
from mdvio.training.patches import cut_patches, mine_sequence
from mdvio.training.synthetic_source import SequenceSpec
from tests.helpers import patch_ncc, shared_path


def test_mined_pairs_show_the_same_surface(rng):
    pairs = mine_sequence(SequenceSpec("dynamic", 5, "car", 10.0), 2, 40, rng, 0.5, 8.0, 0.4)
    assert pairs.shape[1:] == (2, 32, 32) and len(pairs) >= 40
    true = np.median(patch_ncc(pairs[:, 0], pairs[:, 1]))
    shuffled = np.median(patch_ncc(pairs[:, 0], np.roll(pairs[:, 1], 7, axis=0)))
    assert true > 0.5 and true > shuffled + 0.3, (true, shuffled)


@pytest.mark.parametrize("stride", [8, 4])  # 4: the cpu preset's finer descriptor grid
def test_crops_are_cell_aligned_and_targets_follow(rng, stride):
    torch.manual_seed(0)
    gray = rng.integers(0, 255, (64, 96)).astype(np.uint8)
    labels = rng.integers(0, 3, (64, 96)).astype(np.uint8)
    teacher = HardNetDense().eval()
    data = prepare([(gray, labels)], teacher, stride)
    for _ in range(5):
        r, c = random_cell_crop(rng, (64, 96), (32, 48))
        assert r % 8 == 0 and c % 8 == 0 and r + 32 <= 64 and c + 48 <= 96
    images, lab, tgt = sample_batch(data, np.random.default_rng(1), 3, (32, 48), photo=None)
    h, w = 32 // stride, 48 // stride
    assert images.shape == (3, 1, 32, 48) and lab.shape == (3, 32, 48) and tgt.shape == (3, 128, h, w)
    full = torch.from_numpy(teacher_targets(teacher, gray, stride).astype(np.float32))
    for k in range(3):  # find where each crop came from: its image and its targets come from the same place
        hits = [
            (r, c)
            for r in range(0, 33, 8)
            for c in range(0, 49, 8)
            if np.array_equal(images[k, 0].numpy() * 255.0, gray[r : r + 32, c : c + 48].astype(np.float32))
        ]
        assert len(hits) == 1
        r, c = hits[0]
        rc, cc = r // stride, c // stride
        torch.testing.assert_close(tgt[k], full[:, rc : rc + h, cc : cc + w], atol=2e-3, rtol=0)
        assert np.array_equal(lab[k].numpy(), labels[r : r + 32, c : c + 48])


def test_photometric_changes_stay_in_range(rng):
    gray = rng.integers(0, 255, (40, 40)).astype(np.uint8)
    out = photometric(rng, gray)
    assert out.dtype == np.float32 and out.min() >= 0 and out.max() <= 255
    assert not np.allclose(out, gray)


def test_extra_data_folders_read_cityscapes_layout_and_reject_others(tmp_path):
    frames = folder_frames(shared_path("cityscapes_sample"), 0.5, split="val")
    ((gray, labels),) = frames
    assert gray.shape == labels.shape == (64, 128)  # 0.5 x (128, 256), already a multiple of the stride
    assert set(np.unique(labels)) <= {0, 1, 2, 255}
    with pytest.raises(InputError, match="not a labelled layout"):
        folder_frames(tmp_path, 0.5)


def test_warped_patches_rotate_and_scale_about_the_centre_pixel(rng):
    img = rng.uniform(0, 255, (90, 110)).astype(np.float32)
    uv = np.array([[50.3, 40.7], [60.0, 45.0]])
    plain = cut_patches(img, uv)
    np.testing.assert_allclose(cut_patches(img, uv, np.zeros(2), np.ones(2)), plain, atol=1e-3)
    turned = cut_patches(img, uv, np.full(2, 180.0), np.ones(2))  # pixel 16 + d shows 16 - d
    np.testing.assert_allclose(turned[:, 1:, 1:], plain[:, 1:, 1:][:, ::-1, ::-1], atol=1e-2)
    zoomed = cut_patches(img, uv[1:], np.zeros(1), np.full(1, 2.0))  # integer centre: pixel 16 + d shows 16 + d/2
    np.testing.assert_allclose(zoomed[0, 16::2, 16::2], plain[1, 16:24, 16:24], atol=1e-2)


def test_prepared_sets_round_trip_through_their_file(tmp_path, rng):
    images = [rng.integers(0, 255, (16, 24)).astype(np.uint8), rng.integers(0, 255, (24, 16)).astype(np.uint8)]
    labels = [np.full((16, 24), 2, np.uint8), np.full((24, 16), 255, np.uint8)]
    targets = [rng.standard_normal((128, 4, 6)).astype(np.float16), rng.standard_normal((128, 6, 4)).astype(np.float16)]
    PreparedSet(images, labels, targets[:1] + [targets[1][:, :, ::-1]]).save(tmp_path / "set.pt")  # a strided view
    back = PreparedSet.load(tmp_path / "set.pt")
    for a, b in zip(images + labels, back.images + back.labels, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(back.targets[1], targets[1][:, :, ::-1])
    assert back.targets[0].dtype == np.float16 and back.class_counts().tolist() == [0, 0, 16 * 24]
