"""The backend alone on a run's recorded observations: a backend change measured without the frontend's answer to it.

`vio run` feeds the frontend the backend's gyro bias (the KLT rotation prior), so any backend change also changes
the tracks, and one sequence's ATE swings with them. Replaying the observations a run submitted isolates the
backend, and takes ~25 s for a 60 s street instead of ~60.

Usage:
  python bench/backend_replay.py record --sequence SEQ --out REC.pkl [-- more `vio run` options]
  python bench/backend_replay.py replay REC.pkl --out DIR [--set SECTION.FIELD=VALUE ...]

`record` runs `vio run` (its outputs go to REC.pkl's folder, `REC_run/`) and pickles the backend's inputs;
`replay` writes `DIR/trajectory.txt` and `DIR/trajectory_smoothed.txt` (TUM, for `vio eval`) and prints the
resets and zero-velocity keyframes. The pickle is a local scratch
file of this machine's classes: load only your own.
"""

from __future__ import annotations

import argparse
import copy
import inspect
import pickle
import sys
from pathlib import Path

from bench_backend_seeds import with_overrides

from mdvio.backend.estimator import VioEstimator
from mdvio.eval.trajectory_io import TumWriter
from mdvio.types import StateEstimate
from mdvio.vio import cli
from mdvio.vio.pipeline import backend_worker
from mdvio.vio.studies.backend_scenario import run_frames


def record(sequence: str, out: Path, vio_args: list[str]) -> int:
    """Run `vio run` on `sequence` with the worker's inputs captured; pickle them to `out`."""
    rec: dict = {"obs": []}
    init, submit = backend_worker.BackendWorker.__init__, backend_worker.BackendWorker.submit

    def capturing_init(self, *args, **kwargs) -> None:
        given = inspect.signature(init).bind(self, *args, **kwargs)
        given.apply_defaults()
        a = given.arguments
        rec["args"] = (a["T_B_C"], a["focal_px"], a["noise"], a["config"], a["T_B_C1"], a["motion_evidence"])
        rec["imu"] = a["imu"]
        init(self, *args, **kwargs)

    def capturing_submit(self, obs) -> None:
        rec["obs"].append(copy.deepcopy(obs))  # the online calibration edits held frames before submitting them
        submit(self, obs)

    backend_worker.BackendWorker.__init__ = capturing_init
    backend_worker.BackendWorker.submit = capturing_submit
    run_dir = out.with_name(out.stem + "_run")
    code = cli.main(["run", "--sequence", sequence, "--out", str(run_dir), "--overwrite", "--quiet", *vio_args])
    if "args" not in rec:
        print(f"backend_replay: vio run ended ({code}) before the backend started; nothing recorded", file=sys.stderr)
        return 2
    with open(out, "wb") as f:
        pickle.dump(rec, f)
    print(f"{len(rec['obs'])} frames -> {out}")
    return code


def _write(path: Path, states: list[StateEstimate]) -> None:
    with TumWriter(path) as writer:  # as `vio run` writes them: the same run gives the same file
        for state in states:
            writer.write(state.t_ns * 1e-9, state.T_W_B)


def replay(recording: Path, out: Path, overrides: list[str]) -> int:
    """Run the backend on a recording with `overrides` on its configuration; write the trajectories to `out`."""
    with open(recording, "rb") as f:
        rec = pickle.load(f)
    T_B_C, focal_px, noise, config, T_B_C1, motion_evidence = rec["args"]
    est = VioEstimator(T_B_C, focal_px, noise, with_overrides(config, overrides), T_B_C1, motion_evidence)
    est.add_imu(rec["imu"])
    causal, smoothed = run_frames(est, rec["obs"])
    out.mkdir(parents=True, exist_ok=True)
    _write(out / "trajectory.txt", causal)
    _write(out / "trajectory_smoothed.txt", smoothed)
    report = est.report()
    print(
        f"{len(causal)} poses, {len(smoothed)} smoothed keyframes -> {out}; {report.resets} resets, "
        f"{report.zero_velocity_keyframes} zero-velocity keyframes"
    )
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="run vio run and keep the backend's inputs")
    rec.add_argument("--sequence", required=True)
    rec.add_argument("--out", type=Path, required=True, help="the recording (.pkl)")
    rec.add_argument("vio_args", nargs="*", help="after --: more `vio run` options (e.g. --config C.yaml)")
    rep = sub.add_parser("replay", help="run the backend alone on a recording")
    rep.add_argument("recording", type=Path)
    rep.add_argument("--out", type=Path, required=True, help="folder for the trajectories")
    rep.add_argument("--set", nargs="*", default=[], metavar="SECTION.FIELD=VALUE", help="BackendConfig overrides")
    args = parser.parse_args()
    if args.command == "record":
        return record(args.sequence, args.out, args.vio_args)
    if not args.recording.is_file():
        print(f"backend_replay: {args.recording}: no such recording", file=sys.stderr)
        return 2
    return replay(args.recording, args.out, args.set)


if __name__ == "__main__":
    sys.exit(main())
