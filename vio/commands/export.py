"""`vio export`: MD-Net's inference graph as an ONNX file, for runtimes elsewhere (TensorRT, a robot's NPU)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mdvio.errors import InputError

HELP = "Export MD-Net (BatchNorm folded, any image size) as an ONNX file; its config rides in the metadata."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio export`."""
    parser.add_argument("--format", choices=("onnx",), default="onnx", help="file format (default onnx)")
    parser.add_argument("--out", required=True, help="output file (.onnx)")
    parser.add_argument("--weights", default=None, help="MD-Net weights file (default: the packaged one)")
    parser.add_argument("--preset", default=None, help="packaged weights of this preset (default: the default one)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --out file")


def run(args: argparse.Namespace) -> int:
    """Load the weights, export, print what was written."""
    from mdvio.frontend.mdnet_onnx import export_onnx
    from mdvio.frontend.mdnet_presets import DEFAULT_PRESET
    from mdvio.frontend.weights import load_mdnet

    out = Path(args.out)
    if out.is_dir():
        raise InputError(f"--out {out}: is a folder, expected a file name")
    if out.exists() and not args.overwrite:
        raise InputError(f"--out {out}: exists (pass --overwrite to replace it)")
    net = load_mdnet(args.weights, args.preset or DEFAULT_PRESET)
    try:
        export_onnx(net, out)
    except OSError as err:
        raise InputError(f"--out {out}: cannot write ({err})") from err
    scale = net.config.input_scale
    print(
        f"vio export: MD-Net -> {out} ({out.stat().st_size / 1e6:.1f} MB, ONNX opset 17); input 'image' "
        f"(1, 1, H, W) float in [0, 1], the camera image resized by {scale:g}; outputs 'probs' (1, 3, H/8, W/8) "
        "P(unstable, moving, static), 'desc' (1, 128, ...) unit descriptors"
    )
    return 0
