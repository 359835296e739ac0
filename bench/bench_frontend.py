"""Frontend speed (a benchmark, not a test): MD-Net per preset, HardNet patches vs the dense teacher, and the
whole frontend per frame, at 752x480 and 376x240 with 2 torch threads.

    python bench/bench_frontend.py [--sequence DIR] [--repeats 5] [--json out.json]

`--sequence` is an EuRoC-layout folder with `mav0/cam0/labels` (e.g. from `vio synth --preset dynamic`) for the
whole-frontend timing; without it the real EuRoC micro frames under ../shared/data are used with MD-Net.
"""

from __future__ import annotations

import argparse
import glob
import json
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from mdvio.calib.camera import make_camera
from mdvio.calib.euroc_defaults import EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION
from mdvio.calib.euroc_yaml import read_euroc_camera_yaml
from mdvio.frontend.config import FrontendConfig
from mdvio.frontend.frontend import build_frontend, summarize
from mdvio.frontend.mdnet import PRESETS, MDNet
from mdvio.shared_data import shared_data
from mdvio.training.hardnet import HardNetDense, HardNetPatch
from mdvio.tunables import replaced

SIZES = ((752, 480), (376, 240))
EUROC_MICRO = Path(shared_data("euroc_v101_micro", "mav0", "cam0"))


def _time_ms(fn, repeats: int) -> dict[str, float]:
    """Median and p95 wall time of `fn()` over `repeats` runs after one warm-up."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(1e3 * (time.perf_counter() - t0))
    return {"median_ms": float(np.median(times)), "p95_ms": float(np.percentile(times, 95))}


def bench_mdnet(repeats: int) -> dict:
    """One MD-Net pass per preset and image size; the preset's input scale is applied to the image."""
    out = {}
    for name, config in PRESETS.items():
        net = MDNet(config).eval()
        for w, h in SIZES:
            x = torch.rand(1, 1, round(h * config.input_scale), round(w * config.input_scale))
            with torch.inference_mode():
                out[f"mdnet_{name}_{w}x{h}"] = _time_ms(lambda net=net, x=x: net(x), repeats)
    return out


def bench_hardnet(repeats: int) -> dict:
    """HardNet on N = 300 and 1000 patches vs the dense teacher on the whole image."""
    torch.manual_seed(0)
    patch_net, dense = HardNetPatch().eval(), HardNetDense().eval()
    out = {}
    with torch.inference_mode():
        for n in (300, 1000):
            patches = torch.rand(n, 1, 32, 32)
            out[f"hardnet_patches_{n}"] = _time_ms(lambda p=patches: patch_net(p), repeats)
        for w, h in SIZES:
            image = torch.rand(1, 1, h, w)
            out[f"hardnet_dense_{w}x{h}"] = _time_ms(lambda im=image: dense(im), repeats)
    return out


def _frames(sequence: Path | None) -> tuple[list[tuple[int, np.ndarray]], object, Path | None]:
    """(t_ns, image) pairs, the camera, and the labels folder (None for real data)."""
    if sequence is not None:
        cam0 = sequence / "mav0" / "cam0"
        camera = read_euroc_camera_yaml(cam0 / "sensor.yaml").camera
        files = sorted(glob.glob(str(cam0 / "data" / "*.png")))
        labels = cam0 / "labels"
    else:
        camera = make_camera("radtan", EUROC_CAM0_INTRINSICS, EUROC_CAM0_RADTAN, EUROC_CAM0_RESOLUTION)
        files = sorted(glob.glob(str(EUROC_MICRO / "data" / "*.png")))
        labels = None
    return [(int(Path(f).stem), cv2.imread(f, cv2.IMREAD_GRAYSCALE)) for f in files], camera, labels


def bench_frontend(sequence: Path | None) -> dict:
    """Whole frontend per frame (stage medians and p95), MD-Net cpu preset (random init) or the oracle."""
    frames, camera, labels = _frames(sequence)
    out = {}
    runs = [("mdnet_cpu", "mdnet", "mdnet", True)]
    if labels is not None:
        runs += [("oracle_filter_on", "oracle", "orb", True), ("oracle_filter_off", "oracle", "orb", False)]
    for name, classifier, descriptor, motion_filter in runs:
        # random MD-Net weights call everything non-static: time it with the filter off so tracks exist
        config = replaced(
            FrontendConfig(),
            classification={"classifier": classifier},
            verification={"descriptor": descriptor},
            filter={"motion_filter": motion_filter and classifier != "mdnet"},
        )
        seed = 0 if classifier == "mdnet" else None
        frontend = build_frontend(camera, config, labels_dir=labels, random_init_seed=seed)
        stats = [frontend.process(t_ns, image)[1] for t_ns, image in frames]
        summary = summarize(stats)
        out[f"frontend_{name}"] = {
            "frames": summary["frames"],
            "ransac_inlier_ratio_mean": summary["ransac_inlier_ratio_mean"],
            "times_ms": summary["times_ms"],
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence", type=Path, default=None, help="EuRoC-layout folder with cam0/labels")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per network measurement")
    parser.add_argument("--threads", type=int, default=2, help="torch threads")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    results = {"threads": args.threads, **bench_mdnet(args.repeats), **bench_hardnet(args.repeats)}
    results.update(bench_frontend(args.sequence))
    for key, value in results.items():
        if isinstance(value, dict) and "median_ms" in value:
            print(f"{key:32s} median {value['median_ms']:8.1f} ms   p95 {value['p95_ms']:8.1f} ms")
        elif isinstance(value, dict):
            total = value["times_ms"]["total"]
            print(
                f"{key:32s} per frame: mean {total['mean']:.1f} ms, median {total['median']:.1f} ms, "
                f"p95 {total['p95']:.1f} ms over {value['frames']} frames; inlier ratio "
                f"{value['ransac_inlier_ratio_mean']}"
            )
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
