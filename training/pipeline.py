"""What `vio train` and `vio train-teacher` do end to end: generate the data, get the teacher (given, or
trained), train MD-Net, evaluate, and write everything under one output folder.

Output folder: `teacher.pth` (official HardNet layout), `trainset.pt` / `heldout.pt` (cached prepared data),
`checkpoint.pt` (every epoch), `mdnet.pt` (`frontend.weights` format), `report.json` (metrics).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from mdvio.errors import InputError
from mdvio.frontend.mdnet import PRESETS, MDNet
from mdvio.frontend.weights import load_mdnet, save_mdnet
from mdvio.training.config import TrainConfig
from mdvio.training.data import PreparedSet, distil_frames, folder_frames, prepare, synthetic_frames
from mdvio.training.distributed import current, wait_for_main
from mdvio.training.evaluate import (
    corner_cosine,
    iou_from_confusion,
    majority_iou,
    recall_precision_from_confusion,
    segmentation_confusions,
)
from mdvio.training.hardnet import HardNetDense, load_hardnet
from mdvio.training.matching import sequence_accuracy
from mdvio.training.teacher_train import train_teacher
from mdvio.training.trainer import train_student


def input_scale(cfg: TrainConfig) -> float:
    """The resize from camera images to network resolution for the configured preset."""
    return PRESETS[cfg.preset].input_scale


def teacher_scale(cfg: TrainConfig) -> float:
    """The resize from camera images to the teacher's patch-mining resolution (the student's unless set)."""
    return input_scale(cfg) if cfg.teacher.input_scale is None else cfg.teacher.input_scale


def get_teacher(cfg: TrainConfig, out_dir: Path, teacher_path: str | None, device: str, log) -> tuple[Path, dict]:
    """The teacher checkpoint to distil from: the user's, one already in `out_dir`, or a freshly trained one."""
    if teacher_path is not None:
        return Path(teacher_path), {"source": str(teacher_path)}
    path = out_dir / "teacher.pth"
    if path.is_file():
        return path, {"source": str(path), "reused": True}
    log(f"training the HardNet teacher (<= {cfg.teacher.steps} steps, cap {cfg.teacher.max_minutes} min) -> {path}")
    res = train_teacher(cfg.teacher, teacher_scale(cfg), path, device)
    info = {
        "source": "vio train-teacher",
        "train_pairs": res.n_train_pairs,
        "steps": len(res.losses),
        "loss_first": res.losses[0] if res.losses else None,
        "loss_last": float(np.mean(res.losses[-10:])) if res.losses else None,
        "heldout_pair_accuracy_init": res.heldout_accuracy_init,
        "heldout_pair_accuracy": res.heldout_accuracy,
        "wall_s": res.wall_s,
    }
    return path, info


