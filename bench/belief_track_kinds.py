"""What the motion belief's geometric test says about each kind of track, on a street with motion truth.

Runs `vio run` with the belief on (the backend inline, so that the test can be watched) over the first `--frames`
frames of a synthetic street that has `moving_now` labels, and sorts every track by its true kind at the pixels it
was seen: static (looks static, is static), parked (looks moving, is static: parked cars, standing people), mover
(looks moving, moves) and façade mover (looks static, moves: billboard trucks, turning columns). For each kind it
prints the observations the estimator used, how long the tracks live, and the test's log-likelihood ratio and
parallax over all its tests (10/25/50/75/90th percentiles), so a change of the test or of the belief's numbers can be
judged by what it does to each kind. `docs/experiments/motion_belief.md` has what it gave.

Run: `python bench/belief_track_kinds.py --sequence STREET --frames 400 --set backend.motion.trust_clip=3`
"""

from __future__ import annotations

import argparse
import collections
import tempfile
from pathlib import Path

import cv2
import numpy as np
import yaml

from mdvio.backend import motion_evidence
from mdvio.classes import MOVING
from mdvio.vio.config import apply_overrides, load_config
from mdvio.vio.pipeline.frame_loop import run_sequence

KINDS = ("static", "parked", "mover", "facade mover")


class TestWatch:
    """Wraps the motion test's two module functions to record each tested track's (LLR, parallax px)."""

    def __init__(self) -> None:
        self.history: dict[int, list[tuple[float, float]]] = collections.defaultdict(list)
        self._last: dict[str, np.ndarray] = {}
        self._llr, self._parallax = motion_evidence.static_log_likelihood_ratio, motion_evidence.parallax_rad
        self._score = motion_evidence.TrackMotionTest.score
        watch = self

        def llr(*args, **kwargs):
            watch._last["llr"] = watch._llr(*args, **kwargs)
            return watch._last["llr"]

        def parallax(*args, **kwargs):
            watch._last["parallax"] = watch._parallax(*args, **kwargs)
            return watch._last["parallax"]

        def score(test, T_W_B, track_ids):
            watch._last.clear()
            ids, gated = watch._score(test, T_W_B, track_ids)
            if len(ids):
                px = watch._last["parallax"] * test.focal_px
                for tid, raw, p in zip(ids.tolist(), watch._last["llr"].tolist(), px.tolist(), strict=True):
                    watch.history[tid].append((raw, p))
            return ids, gated

        motion_evidence.static_log_likelihood_ratio = llr
        motion_evidence.parallax_rad = parallax
        motion_evidence.TrackMotionTest.score = score


def main() -> None:
    """Parse the arguments, run, print one block per kind of track."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sequence", type=Path, required=True, help="a `vio synth` folder with moving_now labels")
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--set", nargs="*", default=[], help="config overrides KEY=VALUE (dotted keys)")
    args = ap.parse_args()
    cam = args.sequence / "mav0" / "cam0"
    seen: dict[int, list[tuple[int, int]]] = collections.defaultdict(list)  # track -> (label, moving now) per frame
    used: collections.Counter[int] = collections.Counter()

    def observe(t_ns: int, ids: np.ndarray, uv: np.ndarray, used_ids: np.ndarray) -> None:
        labels = cv2.imread(str(cam / "labels" / f"{t_ns}.png"), cv2.IMREAD_UNCHANGED)
        moving = cv2.imread(str(cam / "moving_now" / f"{t_ns}.png"), cv2.IMREAD_UNCHANGED)
        if labels is None or moving is None or len(ids) == 0:
            return
        c = np.clip(np.rint(uv).astype(int), 0, [labels.shape[1] - 1, labels.shape[0] - 1])
        for tid, lab, mov, u in zip(
            ids.tolist(), labels[c[:, 1], c[:, 0]], moving[c[:, 1], c[:, 0]], np.isin(ids, used_ids), strict=True
        ):
            seen[tid].append((int(lab), int(mov)))
            used[tid] += int(u)

    config = load_config(None)
    config.run.progress, config.run.max_frames, config.run.backend_process = False, args.frames, False
    config.frontend.filter.motion_evidence = True
    overrides: dict = {}
    for item in args.set:
        key, value = item.split("=", 1)
        node = overrides
        *path, leaf = key.split(".")
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
    apply_overrides(config, overrides)
    watch = TestWatch()
    with tempfile.TemporaryDirectory() as out:
        run_sequence(args.sequence, out, config, observer=observe)

    def kind(tid: int) -> str:
        looks_moving = collections.Counter(lab for lab, _ in seen[tid]).most_common(1)[0][0] == MOVING
        moves = np.mean([mov == 1 for _, mov in seen[tid]]) > 0.5
        if moves:
            return "mover" if looks_moving else "facade mover"
        return "parked" if looks_moving else "static"

    by_kind: dict[str, list[int]] = collections.defaultdict(list)
    for tid in seen:
        by_kind[kind(tid)].append(tid)
    pct = [10, 25, 50, 75, 90]
    for name in KINDS:
        tids = by_kind.get(name, [])
        if not tids:
            continue
        life = np.array([len(seen[t]) for t in tids])
        n_used = sum(used[t] for t in tids)
        tests = np.array([h for t in tids for h in watch.history.get(t, [])]).reshape(-1, 2)
        print(
            f"{name}: {len(tids)} tracks, {life.sum()} observations, {n_used / life.sum():.1%} used; "
            f"{life[life >= 20].sum() / life.sum():.0%} of the observations in tracks of 20+ frames"
        )
        if len(tests):
            print(f"  LLR      {np.percentile(tests[:, 0], pct).round(1)}")
            print(f"  parallax {np.percentile(tests[:, 1], pct).round(1)} px")


if __name__ == "__main__":
    main()
