"""`vio calib`: convert a rig's calibration between the EuRoC layout and Kalibr's files (both ways), optionally with
the camera-IMU time offset and extrinsic rotation a `vio run` estimated online (`--estimate report.json`)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mdvio.calib.convert import FORMATS, Calibration, calibration_files, read_calibration, write_calibration
from mdvio.errors import InputError, MdvioError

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
    parser.add_argument(
        "--estimate",
        type=Path,
        default=None,
        metavar="REPORT",
        help="a run's report.json: write its online estimates (time offset, cam0 extrinsic rotation) into the files",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace calibration files already in OUTDIR")


def apply_estimate(calib: Calibration, report_path: Path) -> list[str]:
    """Put the online calibration of the run whose `report.json` is `report_path` into `calib`: the time offset
    into every camera (one clock for the rig), cam0's estimated `T_B_C`, and the other cameras moved with cam0 so
    the rig's own geometry stays. Returns what changed, a line each."""
    from mdvio.vio.report.run_report import read_report

    if not report_path.is_file():
        raise InputError(f"--estimate {report_path}: no such file")
    try:
        report = read_report(report_path.read_text())
    except ValueError as err:
        raise InputError(f"--estimate {report_path}: not a vio run report ({err})") from None
    cal = report.calibration
    if cal is None:
        raise InputError(f"--estimate {report_path}: the run estimated no calibration (--estimate-time-offset on)")
    changed = []
    if cal.time_offset_estimated:
        for camera in calib.cameras:
            camera.timeshift_cam_imu_s = cal.time_offset_s
        changed.append(f"timeshift_cam_imu {cal.time_offset_s:+.6f} s (sigma {cal.time_offset_sigma_s * 1e3:.2f} ms)")
    if cal.extrinsic_rotation_estimated:
        old = calib.cameras[0].T_B_C
        new = np.array(cal.T_B_C, float)
        for camera in calib.cameras:
            camera.T_B_C = new @ np.linalg.inv(old) @ camera.T_B_C
        changed.append("cam0 T_B_C rotation corrected by " + ", ".join(f"{d:+.3f}" for d in cal.rotation_correction_deg)
                       + " deg (rotation vector, camera frame)")  # fmt: skip
    return changed


def run(args: argparse.Namespace) -> int:
    """Read the source calibration, refuse to overwrite unless asked, write the target format."""
    (src_fmt, src), (dst_fmt, dst) = args.source, args.target
    for flag, fmt in (("--from", src_fmt), ("--to", dst_fmt)):
        if fmt not in FORMATS:
            raise MdvioError(f"{flag} {fmt!r}: the format is one of {', '.join(FORMATS)}")
    calib = read_calibration(src_fmt, Path(src))
    if args.estimate is not None:
        for line in apply_estimate(calib, args.estimate):
            print(line)
    out = Path(dst)
    if out.exists() and not out.is_dir():
        raise MdvioError(f"--to {out}: exists and is not a folder")
    existing = [p for p in calibration_files(dst_fmt, out, calib) if p.exists()]
    if existing and not args.overwrite:
        raise MdvioError(f"--to {out}: {existing[0]} exists (pass --overwrite to replace it)")
    files = write_calibration(dst_fmt, out, calib)
    print(f"{len(calib.cameras)} camera(s){' and the IMU' if calib.imu else ''} -> " + ", ".join(map(str, files)))
    return 0
