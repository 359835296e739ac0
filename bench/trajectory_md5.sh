#!/usr/bin/env bash
# Fingerprints of three runs, to show a refactor changed no number: `vio run` on the real EuRoC excerpt, on
# GTSAM's eqvio track file and on a 20 s synthetic dynamic street; prints the md5 of each trajectory file.
# Usage: bench/trajectory_md5.sh OUT_DIR   (run it before and after a change, compare the two listings)
set -euo pipefail
out=$(realpath -m "$1")
cd "$(dirname "$0")/.."
data="${MDVIO_SHARED_DATA:-../shared/data}"
eqvio=$(python -c "from mdvio.datasets.track_file import bundled_eqvio_path; print(bundled_eqvio_path())")
mkdir -p "$out"
[ -d "$out/street20" ] || vio synth --preset dynamic --duration 20 --seed 4 --out "$out/street20" --no-progress
vio run --sequence "$data/euroc_v101_micro" --out "$out/euroc" --overwrite --quiet >/dev/null
vio run --sequence "$eqvio" --out "$out/eqvio" --overwrite --quiet >/dev/null
vio run --sequence "$out/street20" --out "$out/street" --overwrite --quiet >/dev/null
(cd "$out" && md5sum ./*/trajectory.txt ./*/trajectory_smoothed.txt)
