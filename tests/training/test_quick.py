"""The `quick` configuration end to end: teacher, synthetic data, MD-Net, evaluation, loadable outputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from mdvio.errors import InputError
from mdvio.frontend.weights import load_mdnet
from mdvio.training.config import get_config
from mdvio.training.hardnet import HardNetDense, load_hardnet
from mdvio.training.pipeline import run_training
from tests.helpers import shared_path

pytestmark = pytest.mark.slow  # the second CI tier: minutes of training or whole runs


def test_quick_config_trains_beats_majority_and_saves(tmp_path):
    torch.set_num_threads(2)
    report = run_training(get_config("quick"), tmp_path, hpatches=None, log=lambda _: None)
    history = report["training"]["history"]
    losses = [h["loss"] for h in history]
    assert len(losses) == get_config("quick").epochs
    assert np.mean(losses[-2:]) < losses[0], losses
    net = load_mdnet(tmp_path / "mdnet.pt")
    assert net.config.input_scale == 0.5
    ev = report["evaluation"]
    assert ev["heldout_iou"]["mean"] > ev["majority_baseline_iou"]["mean"] + 10.0, ev
    assert 0.0 < ev["heldout_corner_cosine"] <= 1.0
    # at the FAST corners, which sit on class boundaries, the quick net is far weaker than over pixels, but it
    # must still beat answering "static" at every corner
    assert sum(ev["heldout_corner_class_fraction"]) == pytest.approx(1.0)
    corner_mean = ev["heldout_corner_iou"]["mean"]
    assert max(ev["heldout_corner_class_fraction"]) * 100 / 3 < corner_mean < ev["heldout_iou"]["mean"] - 10.0, ev
    # the teacher was trained (loss fell) and saved in the official layout
    assert report["teacher"]["loss_last"] < report["teacher"]["loss_first"]
    assert isinstance(load_hardnet(tmp_path / "teacher.pth"), HardNetDense)
    assert json.loads((tmp_path / "report.json").read_text())["evaluation"]["heldout_iou"] == ev["heldout_iou"]
    # eval-only reruns the evaluation of the saved weights and finds the same numbers
    again = run_training(get_config("quick"), tmp_path, eval_only=True, hpatches=None, log=lambda _: None)
    assert again["evaluation"]["heldout_iou"]["mean"] == ev["heldout_iou"]["mean"]


def test_eval_only_without_the_runs_teacher_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="--eval-only needs the run's teacher"):
        run_training(get_config("quick"), tmp_path, eval_only=True, hpatches=None, log=lambda _: None)
    assert not (tmp_path / "teacher.pth").exists()  # nothing was trained in its place


def test_teacher_mines_at_its_own_scale_when_set():
    """hires distils at 0.75 but trains its teacher on patches at 0.5, as the shipped fine teacher was."""
    from mdvio.frontend.mdnet import PRESETS
    from mdvio.training.pipeline import input_scale, teacher_scale

    hires, quick = get_config("hires"), get_config("quick")
    assert input_scale(hires) == PRESETS["cpu-hires"].input_scale == 0.75
    assert teacher_scale(hires) == teacher_scale(get_config("fine")) == 0.5
    assert teacher_scale(quick) == input_scale(quick) == PRESETS["cpu"].input_scale


def test_quick_street_config_learns_real_streets(tmp_path):
    """`vio train --config quick-street`: a few CamVid frames train both heads; CamVid's val frames (never
    trained on) score above answering "static" everywhere."""
    shared_path("camvid")
    torch.set_num_threads(2)
    cfg = get_config("quick-street")
    report = run_training(cfg, tmp_path, hpatches=None, log=lambda _: None)
    losses = [h["loss"] for h in report["training"]["history"]]
    assert np.mean(losses[-2:]) < losses[0], losses
    camvid = report["evaluation"]["real_heldout"]["camvid"]
    assert camvid["frames"] == cfg.frames_per_folder
    assert camvid["iou"]["mean"] > camvid["static_baseline_iou"]["mean"] + 10.0, camvid
    assert load_mdnet(tmp_path / "mdnet.pt").config.motion_dilations == (2, 4, 8)
