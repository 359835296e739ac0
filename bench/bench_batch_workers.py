"""Speed-up of `vio batch` with N local workers over 1, side by side on the same pairs, with the thread split.

Generates short dynamic streets (kept under `--cache`), then runs the same batch (every street x every variant,
oracle classifier by default so only the pipeline is timed) once per worker count into fresh folders, and prints
one JSON line per worker count (wall time, pairs, threads per worker, cores) and the speed-up over the first.
The machine must be otherwise idle for the numbers to mean anything.

Run: `python bench/bench_batch_workers.py [--workers 1 2] [--seeds 21 22 23 24] [--duration 4]
[--variants orb-on,orb-off] [--config FILE] [--cache DIR]`
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from mdvio.datasets.synthetic.sequence import SynthConfig, generate_sequence
from mdvio.vio.config import load_config
from mdvio.vio.studies.batch import run_batch
from mdvio.vio.studies.executors import LocalExecutor, available_cores
from mdvio.vio.studies.sequences import discover_sequences
from mdvio.vio.studies.variants import parse_variants


def streets(cache: Path, seeds: list[int], duration_s: float) -> Path:
    """A folder holding the dynamic street of each seed (generated on first use)."""
    root = cache / f"batch_streets_{duration_s:g}s"
    for seed in seeds:
        folder = root / f"dynamic_s{seed}"
        if not (folder / "mav0").is_dir():
            config = SynthConfig("dynamic", seed=seed, duration_s=duration_s, cityscapes_every=0)
            generate_sequence(config, folder, progress=False)
    return root


def main() -> None:
    """Time the batch at each worker count and print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--seeds", type=int, nargs="+", default=[21, 22, 23, 24])
    parser.add_argument("--duration", type=float, default=4.0, help="seconds of each street")
    parser.add_argument("--variants", default="orb-on,orb-off")
    parser.add_argument(
        "--classifier",
        default="oracle",
        help="frontend.classification.classifier of every pair (mdnet: time MD-Net too)",
    )
    parser.add_argument("--config", default=None)
    parser.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "mdvio_bench_cache"))
    args = parser.parse_args()
    sequences = discover_sequences(streets(Path(args.cache), args.seeds, args.duration))
    variants = parse_variants(args.variants)
    config = load_config(args.config)
    config.frontend.classification.classifier = args.classifier
    results = []
    for workers in args.workers:
        executor = LocalExecutor(workers)
        with tempfile.TemporaryDirectory(prefix="bench_batch_") as out:
            tic = time.perf_counter()
            outcome = run_batch(sequences, variants, out, config, executor, progress=False)
            wall = time.perf_counter() - tic
        ok = sum(r["status"] == "ok" for r in outcome.rows)
        line = {
            "workers": workers,
            "threads_per_worker": executor.threads,
            "cores": available_cores(),
            "pairs": len(outcome.rows),
            "ok": ok,
            "wall_s": round(wall, 2),
            "s_per_pair": round(wall / len(outcome.rows), 2),
            "pipeline_wall_s": round(sum(r["wall_s"] or 0 for r in outcome.rows), 2),
        }
        results.append(line)
        print(json.dumps(line), flush=True)
    base = results[0]["wall_s"]
    print(json.dumps({"speedup_over_first": {r["workers"]: round(base / r["wall_s"], 2) for r in results}}))


if __name__ == "__main__":
    main()
