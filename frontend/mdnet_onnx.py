"""MD-Net as an ONNX graph: exported for deployment elsewhere (`vio export`), and run by ONNX Runtime.

The exported graph is the inference network (BatchNorm folded): `image (1, 1, H, W)` float in [0, 1] at network
resolution -> `probs (1, 3, H/8, W/8)`, `desc (1, 128, H/s, W/s)`, with H and W free. The model's metadata holds the
MD-Net config (`mdvio_mdnet_config`, JSON), so a file alone says how to feed it (`input_scale`).

`OnnxSession` is the pass `MDNetClassifier` makes with `runtime="onnxruntime"`: the same resize and analysis around
it, outputs equal to torch's to float rounding (tests/frontend/test_mdnet_onnx.py). Exporting takes seconds, so the
graph of a given set of weights is exported once and kept in a cache folder (`MDVIO_CACHE_DIR`, else
`~/.cache/mdvio`), keyed by the weights and the exporter's version.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import warnings
from pathlib import Path
from types import ModuleType

import torch

from mdvio.errors import InputError, MdvioError
from mdvio.frontend.mdnet import MDNet, config_to_dict, fused_for_inference
from mdvio.frontend.mdnet_presets import MDNetConfig

CONFIG_KEY = "mdvio_mdnet_config"
OPSET = 17
# any size of a multiple of 8 works; this one only traces the graph
_TRACE_HW = (240, 320)


def _onnx() -> ModuleType:
    """The onnx package, imported late: an optional dependency (the `onnx` extra)."""
    try:
        import onnx
    except ImportError as err:
        raise MdvioError(f"MD-Net's ONNX graph needs the onnx package: pip install 'mdvio[onnx]' ({err})") from err
    return onnx


def onnx_bytes(net: MDNet) -> bytes:
    """The inference graph of `net` as a serialised ONNX model, its config in the metadata."""
    onnx = _onnx()
    fused = fused_for_inference(net)
    buf = io.BytesIO()
    with warnings.catch_warnings():
        # the TorchScript exporter: torch's newer one needs onnxscript and takes ten times as long on this network
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(
            fused,
            (torch.zeros(1, 1, *_TRACE_HW),),
            buf,  # type: ignore[arg-type]  # the TorchScript exporter writes to a file object too
            input_names=["image"],
            output_names=["probs", "desc"],
            dynamic_axes={"image": {2: "height", 3: "width"}},
            opset_version=OPSET,
            dynamo=False,
        )
    model = onnx.load_from_string(buf.getvalue())
    entry = model.metadata_props.add()
    entry.key, entry.value = CONFIG_KEY, json.dumps(config_to_dict(net.config))
    return model.SerializeToString()


def export_onnx(net: MDNet, path: str | Path) -> Path:
    """Write `net`'s inference graph to `path` (atomically: an interrupted export leaves no half file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_atomic(path, onnx_bytes(net))
    return path


def _write_atomic(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cache_dir() -> Path:
    """Where exported graphs are kept: `$MDVIO_CACHE_DIR`, else `~/.cache/mdvio`, then `onnx/`."""
    root = os.environ.get("MDVIO_CACHE_DIR") or Path.home() / ".cache" / "mdvio"
    return Path(root) / "onnx"


def weights_key(net: MDNet) -> str:
    """A digest of `net`'s weights, config and the exporter's version: the cached graph's name."""
    h = hashlib.sha256(json.dumps([config_to_dict(net.config), torch.__version__, OPSET]).encode())
    for name, tensor in sorted(net.state_dict().items()):
        h.update(name.encode())
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:32]


def cached_onnx(net: MDNet) -> bytes:
    """`net`'s graph from the cache, exported and stored there first if missing (an unwritable cache: exported
    each time)."""
    path = cache_dir() / f"mdnet_{weights_key(net)}.onnx"
    if path.is_file():
        return path.read_bytes()
    data = onnx_bytes(net)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_atomic(path, data)
    except OSError:
        pass
    return data


class OnnxSession:
    """MD-Net's pass by ONNX Runtime (CPU): `(1, 1, H, W)` float image -> probabilities and descriptors, as
    `MDNet.forward` gives them."""

    def __init__(self, net: MDNet, num_threads: int | None = 2) -> None:
        try:
            import onnxruntime as ort
        except ImportError as err:  # a dependency; a broken install says so in one line
            raise MdvioError(f"the onnxruntime MD-Net runtime needs: pip install 'mdvio[onnx]' ({err})") from err
        options = ort.SessionOptions()
        if num_threads:
            options.intra_op_num_threads = int(num_threads)
        options.inter_op_num_threads = 1
        # threads that spin between passes burn the core the backend's process needs: on the street's first 400
        # frames the pipeline's process took 41 s of CPU without spinning, 52 s with (bench/bench_pipeline.py)
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
        self.session = ort.InferenceSession(cached_onnx(net), options, providers=["CPUExecutionProvider"])

    def __call__(self, image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """`(1, 1, H, W)` image -> `(1, 3, H/8, W/8)` probabilities, `(1, 128, ...)` descriptors."""
        probs, desc = self.session.run(None, {"image": image.numpy()})
        return torch.from_numpy(probs), torch.from_numpy(desc)


def read_onnx_config(path: str | Path) -> MDNetConfig:
    """The MD-Net config of an exported graph; InputError when the file is missing or not one of `vio export`'s."""
    onnx = _onnx()
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: MD-Net ONNX file not found")
    try:
        model = onnx.load(str(path), load_external_data=False)
    except Exception as err:  # protobuf raises its own kinds on a foreign file
        raise InputError(f"{path}: cannot read the ONNX file ({err})") from err
    meta = {p.key: p.value for p in model.metadata_props}
    if CONFIG_KEY not in meta:
        raise InputError(f"{path}: not an MD-Net graph of `vio export` (no {CONFIG_KEY} in its metadata)")
    try:
        return MDNetConfig(**json.loads(meta[CONFIG_KEY]))
    except (TypeError, ValueError) as err:
        raise InputError(f"{path}: not a valid MD-Net config in its metadata ({err})") from err
