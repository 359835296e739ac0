"""MD-Net's losses and schedule on known tensors (paper eqs.), and HardNet's hardest-in-batch loss."""

from __future__ import annotations

import math

import pytest
import torch

from mdvio.training.losses import class_counts, class_weights, descriptor_loss, motion_loss, multitask_loss
from mdvio.training.schedule import learning_rate, make_optimizer, set_epoch_lr
from mdvio.training.teacher_train import hardest_in_batch_loss


def test_class_weights_follow_the_paper_formula():
    counts = torch.tensor([100, 300, 600])
    inv = torch.tensor([1 / 100, 1 / 300, 1 / 600])
    torch.testing.assert_close(class_weights(counts), (inv / inv.sum()).float())
    assert class_weights(counts).sum().item() == pytest.approx(1.0)
    # a class absent from the training set gets no weight instead of a division by zero
    torch.testing.assert_close(class_weights(torch.tensor([0, 1, 3])), torch.tensor([0.0, 0.75, 0.25]))


def test_unit_mean_weights_keep_the_balance_at_the_plain_losss_scale():
    counts = torch.tensor([100, 300, 600])
    paper, unit = class_weights(counts), class_weights(counts, unit_mean=True)
    torch.testing.assert_close(unit / unit[0], paper / paper[0])  # the same class balance
    assert (unit * counts).sum().item() / counts.sum().item() == pytest.approx(1.0)  # mean 1 per pixel
    # equal logits everywhere: the plain loss is log 3 per pixel, the paper's weights shrink it, unit-mean does not
    logits, labels = torch.zeros(1, 3, 1, 1000), torch.repeat_interleave(torch.arange(3), counts).view(1, 1, 1000)
    assert motion_loss(logits, labels, unit).item() == pytest.approx(math.log(3), rel=1e-5)
    assert motion_loss(logits, labels, paper).item() == pytest.approx(
        math.log(3) * 3 / 15, rel=1e-5
    )  # C / sum_k N / N_k


def test_weight_power_tempers_the_paper_weights_and_zero_is_none():
    counts = torch.tensor([100, 300, 600])
    paper, sqrt = class_weights(counts), class_weights(counts, power=0.5)
    # the square root of the paper's weights, renormalised: half their log prior
    torch.testing.assert_close(sqrt, (paper.sqrt() / paper.sqrt().sum()))
    assert sqrt[0] / sqrt[2] == pytest.approx(math.sqrt(6.0), rel=1e-5)
    torch.testing.assert_close(class_weights(counts, power=0.0), torch.full((3,), 1 / 3))


def test_class_counts_skip_void():
    labels = torch.tensor([[0, 1, 2, 2], [255, 2, 255, 1]])
    assert class_counts(labels).tolist() == [1, 2, 3]


def test_motion_loss_value_and_reweighting_switch():
    # two labelled pixels and one void: logits favour class 2 everywhere
    logits = torch.tensor([0.0, 0.0, math.log(2.0)]).view(1, 3, 1, 1).repeat(1, 1, 1, 3)
    labels = torch.tensor([[[0, 2, 255]]])
    nll0, nll2 = -math.log(1 / 4), -math.log(2 / 4)  # softmax = (1/4, 1/4, 1/2)
    assert motion_loss(logits, labels, None).item() == pytest.approx((nll0 + nll2) / 2, rel=1e-6)
    w = torch.tensor([0.7, 0.2, 0.1])
    assert motion_loss(logits, labels, w).item() == pytest.approx((0.7 * nll0 + 0.1 * nll2) / 2, rel=1e-6)


def test_motion_loss_upsamples_cell_logits_to_pixels():
    logits = torch.zeros(2, 3, 2, 3)
    logits[:, 1] = 5.0
    labels = torch.ones(2, 16, 24, dtype=torch.long)
    expected = -math.log(math.exp(5) / (math.exp(5) + 2))
    assert motion_loss(logits, labels, None).item() == pytest.approx(expected, rel=1e-5)


def test_descriptor_loss_is_mean_squared_error_per_dimension():
    student = torch.zeros(1, 128, 1, 2)
    teacher = torch.zeros(1, 128, 1, 2)
    student[0, 0, 0, 0] = 1.0  # one cell differs by a unit vector
    teacher[0, 1, 0, 0] = 1.0
    # cell 0: sum_k (d - d^)^2 / K = 2/128; cell 1: 0; mean over cells
    assert descriptor_loss(student, teacher).item() == pytest.approx(2 / 128 / 2)


def test_multitask_loss_combines_with_lambdas():
    torch.manual_seed(0)
    logits, labels = torch.randn(2, 3, 4, 4), torch.randint(0, 3, (2, 32, 32))
    sd, td = torch.randn(2, 128, 4, 4), torch.randn(2, 128, 4, 4)
    total, parts = multitask_loss(logits, sd, labels, td, None, lambda_motion=1.0, lambda_desc=3.0)
    assert total.item() == pytest.approx(parts["motion"] + 3.0 * parts["desc"], rel=1e-6)


def test_learning_rate_schedule_and_optimizer():
    assert learning_rate(0, 0.01, 0.01, 100) == pytest.approx(0.01)
    assert learning_rate(50, 0.01, 0.01, 100) == pytest.approx(0.001)
    assert learning_rate(100, 0.01, 0.01, 100) == pytest.approx(0.0001)
    opt = make_optimizer(torch.nn.Linear(2, 2).parameters(), 0.01, 1e-6)
    assert isinstance(opt, torch.optim.Adam) and opt.param_groups[0]["weight_decay"] == 1e-6
    assert set_epoch_lr(opt, 25, 0.01, 0.01, 100) == pytest.approx(0.01 * 0.01**0.25)
    assert opt.param_groups[0]["lr"] == pytest.approx(0.01 * 0.01**0.25)


def test_hardest_in_batch_loss_on_known_descriptors():
    e = torch.eye(3)
    # perfect, well separated pairs: d_pos = 0, hardest negative sqrt(2) > margin 1 -> zero loss
    assert hardest_in_batch_loss(e, e.clone()).item() == pytest.approx(0.0)
    # positives swapped between anchors 0 and 1: d_pos = sqrt(2); the zero-distance "negatives" are treated
    # as duplicates of the anchor (HardNet's 0.008 rule), so the hardest real negative is sqrt(2) -> loss 1
    swapped = e[[1, 0, 2]]
    expected = (1.0 + 1.0 + 0.0) / 3
    assert hardest_in_batch_loss(e, swapped).item() == pytest.approx(expected, rel=1e-5)
