"""Training sets for MD-Net: labelled grayscale frames at network resolution with cached teacher targets.

Frames come from the synthetic renderer (`synthetic_source`), Cityscapes-layout folders (`datasets.labelled.cityscapes`,
which is also what `vio synth` writes beside its EuRoC folders) or EuRoC folders with `mav0/cam0/labels/`.
The teacher (dense HardNet) is run once per clean frame and sampled at the centres of MD-Net's 8x8 cells, so a
cell-aligned crop of the frame has the matching crop of the targets.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from mdvio.classes import NUM_CLASSES, VOID
from mdvio.datasets.labelled.images import open_labelled, read_gray
from mdvio.frontend.mdnet import DESCRIPTOR_DIM, cell_offset_px
from mdvio.frontend.mdnet_presets import STRIDE
from mdvio.frontend.sampling import sample_descriptors
from mdvio.training.augment import PhotometricConfig, photometric, random_cell_crop
from mdvio.training.hardnet import DENSE_OFFSET_PX, DENSE_STRIDE, HardNetDense
from mdvio.training.real_patches import image_paths
from mdvio.training.synthetic_source import SequenceSpec, render_labelled, resize_pair

DEFAULT_PHOTOMETRIC = PhotometricConfig()

Frame = tuple[np.ndarray, np.ndarray]  # gray (H, W) uint8, motion labels (H, W) uint8


def crop_to_stride(gray: np.ndarray, labels: np.ndarray) -> Frame:
    """Drop the bottom/right rows and columns beyond a multiple of the network stride."""
    h, w = (gray.shape[0] // STRIDE) * STRIDE, (gray.shape[1] // STRIDE) * STRIDE
    return gray[:h, :w], labels[:h, :w]


def synthetic_frames(specs: list[SequenceSpec], frames_per_sequence: int, scales: tuple[float, ...]) -> list[Frame]:
    """Rendered frames of every sequence, each at every scale (scale augmentation), cropped to the stride."""
    frames = []
    for spec in specs:
        for gray, labels in render_labelled(spec, frames_per_sequence):
            frames += [crop_to_stride(*resize_pair(gray, labels, s)) for s in scales]
    return frames


def evenly_spaced(n_items: int, limit: int | None) -> list[int]:
    """Indices of at most `limit` items spread evenly over `n_items` (all of them when `limit` is None)."""
    if limit is None or limit >= n_items:
        return list(range(n_items))
    return sorted(set(np.linspace(0, n_items - 1, max(limit, 1)).round().astype(int).tolist()))


def folder_frames(root: str | Path, scale: float, split: str = "train", limit: int | None = None) -> list[Frame]:
    """Labelled frames of a folder in any layout `datasets.labelled.images.open_labelled` reads (Cityscapes,
    CamVid-style list files, EuRoC with motion labels), at most `limit` of them evenly spaced, resized by `scale`
    and cropped to the stride.

    Raises:
        InputError: when the folder is none of these layouts or holds no labelled frame.
    """
    ds = open_labelled(root, split, scale)
    return [crop_to_stride(*ds[i]) for i in evenly_spaced(len(ds), limit)]


def distil_frames(root: str | Path, scale: float, limit: int | None = None) -> list[Frame]:
    """Unlabelled real frames (`real_patches.image_paths`) with every label void: they train the descriptor
    head on real texture and leave the motion head alone."""
    paths = image_paths(root)
    frames = []
    for i in evenly_spaced(len(paths), limit):
        gray = read_gray(paths[i])
        gray, _ = resize_pair(gray, gray, scale)
        frames.append(crop_to_stride(gray, np.full_like(gray, VOID)))
    return frames


def to_tensor(gray: np.ndarray) -> torch.Tensor:
    """`(H, W)` grey levels (uint8 or float in [0, 255]) -> `(1, 1, H, W)` float32 in [0, 1], as at run time."""
    return torch.from_numpy(np.ascontiguousarray(gray, dtype=np.float32) / 255.0)[None, None]


def cell_centres(h_cells: int, w_cells: int, stride: int = STRIDE) -> np.ndarray:
    """Pixel centres `(h*w, 2)` (u, v) of the cells of a map with `stride`, row-major."""
    v, u = np.meshgrid(np.arange(h_cells), np.arange(w_cells), indexing="ij")
    return np.column_stack([u.ravel(), v.ravel()]).astype(np.float32) * stride + cell_offset_px(stride)


@torch.no_grad()
def teacher_targets(teacher: HardNetDense, gray: np.ndarray, stride: int = STRIDE) -> np.ndarray:
    """The teacher's unit descriptors at the centres of the descriptor cells (`stride`) of `gray (H, W)`:
    `(128, H/stride, W/stride)` float16."""
    dense = teacher(to_tensor(gray))
    h, w = gray.shape[0] // stride, gray.shape[1] // stride
    desc = sample_descriptors(dense, cell_centres(h, w, stride), DENSE_STRIDE, DENSE_OFFSET_PX)
    return desc.T.reshape(DESCRIPTOR_DIM, h, w).numpy().astype(np.float16)


@dataclass
class PreparedSet:
    """Frames at network resolution with their labels and teacher targets (lists, frames may differ in size)."""

    images: list[np.ndarray]
    labels: list[np.ndarray]
    targets: list[np.ndarray]

    def __len__(self) -> int:
        return len(self.images)

    def class_counts(self) -> np.ndarray:
        """Labelled pixels per class `(3,)` over the whole set (the N_j of the re-weighting)."""
        zero = np.zeros(NUM_CLASSES, np.int64)
        return sum((np.bincount(lab[lab < NUM_CLASSES], minlength=NUM_CLASSES) for lab in self.labels), zero)

    def save(self, path: str | Path) -> None:
        """Write the set to one `.pt` file, every array as a tensor: torch writes tensor storages straight to the
        file, where pickled numpy arrays are copied in memory several times over."""
        as_tensors = {k: [torch.from_numpy(np.ascontiguousarray(a)) for a in v] for k, v in self._fields().items()}
        torch.save(as_tensors, path)

    @staticmethod
    def load(path: str | Path) -> PreparedSet:
        """Read a set written by `save` (memory-mapped; sets written as numpy pickles by older versions too)."""
        try:
            d = torch.load(path, weights_only=True, mmap=True)
        except Exception:  # an older cache: numpy arrays in a pickle
            d = torch.load(path, weights_only=False)
        arrays = {
            k: [t.numpy() if isinstance(t, torch.Tensor) else t for t in d[k]] for k in ("images", "labels", "targets")
        }
        return PreparedSet(arrays["images"], arrays["labels"], arrays["targets"])

    def _fields(self) -> dict[str, list[np.ndarray]]:
        return {"images": self.images, "labels": self.labels, "targets": self.targets}


def prepare(frames: list[Frame], teacher: HardNetDense, desc_stride: int = STRIDE) -> PreparedSet:
    """Run the teacher on every frame and keep frames, labels and targets (on the student's descriptor grid,
    `desc_stride`) together."""
    teacher.eval()
    targets = [teacher_targets(teacher, gray, desc_stride) for gray, _ in frames]
    return PreparedSet([f[0] for f in frames], [f[1] for f in frames], targets)


def sample_batch(
    data: PreparedSet,
    rng: np.random.Generator,
    batch_size: int,
    crop_hw: tuple[int, int],
    photo: PhotometricConfig | None = DEFAULT_PHOTOMETRIC,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """A random batch of cell-aligned crops: images `(B, 1, h, w)` in [0, 1] (photometrically augmented),
    labels `(B, h, w)` int64, teacher targets `(B, 128, h/s, w/s)` float32 (s: the targets' stride)."""
    images, labels, targets = [], [], []
    for index in rng.integers(0, len(data), batch_size):
        gray, lab, tgt = data.images[index], data.labels[index], data.targets[index]
        r, c = random_cell_crop(rng, gray.shape, crop_hw)
        crop = gray[r : r + crop_hw[0], c : c + crop_hw[1]]
        images.append(photometric(rng, crop, photo) if photo is not None else crop.astype(np.float32))
        labels.append(lab[r : r + crop_hw[0], c : c + crop_hw[1]])
        s = gray.shape[0] // tgt.shape[1]  # crops start on the stride-8 grid, so on any finer one
        rc, cc = r // s, c // s
        targets.append(tgt[:, rc : rc + crop_hw[0] // s, cc : cc + crop_hw[1] // s])
    return (
        torch.from_numpy(np.stack(images)[:, None] / 255.0).float(),
        torch.from_numpy(np.stack(labels).astype(np.int64)),
        torch.from_numpy(np.stack(targets).astype(np.float32)),
    )
