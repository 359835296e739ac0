"""`vio calib`: convert a rig's calibration between the EuRoC layout and Kalibr's files (both ways)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mdvio.calib.convert import FORMATS, calibration_files, read_calibration, write_calibration
from mdvio.errors import MdvioError

HELP = "Convert calibration: EuRoC sensor.yaml files <-> Kalibr camchain-imucam.yaml + imu.yaml."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of `vio calib`."""
    parser.add_argument(
        "--from",
        dest="source",
        nargs=2,
        metavar=("FORMAT", "PATH"),
        required=True,
        help="euroc FOLDER (holding mav0/) or kalibr FOLDER_OR_CAMCHAIN (imu.yaml beside it is read too)",
    )
    parser.add_argument(
        "--to",
        dest="target",
        nargs=2,
        metavar=("FORMAT", "OUTDIR"),
        required=True,
        help="kalibr OUTDIR (camchain-imucam.yaml, imu.yaml) or euroc OUTDIR (mav0/camN, imu0 sensor.yaml)",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace calibration files already in OUTDIR")


def run(args: argparse.Namespace) -> int:
    """Read the source calibration, refuse to overwrite unless asked, write the target format."""
    (src_fmt, src), (dst_fmt, dst) = args.source, args.target
    for flag, fmt in (("--from", src_fmt), ("--to", dst_fmt)):
        if fmt not in FORMATS:
            raise MdvioError(f"{flag} {fmt!r}: the format is one of {', '.join(FORMATS)}")
    calib = read_calibration(src_fmt, Path(src))
    out = Path(dst)
    if out.exists() and not out.is_dir():
        raise MdvioError(f"--to {out}: exists and is not a folder")
    existing = [p for p in calibration_files(dst_fmt, out, calib) if p.exists()]
    if existing and not args.overwrite:
        raise MdvioError(f"--to {out}: {existing[0]} exists (pass --overwrite to replace it)")
    files = write_calibration(dst_fmt, out, calib)
    print(f"{len(calib.cameras)} camera(s){' and the IMU' if calib.imu else ''} -> " + ", ".join(map(str, files)))
    return 0
