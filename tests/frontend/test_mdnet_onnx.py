"""MD-Net through ONNX: the exported graph gives torch's outputs at any image size, ONNX Runtime's pass gives the
classifier torch's analysis (so the filter's decisions), and `vio export` writes a file a user can load."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from mdvio.errors import InputError
from mdvio.frontend.classifiers import MDNetClassifier
from mdvio.frontend.fast import detect_fast
from mdvio.frontend.mdnet import PRESETS, MDNet, fused_for_inference
from mdvio.frontend.mdnet_onnx import cache_dir, export_onnx, read_onnx_config, weights_key
from mdvio.frontend.weights import load_mdnet, save_mdnet
from mdvio.vio.cli import main
from tests.helpers import shared_path

ort = pytest.importorskip("onnxruntime")  # the `onnx` extra (the test extra has it)
pytest.importorskip("onnx")


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MDVIO_CACHE_DIR", str(tmp_path / "cache"))


def _random_net(seed: int = 0) -> MDNet:
    torch.manual_seed(seed)
    return MDNet(PRESETS["cpu"]).eval()


def test_the_exported_graph_gives_torchs_outputs_at_any_size(tmp_path):
    net = _random_net()
    path = export_onnx(net, tmp_path / "mdnet.onnx")
    assert read_onnx_config(path) == net.config
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    fused = fused_for_inference(net)
    for h, w in ((120, 160), (360, 568)):  # neither is the size the graph was traced at
        x = torch.rand(1, 1, h, w, generator=torch.Generator().manual_seed(h))
        with torch.inference_mode():
            probs, desc = fused(x)
        probs_onnx, desc_onnx = session.run(None, {"image": x.numpy()})
        assert probs_onnx.shape == probs.shape and desc_onnx.shape == desc.shape
        np.testing.assert_allclose(probs_onnx, probs.numpy(), atol=1e-5)
        np.testing.assert_allclose(desc_onnx, desc.numpy(), atol=1e-5)


def test_onnxruntime_gives_the_classifier_torchs_analysis():
    # the packaged weights on a real frame: class probabilities and descriptors at FAST corners, and the class each
    # corner gets (what the motion filter decides on)
    frame = sorted(shared_path("euroc_v101_micro", "mav0", "cam0", "data").glob("*.png"))[40]
    image = cv2.imread(str(frame), cv2.IMREAD_GRAYSCALE)
    net = load_mdnet()
    by_torch, by_onnx = MDNetClassifier(net, 2, "torch"), MDNetClassifier(net, 2, "onnxruntime")
    uv = detect_fast(image, 20, 500)
    assert len(uv) > 200
    a, b = by_torch.analyse(image), by_onnx.analyse(image)
    p_torch, p_onnx = a.class_probs_at(uv), b.class_probs_at(uv)
    np.testing.assert_allclose(p_onnx, p_torch, atol=1e-4)
    assert (p_onnx.argmax(axis=1) == p_torch.argmax(axis=1)).mean() >= 0.99
    np.testing.assert_allclose(b.descriptors_at(uv), a.descriptors_at(uv), atol=1e-4)


def test_the_graph_is_exported_once_per_set_of_weights():
    net = _random_net()
    MDNetClassifier(net, 2, "onnxruntime")
    cached = list(cache_dir().glob("*.onnx"))
    assert [p.name for p in cached] == [f"mdnet_{weights_key(net)}.onnx"]
    stamp = cached[0].stat().st_mtime_ns
    MDNetClassifier(net, 2, "onnxruntime")  # the same weights: read back, not exported again
    assert cached[0].stat().st_mtime_ns == stamp
    assert weights_key(_random_net(seed=1)) != weights_key(net)


def test_an_unknown_runtime_is_an_input_error():
    with pytest.raises(InputError, match="runtime"):
        MDNetClassifier(_random_net(), 2, "tensorrt")


def test_vio_export_writes_a_loadable_file_and_refuses_bad_input(tmp_path, capsys):
    weights = save_mdnet(tmp_path / "w.pt", _random_net())
    out = tmp_path / "out" / "mdnet.onnx"
    assert main(["export", "--format", "onnx", "--weights", str(weights), "--out", str(out)]) == 0
    assert read_onnx_config(out) == PRESETS["cpu"]
    assert main(["export", "--weights", str(weights), "--out", str(out)]) == 2  # exists, no --overwrite
    assert main(["export", "--weights", str(tmp_path / "missing.pt"), "--out", str(tmp_path / "x.onnx")]) == 2
    assert "missing.pt" in capsys.readouterr().err
    (tmp_path / "foreign.onnx").write_bytes(b"not a graph")
    with pytest.raises(InputError):
        read_onnx_config(tmp_path / "foreign.onnx")
