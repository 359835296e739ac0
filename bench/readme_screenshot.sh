#!/usr/bin/env bash
# The README's viewer screenshot (docs/viewer.jpg), from this project's own output: a 10 s synthetic street
# (seed 3), `vio run --rrd`, then the Rerun viewer headless (bench/viewer_screenshot.py) 8 s in, as JPEG.
#     bash bench/readme_screenshot.sh [WORK_DIR]     (needs mdvio[viz]; a few minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-$(mktemp -d)}"
[ -d "$work/street/mav0" ] || vio synth --preset dynamic --seed 3 --duration 10 --out "$work/street" --no-progress
vio run --sequence "$work/street" --out "$work/run" --rrd "$work/run.rrd" --quiet --overwrite
python bench/viewer_screenshot.py "$work/run.rrd" "$work/viewer.png" --size 1600x900 --time 8
python -c "import cv2, sys; cv2.imwrite(sys.argv[2], cv2.imread(sys.argv[1]), [cv2.IMWRITE_JPEG_QUALITY, 85])" \
    "$work/viewer.png" docs/viewer.jpg
echo "docs/viewer.jpg from $work/run.rrd"
