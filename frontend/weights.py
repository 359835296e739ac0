"""MD-Net checkpoints: saving, loading, and finding the packaged default weights without a path.

A checkpoint is `{"format": "mdvio-mdnet", "version": 1, "config": {"width", "input_scale"}, "state_dict": ...}`
plus free-form `"meta"` (training data, epochs...). Packaged defaults live in `frontend/weights/mdnet_<preset>.pt`.
"""

from __future__ import annotations

from pathlib import Path

import torch

from mdvio.errors import InputError, MdvioError
from mdvio.frontend.mdnet import MDNet, config_to_dict
from mdvio.frontend.mdnet_presets import DEFAULT_PRESET, PRESETS, MDNetConfig

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
CHECKPOINT_FORMAT = "mdvio-mdnet"
CHECKPOINT_VERSION = 1


def default_weights_path(preset: str = DEFAULT_PRESET) -> Path:
    """The packaged weights file for `preset` (`frontend/weights/mdnet_<preset>.pt`).

    Raises:
        MdvioError: when the preset is unknown or no weights are packaged for it yet.
    """
    if preset not in PRESETS:
        raise MdvioError(f"unknown MD-Net preset {preset!r}; choose one of {sorted(PRESETS)}")
    path = WEIGHTS_DIR / f"mdnet_{preset}.pt"
    if not path.is_file():
        raise MdvioError(
            f"no packaged MD-Net weights for preset {preset!r}: {path} does not exist yet; "
            "train them with `vio train`, pass a weights file, or use the label oracle"
        )
    return path


def save_mdnet(path: str | Path, net: MDNet, meta: dict | None = None) -> Path:
    """Write `net` (weights + config) to `path`; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu() for k, v in net.state_dict().items()}
    torch.save(
        {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "config": config_to_dict(net.config),
            "state_dict": state,
            "meta": meta or {},
        },
        path,
    )
    return path


def load_mdnet(path: str | Path | None = None, preset: str = DEFAULT_PRESET) -> MDNet:
    """An MD-Net in eval mode from `path`, or from the packaged default of `preset` when `path` is None.

    Raises:
        InputError: when the file is missing, unreadable, or not an MD-Net checkpoint of a matching shape.
        MdvioError: when no path is given and no default is packaged.
    """
    path = Path(path) if path is not None else default_weights_path(preset)
    if not path.is_file():
        raise InputError(f"{path}: MD-Net weights file not found")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # a truncated or foreign file: the user's error, not a bug
        raise InputError(f"{path}: cannot read MD-Net weights ({err})") from err
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT or "state_dict" not in ckpt:
        raise InputError(f"{path}: not an mdvio MD-Net checkpoint (expected format {CHECKPOINT_FORMAT!r})")
    try:
        config = MDNetConfig(**ckpt.get("config", {}))
    except (TypeError, ValueError) as err:  # unknown keys, or values no MD-Net can have
        raise InputError(f"{path}: not a valid MD-Net config {ckpt.get('config')} ({err})") from err
    net = MDNet(config)
    try:
        net.load_state_dict(ckpt["state_dict"])
    except RuntimeError as err:
        raise InputError(f"{path}: weights do not fit MD-Net config {ckpt.get('config')} ({err})") from err
    return net.eval()
