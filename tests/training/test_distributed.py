"""Data-parallel training: 2 gloo processes on the same global batches give one process's loss curve and weights
(to float rounding), and a 2-process run stopped after an epoch resumes bit for bit."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from mdvio.frontend.mdnet import PRESETS
from mdvio.training.config import TrainConfig, get_config
from mdvio.training.data import PreparedSet, prepare, synthetic_frames
from mdvio.training.hardnet import HardNetDense
from mdvio.training.trainer import train_student
from tests.helpers import REPO

pytestmark = pytest.mark.slow  # several trainings, each in freshly started processes


def _config() -> TrainConfig:
    return replace(get_config("quick"), epochs=2, batches_per_epoch=3, batch_size=4, crop_hw=(64, 96), seed=7)


def _worker(rank: int, world: int, init_file: str, data_path: str, out: str, stop_after: int | None, resume: bool):
    """One process of the group: train on its shards; rank 0 saves what it trained."""
    torch.set_num_threads(1)  # two processes on two cores
    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=world)
    try:
        res = train_student(_config(), PreparedSet.load(data_path), out, progress=False, stop_after=stop_after,
                            resume=resume)  # fmt: skip
        if rank == 0:
            torch.save({"history": res.history, "state": res.net.state_dict()}, Path(out) / "result.pt")
    finally:
        dist.destroy_process_group()


def _two_processes(tmp: Path, data_path: Path, out: Path, stop_after: int | None = None, resume: bool = False):
    init_file = tmp / f"init-{out.name}-{int(resume)}"
    mp.spawn(_worker, args=(2, str(init_file), str(data_path), str(out), stop_after, resume), nprocs=2, join=True)
    return torch.load(out / "result.pt", weights_only=False)


@pytest.fixture(scope="module")
def data_path(tmp_path_factory) -> Path:
    cfg = get_config("quick")
    frames = synthetic_frames(list(cfg.sequences[:1]), 2, (0.5,))
    torch.manual_seed(3)
    path = tmp_path_factory.mktemp("train") / "set.pt"
    prepare(frames, HardNetDense(), PRESETS[cfg.preset].desc_stride).save(path)
    return path


def test_two_gloo_processes_give_the_single_process_loss_curve(data_path, tmp_path):
    torch.set_num_threads(2)
    single = train_student(_config(), PreparedSet.load(data_path), tmp_path / "single", progress=False)
    double = _two_processes(tmp_path, data_path, tmp_path / "ddp")
    losses = [[h[k] for k in ("loss", "motion", "desc", "first_batch_loss")] for h in single.history]
    assert [[h[k] for k in ("loss", "motion", "desc", "first_batch_loss")] for h in double["history"]] == [
        pytest.approx(row, rel=1e-4) for row in losses
    ]
    # Adam steps a weight by up to its learning rate whatever the size of its gradient, so a rounding-level
    # gradient difference can move a weight whose gradient is near zero by that much a step
    bound = _config().lr0 * _config().epochs * _config().batches_per_epoch
    for name, value in single.net.state_dict().items():
        assert torch.allclose(double["state"][name].float(), value.float(), rtol=1e-4, atol=bound), name
    # the optimiser moved the weights: equal end weights are not just the shared initialisation
    assert losses[0] != pytest.approx(losses[-1], rel=1e-3)


def test_two_process_run_resumes_bit_for_bit(data_path, tmp_path):
    full = _two_processes(tmp_path, data_path, tmp_path / "full")
    _two_processes(tmp_path, data_path, tmp_path / "cut", stop_after=1)
    resumed = _two_processes(tmp_path, data_path, tmp_path / "cut", resume=True)
    assert [h["loss"] for h in resumed["history"]] == [h["loss"] for h in full["history"]]
    for name, value in full["state"].items():
        assert torch.equal(resumed["state"][name], value), name


def test_batch_that_does_not_split_evenly_is_an_input_error(data_path, tmp_path):
    from mdvio.errors import InputError
    from mdvio.training.distributed import Rank

    with pytest.raises(InputError, match="batch size 4 does not split over 3 processes"):
        train_student(_config(), PreparedSet.load(data_path), tmp_path, progress=False, rank=Rank(0, 3))


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_vio_train_under_torchrun_trains_as_one_process(tmp_path):
    import json
    import subprocess
    import sys

    from mdvio.vio.cli import main

    flags = ["train", "--config", "quick", "--epochs", "2", "--batches-per-epoch", "2", "--batch-size", "4"]
    flags += ["--teacher", "frontend/weights/hardnet_teacher.pth", "--hpatches", ""]
    launcher = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2"]
    launcher += ["--master_addr", "127.0.0.1", "--master_port", str(_free_port())]
    cmd = [*launcher, "-m", "mdvio.vio.cli", *flags, "--out", str(tmp_path / "ddp"), "--threads", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.count('"heldout_iou"') == 1  # rank 0 alone evaluates and prints
    ddp = json.loads((tmp_path / "ddp" / "report.json").read_text())["training"]
    (tmp_path / "one").mkdir()
    for cached in ("trainset.pt", "heldout.pt"):  # the same prepared data, not rendered again
        (tmp_path / "one" / cached).write_bytes((tmp_path / "ddp" / cached).read_bytes())
    assert main([*flags, "--out", str(tmp_path / "one"), "--threads", "2"]) == 0
    one = json.loads((tmp_path / "one" / "report.json").read_text())["training"]
    assert (ddp["processes"], one["processes"]) == (2, 1)
    assert [h["loss"] for h in ddp["history"]] == pytest.approx([h["loss"] for h in one["history"]], rel=1e-4)
