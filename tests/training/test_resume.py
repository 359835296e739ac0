"""A resumed run reproduces an uninterrupted one bit for bit (same seed, tiny config, real rendered frames)."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from mdvio.frontend.mdnet import PRESETS
from mdvio.training.config import get_config
from mdvio.training.data import prepare, synthetic_frames
from mdvio.training.hardnet import HardNetDense
from mdvio.training.trainer import _progress, train_student


def _tiny_set():
    cfg = get_config("quick")
    frames = synthetic_frames(list(cfg.sequences[:1]), 2, (0.5,))
    torch.manual_seed(3)
    return prepare(frames, HardNetDense(), PRESETS[cfg.preset].desc_stride)


def test_resume_matches_uninterrupted_run(tmp_path):
    torch.set_num_threads(2)
    data = _tiny_set()
    cfg = replace(get_config("quick"), epochs=3, batches_per_epoch=2, batch_size=4, crop_hw=(64, 96), seed=7)
    full = train_student(cfg, data, tmp_path / "full", progress=False)
    # stopped after the first epoch, as a killed run would have left it
    cut = train_student(cfg, data, tmp_path / "cut", progress=False, stop_after=1)
    assert cut.epochs_done == 1 and len(cut.history) == 1
    resumed = train_student(cfg, data, tmp_path / "cut", resume=True, progress=False)
    assert resumed.epochs_done == 3
    assert [h["loss"] for h in resumed.history] == [h["loss"] for h in full.history]
    for (name, a), (_, b) in zip(full.net.state_dict().items(), resumed.net.state_dict().items(), strict=True):
        assert torch.equal(a, b), name
    # a different seed gives a different run: the comparison above can fail
    other = train_student(replace(cfg, seed=8), data, tmp_path / "other", progress=False)
    assert other.history[0]["loss"] != full.history[0]["loss"]


def test_wall_clock_cap_ends_the_schedule_cleanly(tmp_path):
    torch.set_num_threads(2)
    data = _tiny_set()
    cfg = replace(get_config("quick"), epochs=500, batches_per_epoch=1, batch_size=2, crop_hw=(64, 96), seed=7)
    res = train_student(replace(cfg, max_minutes=0.01), data, tmp_path / "capped", progress=False)
    assert res.stopped_by_time and 1 <= res.epochs_done < 500
    # the cap is checked at each epoch's start: every epoch but the last began before it, the next one after it
    cap_s = 0.01 * 60
    assert sum(h["seconds"] for h in res.history[:-1]) < cap_s <= res.wall_s
    lrs = [h["lr"] for h in res.history]
    assert lrs == sorted(lrs, reverse=True) and lrs[0] == pytest.approx(cfg.lr0, rel=0.05)
    # each epoch's rate is at least as far down the schedule as the time its predecessors took (how many epochs
    # fit in the cap depends on the machine's load; the schedule's end at the cap is checked without a clock below)
    for e, lr in enumerate(lrs):
        assert lr <= cfg.lr0 * cfg.lr_decay_base ** (sum(h["seconds"] for h in res.history[:e]) / cap_s) * (1 + 1e-9)
    assert _progress(0, replace(cfg, max_minutes=0.01), elapsed_s=cap_s) == 1.0
    assert _progress(0, replace(cfg, max_minutes=0.01), elapsed_s=cap_s / 2) == pytest.approx(0.5)
    assert (tmp_path / "capped" / "checkpoint.pt").is_file()
