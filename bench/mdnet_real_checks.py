"""MD-Net on real data, every check of the model card in one command: CamVid val IoU (`vio classify`), the real
EuRoC excerpt (share of FAST corners called static; `vio run` with the filter on beside `--motion-filter off`:
frames MD-Net ran on, tracks a frame, ATE se3, real-time factor) and the Table III inlier ratios on CamVid val.

Usage: python bench/mdnet_real_checks.py [--weights FILE] [--out DIR] (default DIR: runs/real_checks)
Real-time factors need a quiet machine: nothing else running on the two cores.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mdvio.shared_data import shared_data
from mdvio.vio.cli import main as vio


def _vio(argv: list[str]) -> None:
    if vio(argv) != 0:
        raise SystemExit(f"vio {' '.join(argv)}: failed")


def _run(euroc: str, out: Path, weights: list[str], motion_filter: str) -> dict:
    _vio(["run", "--sequence", euroc, "--out", str(out), "--motion-filter", motion_filter, "--quiet", *weights])
    r = json.loads((out / "report.json").read_text())
    f = r["frontend"]
    return {
        "classified_share": round(f["classified_frames"] / max(f["frames"], 1), 3),
        "tracks_per_frame": round(f["tracks_per_frame_mean"], 1),
        "filter_dropped_share": f["filter_dropped_share"],
        "ate_se3_m": round(r["eval"]["se3"]["ate_rmse_m"], 4),
        "realtime_factor": r["realtime_factor"],
    }


def main(argv: list[str]) -> int:
    """Run every check and print (and write) the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", default=None, help="MD-Net weights (default: the packaged ones)")
    parser.add_argument("--out", default="runs/real_checks", help="output folder")
    args = parser.parse_args(argv)
    out = Path(args.out)
    weights = ["--weights", args.weights] if args.weights else []
    camvid, euroc = shared_data("camvid"), shared_data("euroc_v101_micro")
    result: dict = {"weights": args.weights or "packaged default"}
    labels = ["--labels", f"{camvid}/valannot", "--class-map", "camvid"]
    _vio(["classify", "--images", f"{camvid}/val", "--out", str(out / "camvid_val"), *labels, *weights])
    camvid_summary = json.loads((out / "camvid_val" / "summary.json").read_text())
    result["camvid_val_iou"] = {"filter": camvid_summary["iou"], "argmax": camvid_summary["iou_argmax"]}
    _vio(["classify", "--sequence", euroc, "--out", str(out / "euroc_classes"), *weights])
    euroc_summary = json.loads((out / "euroc_classes" / "summary.json").read_text())
    result["euroc_corners_static_share"] = euroc_summary["corners_kept_share"]
    result["euroc_run"] = {m: _run(euroc, out / f"euroc_run_{m}", weights, m) for m in ("on", "off")}
    from bench.inlier_ratio import main as inliers

    inliers(["--images", f"{camvid}/val", "--out", str(out / "table3.json"), *weights])
    result["table3_camvid_val"] = json.loads((out / "table3.json").read_text())
    (out / "checks.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.exit(main(sys.argv[1:]))
