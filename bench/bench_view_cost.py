"""What recording a run costs: `vio run` with and without `--rrd` (and optionally `--mcap`), alternating, on one
street; prints each run's real-time factor, the medians and their ratio, and whether the trajectories are
byte-identical. Not part of the test suite: a 60 s street takes minutes a run.

    python bench/bench_view_cost.py --sequence DIR [--repeats 3] [--mcap] [--work DIR]

`--sequence`: e.g. bench/bench_pipeline_seeds.py's cached 60 s street
(`$TMPDIR/mdvio_streets/dynamic_s1_60s/synthetic`).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def _run(sequence: Path, out: Path, extra: list[str]) -> dict:
    cmd = [sys.executable, "-m", "mdvio.vio.cli", "run", "--sequence", str(sequence), "--out", str(out), "--quiet"]
    subprocess.run([*cmd, *extra], check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "report.json").read_text())


def main() -> None:
    """Alternate plain and recorded runs; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sequence", required=True, type=Path)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--mcap", action="store_true", help="also write --mcap in the recorded runs")
    parser.add_argument("--work", type=Path, default=None, help="keep the runs here (default: a temporary folder)")
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="mdvio_view_cost_"))
    rtf: dict[str, list[float]] = {"plain": [], "recorded": []}
    for i in range(args.repeats):
        for kind in ("plain", "recorded"):
            out = work / f"{kind}_{i}"
            extra = []
            if kind == "recorded":
                extra = ["--rrd", str(work / f"run_{i}.rrd")]
                extra += ["--mcap", str(work / f"run_{i}.mcap")] if args.mcap else []
            report = _run(args.sequence, out, extra)
            rtf[kind].append(report["realtime_factor"])
            size = sum(
                (work / f"run_{i}.{ext}").stat().st_size
                for ext in ("rrd", "mcap")
                if (work / f"run_{i}.{ext}").exists()
            )
            note = f", recording {size / 1e6:.0f} MB" if kind == "recorded" else ""
            print(f"run {i} {kind:<9} real-time factor {report['realtime_factor']}{note}", flush=True)
    same = all(
        (work / f"plain_{i}" / "trajectory.txt").read_bytes()
        == (work / f"recorded_{i}" / "trajectory.txt").read_bytes()
        for i in range(args.repeats)
    )
    plain, recorded = statistics.median(rtf["plain"]), statistics.median(rtf["recorded"])
    print(f"median real-time factor: plain {plain}, recorded {recorded}, ratio {recorded / plain:.3f}")
    print(f"trajectories byte-identical: {same}; runs in {work}")


if __name__ == "__main__":
    main()