def get_data(cfg: TrainConfig, out_dir: Path, teacher: HardNetDense, log) -> tuple[PreparedSet, PreparedSet]:
    """Training and held-out sets (rendered and run through the teacher once, then cached in `out_dir`)."""
    paths = out_dir / "trainset.pt", out_dir / "heldout.pt"
    stride = PRESETS[cfg.preset].desc_stride
    if all(p.is_file() for p in paths):
        cached = PreparedSet.load(paths[0]), PreparedSet.load(paths[1])
        if all(d.images[0].shape[0] // d.targets[0].shape[1] == stride for d in cached):
            return cached
        log(f"cached targets are not on the {stride}-px descriptor grid of preset {cfg.preset}: preparing anew")
    s = input_scale(cfg)
    log(f"rendering {len(cfg.sequences)} x {cfg.frames_per_sequence} training frames at scales {cfg.scales}")
    frames = synthetic_frames(list(cfg.sequences), cfg.frames_per_sequence, tuple(s * k for k in cfg.scales))
    for folder in cfg.extra_data:
        for k in cfg.extra_scales:
            frames += folder_frames(folder, s * k, "train", cfg.frames_per_folder)
    for folder in cfg.distil_data:
        frames += distil_frames(folder, s, cfg.frames_per_folder)
    heldout_frames = synthetic_frames(list(cfg.heldout_sequences), cfg.heldout_frames_per_sequence, (s,))
    log(f"teacher targets for {len(frames)} training and {len(heldout_frames)} held-out frames")
    train, heldout = prepare(frames, teacher, stride), prepare(heldout_frames, teacher, stride)
    train.save(paths[0])
    heldout.save(paths[1])
    return train, heldout


def real_heldout(cfg: TrainConfig, net: MDNet, teacher: HardNetDense) -> dict:
    """Per `cfg.heldout_data` folder (its val split, at the preset's input scale): IoU over pixels and at
    FAST corners, the answer-static baseline, and the student-teacher cosine."""
    out = {}
    for folder in cfg.heldout_data:
        frames = folder_frames(folder, input_scale(cfg), "val", cfg.frames_per_folder)
        conf, corner_conf = segmentation_confusions(net, frames)
        out[Path(folder).name] = {
            "frames": len(frames),
            "iou": iou_from_confusion(conf),
            **recall_precision_from_confusion(conf),
            "corner_iou": iou_from_confusion(corner_conf),
            "static_baseline_iou": majority_iou(frames, 2),
            "corner_cosine": corner_cosine(net, teacher, frames),
        }
    return out


def evaluate_all(
    net: MDNet, teacher: HardNetDense, train: PreparedSet, heldout: PreparedSet, hpatches, cfg: TrainConfig
) -> dict:
    """IoU (and the majority baseline), student-teacher cosine, the real held-out folders, and HPatches MMA
    when a folder is given."""
    frames = list(zip(heldout.images, heldout.labels, strict=True))
    majority = int(np.argmax(train.class_counts()))
    conf, corner_conf = segmentation_confusions(net, frames)
    report = {
        "heldout_iou": iou_from_confusion(conf),
        **{f"heldout_{k}": v for k, v in recall_precision_from_confusion(conf).items()},
        "heldout_corner_iou": iou_from_confusion(corner_conf),
        "heldout_corner_class_fraction": (corner_conf.sum(1) / max(corner_conf.sum(), 1)).tolist(),
        "majority_baseline_iou": majority_iou(frames, majority),
        "heldout_corner_cosine": corner_cosine(net, teacher, frames),
        "train_class_fraction": (train.class_counts() / train.class_counts().sum()).tolist(),
        "real_heldout": real_heldout(cfg, net, teacher),
    }
    if hpatches is not None and Path(hpatches).is_dir():
        report["hpatches"] = {"folder": str(hpatches), **sequence_accuracy(hpatches, net, teacher)}
    return report


def run_training(
    cfg: TrainConfig,
    out_dir: str | Path,
    teacher_path: str | None = None,
    device: str = "cpu",
    resume: bool = False,
    eval_only: bool = False,
    hpatches: str | Path | None = None,
    log=print,
) -> dict:
    """`vio train`: teacher, data, MD-Net, evaluation; returns (and writes to `report.json`) the report.

    In a process group (`torchrun`) rank 0 gets the teacher and prepares the data (cached in `out_dir`) while the
    others wait and then read them; all train; rank 0 alone evaluates and writes (the others return `{}`).
    """
    out_dir = Path(out_dir)
    rank = current()
    if eval_only and rank.world > 1:
        raise InputError("--eval-only runs in one process, not under torchrun")
    if eval_only and teacher_path is None and not (out_dir / "teacher.pth").is_file():
        # else get_teacher would train a new teacher, and the evaluation would not be the run's
        raise InputError(f"{out_dir}: --eval-only needs the run's teacher: none in the folder, pass --teacher FILE")
    if not rank.is_main:
        log = _quiet
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with wait_for_main(rank):  # the teacher and the data caches are made once, by rank 0
        teacher_file, teacher_info = get_teacher(cfg, out_dir, teacher_path, device, log)
        teacher = load_hardnet(teacher_file, dense=True)
        train, heldout = get_data(cfg, out_dir, teacher, log)
    report: dict = {"config": asdict(cfg), "teacher": teacher_info}
    if eval_only:
        net = load_mdnet(out_dir / "mdnet.pt")
        old = out_dir / "report.json"
        if old.is_file():
            report = json.loads(old.read_text()) | {"config": asdict(cfg)}
    else:
        log(f"training MD-Net ({cfg.preset}) for {cfg.epochs} epochs on {len(train)} frames in {rank.world} processes")
        result = train_student(cfg, train, out_dir, device, resume, rank=rank)
        if not rank.is_main:
            return {}
        net = result.net.cpu()
        report["training"] = {
            "history": result.history,
            "epochs_done": result.epochs_done,
            "stopped_by_time": result.stopped_by_time,
            "class_weights": result.weights,
            "student_wall_s": result.wall_s,
            "processes": rank.world,
        }
    report["evaluation"] = evaluate_all(net, teacher, train, heldout, hpatches, cfg)
    report["total_wall_s"] = report.get("total_wall_s", 0.0) + time.perf_counter() - t0
    if not eval_only:
        save_mdnet(out_dir / "mdnet.pt", net, {"config": cfg.name, "seed": cfg.seed, "reweight": cfg.reweight})
    (out_dir / "report.json").write_text(json.dumps(report, indent=2, default=str))
    return report


def _quiet(_: str) -> None:
    """The log of ranks other than 0: nothing."""


def torch_threads(n: int | None) -> None:
    """Limit intra-op threads (the CPU budget is 2 cores)."""
    if n:
        torch.set_num_threads(n)
