"""MD-Net: the paper's layer structure, output shapes and ranges, checkpoints, packaged default weights."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from mdvio.errors import InputError, MdvioError
from mdvio.frontend.mdnet import PRESETS, MDNet, MDNetConfig, fused_for_inference
from mdvio.frontend.weights import default_weights_path, load_mdnet, save_mdnet


def _conv_bn_relu_triples(module: nn.Module) -> list[tuple[int, int, int]]:
    """(in, out, kernel) of every conv that BatchNorm + ReLU follow, in order."""
    layers = [m for m in module.modules() if isinstance(m, (nn.Conv2d, nn.BatchNorm2d, nn.ReLU, nn.MaxPool2d))]
    out = []
    for a, b, c in zip(layers, layers[1:], layers[2:], strict=False):
        if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d) and isinstance(c, nn.ReLU):
            out.append((a.in_channels, a.out_channels, a.kernel_size[0]))
    return out


def test_paper_preset_has_the_papers_layers():
    net = MDNet(PRESETS["paper"])
    backbone = _conv_bn_relu_triples(net.backbone)
    assert backbone == [(1, 64, 3), (64, 64, 3), (64, 64, 3), (64, 64, 3)] + [(64, 128, 3)] + [(128, 128, 3)] * 3
    assert sum(isinstance(m, nn.MaxPool2d) for m in net.backbone.modules()) == 3
    assert _conv_bn_relu_triples(net.motion) == [(128, 256, 3)]
    assert _conv_bn_relu_triples(net.descriptor) == [(128, 256, 3)]
    last_m, last_d = net.motion.layers[-1], net.descriptor.layers[-1]
    assert (last_m.out_channels, last_m.kernel_size) == (3, (1, 1))
    assert (last_d.out_channels, last_d.kernel_size) == (128, (1, 1))


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_outputs_have_stride_8_softmax_and_unit_descriptors(preset):
    torch.manual_seed(0)
    net = MDNet(PRESETS[preset]).eval()
    with torch.inference_mode():
        probs, desc = net(torch.rand(2, 1, 48, 80))
    u = PRESETS[preset].desc_upsample  # cpu-fine and cpu-hires split their descriptor cells in four
    assert u == {"paper": 1, "cpu": 1, "cpu-fine": 2, "cpu-hires": 2, "cpu-street": 2}[preset]
    assert net.config.desc_stride == 8 // u
    assert probs.shape == (2, 3, 6, 10) and desc.shape == (2, 128, 6 * u, 10 * u)
    torch.testing.assert_close(probs.sum(dim=1), torch.ones(2, 6, 10))
    assert probs.min() >= 0
    torch.testing.assert_close(desc.norm(dim=1), torch.ones(2, 6 * u, 10 * u))


def test_motion_context_widens_only_the_motion_heads_view():
    street, hires = MDNet(PRESETS["cpu-street"]).eval(), MDNet(PRESETS["cpu-hires"]).eval()
    assert [m.dilation for m in street.motion.context.modules() if isinstance(m, nn.Conv2d)] == [(2, 2), (4, 4), (8, 8)]
    assert len(hires.motion.context) == 0
    # a change 100 px from a cell reaches its class logits through the context, never its descriptor
    image = torch.rand(1, 1, 200, 320)
    changed = image.clone()
    changed[..., :, 200:] = 0.0
    with torch.inference_mode():
        (m0, d0), (m1, d1) = street.forward_logits(image), street.forward_logits(changed)
    cell = (12, 12)  # pixel column ~100: 100 px left of the change
    assert not torch.allclose(m0[..., cell[0], cell[1]], m1[..., cell[0], cell[1]])
    torch.testing.assert_close(d0[..., : 2 * 12, : 2 * 13], d1[..., : 2 * 12, : 2 * 13])
    torch.testing.assert_close(fused_for_inference(street)(image)[0], street(image)[0], atol=1e-5, rtol=1e-4)


def test_width_multiplier_shrinks_the_network():
    n_paper = sum(p.numel() for p in MDNet(PRESETS["paper"]).parameters())
    n_half = sum(p.numel() for p in MDNet(MDNetConfig(width=0.5)).parameters())
    # conv weights scale with width^2, the 1x1 output layers with width: between 1/4 and 1/2
    assert 0.25 * n_paper < n_half < 0.4 * n_paper


def test_stem_width_thins_only_the_full_resolution_convolutions():
    thin = _conv_bn_relu_triples(MDNet(PRESETS["cpu-hires"]).backbone)
    assert thin == [(1, 16, 3), (16, 16, 3), (16, 32, 3), (32, 32, 3), (32, 64, 3)] + [(64, 64, 3)] * 3
    assert _conv_bn_relu_triples(MDNet(PRESETS["cpu-fine"]).backbone)[:3] == [(1, 32, 3), (32, 32, 3), (32, 32, 3)]


def test_batchnorm_folding_keeps_the_outputs():
    torch.manual_seed(3)
    net = MDNet(PRESETS["cpu"]).eval()
    for bn in (m for m in net.modules() if isinstance(m, nn.BatchNorm2d)):  # statistics unlike the init's 0 / 1
        bn.running_mean.uniform_(-1.0, 1.0)
        bn.running_var.uniform_(0.3, 3.0)
        bn.weight.data.uniform_(0.5, 1.5)
        bn.bias.data.uniform_(-0.5, 0.5)
    fused = fused_for_inference(net)
    assert not any(isinstance(m, nn.BatchNorm2d) for m in fused.modules())
    assert any(isinstance(m, nn.BatchNorm2d) for m in net.modules())  # the original is left alone
    image = torch.rand(1, 1, 64, 96)
    with torch.inference_mode():
        (p0, d0), (p1, d1) = net(image), fused(image)
    assert torch.allclose(p0, p1, atol=1e-5) and torch.allclose(d0, d1, atol=1e-5)


def test_checkpoint_round_trip_keeps_config_and_outputs(tmp_path):
    torch.manual_seed(1)
    net = MDNet(MDNetConfig(width=0.25, input_scale=0.5, stem_width=0.125))
    net.train()
    net(torch.rand(2, 1, 32, 32))  # move the BatchNorm running statistics away from their init
    net.eval()
    path = save_mdnet(tmp_path / "w.pt", net, meta={"epochs": 0})
    loaded = load_mdnet(path)
    assert loaded.config == net.config and not loaded.training
    x = torch.rand(1, 1, 40, 56)
    with torch.inference_mode():
        for a, b in zip(net(x), loaded(x), strict=True):
            torch.testing.assert_close(a, b)


def test_bad_checkpoints_raise_input_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_mdnet(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="junk.pt"):
        load_mdnet(tmp_path / "junk.pt")
    torch.save({"state_dict": {}}, tmp_path / "foreign.pt")
    with pytest.raises(InputError, match="not an mdvio MD-Net checkpoint"):
        load_mdnet(tmp_path / "foreign.pt")
    path = save_mdnet(tmp_path / "odd.pt", MDNet(PRESETS["cpu"]))
    ckpt = torch.load(path, weights_only=True)
    ckpt["config"]["desc_upsample"] = 3  # 8 px cells cannot be split in three
    torch.save(ckpt, path)
    with pytest.raises(InputError, match="not a valid MD-Net config"):
        load_mdnet(path)


def test_checkpoints_written_before_the_stem_width_still_load(tmp_path):
    path = save_mdnet(tmp_path / "old.pt", MDNet(PRESETS["cpu"]))
    ckpt = torch.load(path, weights_only=True)
    del ckpt["config"]["stem_width"]  # the shipped cpu and cpu-fine files predate the key
    torch.save(ckpt, path)
    assert load_mdnet(path).config == PRESETS["cpu"]


def test_descriptor_cells_split_only_by_a_divisor_of_the_stride():
    assert MDNetConfig(desc_upsample=4).desc_stride == 2
    with pytest.raises(ValueError, match="must divide"):
        MDNetConfig(desc_upsample=3)


def test_default_weights_are_looked_up_by_preset():
    with pytest.raises(MdvioError, match="unknown MD-Net preset"):
        default_weights_path("huge")
    try:
        path = default_weights_path("cpu")
    except MdvioError as err:
        assert "mdnet_cpu.pt" in str(err)  # none packaged yet: the message says where they go
    else:
        assert load_mdnet(None, "cpu").config == PRESETS["cpu"] and path.name == "mdnet_cpu.pt"
    for preset in ("cpu-fine", "cpu-hires"):  # the finer descriptor grid variants ship beside it
        path = default_weights_path(preset)
        assert load_mdnet(None, preset).config == PRESETS[preset] and path.name == f"mdnet_{preset}.pt"
