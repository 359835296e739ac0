"""`vio synth`: write a synthetic dynamic-street sequence in the EuRoC layout (with labels and ground truth)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from mdvio.calib.euroc_yaml import read_euroc_imu_yaml
from mdvio.datasets.synthetic.hard_motion import ROTATION_STYLES
from mdvio.datasets.synthetic.motion import STYLES
from mdvio.datasets.synthetic.presets import PRESETS
from mdvio.datasets.synthetic.sequence import SynthConfig, check_output_dir, generate_sequence, remove_sequence
from mdvio.errors import MdvioError

HELP = "Generate a synthetic street sequence (EuRoC layout, motion labels and truth, Cityscapes ids, ground truth)."
MAX_TIME_OFFSET_S = 1.0  # camera-IMU offsets are milliseconds; a second is a unit mistake
MAX_DURATION_S = 3600.0  # an hour of 20 Hz frames is 72,000 PNGs: beyond that a typo, not a sequence
MAX_EXTRINSIC_ERROR_DEG = 45.0  # a calibration off by more is a different mounting, not an error to recover from
MAX_EXTRINSIC_ERROR_M = 1.0  # the camera sits centimetres from the IMU: a metre is a unit mistake
MAX_EXPOSURE_S = 0.1  # a camera at 20 Hz exposes for milliseconds: a tenth of a second is a unit mistake
MOTIONS = STYLES + ROTATION_STYLES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of `vio synth`."""
    parser.add_argument("--preset", default="dynamic", help=f"one of {', '.join(PRESETS)} (default dynamic)")
    parser.add_argument("--seed", type=int, default=0, help="random seed; the same seed gives identical files")
    parser.add_argument("--duration", type=float, default=None, help="length in seconds (default: the preset's)")
    parser.add_argument("--out", type=Path, required=True, help="output folder (holds mav0/)")
    parser.add_argument(
        "--motion",
        default="handheld",
        help=f"one of {', '.join(MOTIONS)} (default handheld; rotation: the camera only turns about its centre, "
        "pan: with whip pans of ~300 deg/s)",
    )
    parser.add_argument("--distortion", default="radtan", help="radtan (EuRoC cam0) or none")
    parser.add_argument("--static-start", type=float, default=0.0, help="seconds the body stays still at the start")
    parser.add_argument(
        "--time-offset",
        type=float,
        default=0.0,
        help="camera-IMU offset S in seconds, t_imu = t_cam + S (Kalibr's timeshift_cam_imu; default 0)",
    )
    parser.add_argument(
        "--stated-time-offset",
        type=float,
        default=None,
        help="the offset cam0/sensor.yaml states, in seconds (default: the true --time-offset; images unchanged)",
    )
    parser.add_argument(
        "--extrinsic-error",
        default=None,
        metavar="ROLL,PITCH,YAW[,X,Y,Z]",
        help="cam0/sensor.yaml states T_BS = T_B_C_true @ T_err, T_err in the camera frame: Rz(yaw) Ry(pitch) Rx(roll) "
        "in degrees, (x, y, z) in metres (images unchanged; a leading minus needs --extrinsic-error=-1,0,0)",
    )
    parser.add_argument(
        "--stops",
        default=None,
        metavar="START:STILL[,...]",
        help="the body halts mid-run: from START s it slows down over 1 s and stands still for STILL s",
    )
    parser.add_argument(
        "--blackout",
        default=None,
        metavar="START:LENGTH[:white][,...]",
        help="frames from START s for LENGTH s are black (a covered lens) or, with :white, saturated",
    )
    parser.add_argument(
        "--exposure", type=float, default=0.0, help="motion blur over this exposure, seconds (default 0: none)"
    )
    parser.add_argument("--imu-yaml", type=Path, default=None, help="an EuRoC imu0/sensor.yaml for the noise levels")
    parser.add_argument(
        "--cityscapes-every", type=int, default=1, help="copy every k-th frame to cityscapes/ (0: none)"
    )
    parser.add_argument("--overwrite", action="store_true", help="write into a non-empty --out folder")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Check the flags, then generate."""
    if args.preset not in PRESETS:
        raise MdvioError(f"--preset {args.preset!r}: not one of {', '.join(PRESETS)}")
    if args.motion not in MOTIONS:
        raise MdvioError(f"--motion {args.motion!r}: not one of {', '.join(MOTIONS)}")
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= MAX_DURATION_S):
        raise MdvioError(f"--duration {args.duration}: must be > 0 and at most {MAX_DURATION_S:.0f} seconds")
    if not (math.isfinite(args.static_start) and args.static_start >= 0):
        raise MdvioError(f"--static-start {args.static_start}: must be >= 0 seconds")
    if not (math.isfinite(args.time_offset) and abs(args.time_offset) <= MAX_TIME_OFFSET_S):
        raise MdvioError(f"--time-offset {args.time_offset}: must be within +-{MAX_TIME_OFFSET_S} seconds")
    stated = args.stated_time_offset
    if stated is not None and not (math.isfinite(stated) and abs(stated) <= MAX_TIME_OFFSET_S):
        raise MdvioError(f"--stated-time-offset {stated}: must be within +-{MAX_TIME_OFFSET_S} seconds")
    extrinsic_error = None if args.extrinsic_error is None else parse_extrinsic_error(args.extrinsic_error)
    stops = parse_spans("--stops", args.stops, kinds=())
    blackouts = parse_spans("--blackout", args.blackout, kinds=("dark", "white"))
    if not (math.isfinite(args.exposure) and 0 <= args.exposure <= MAX_EXPOSURE_S):
        raise MdvioError(f"--exposure {args.exposure}: must be between 0 and {MAX_EXPOSURE_S} seconds")
    if args.cityscapes_every < 0:
        raise MdvioError(f"--cityscapes-every {args.cityscapes_every}: must be >= 0")
    check_output_dir(args.out, args.overwrite)
    remove_sequence(args.out)  # an earlier, longer sequence must not leave frames beyond the new one's end
    config = SynthConfig(
        preset=args.preset,
        seed=args.seed,
        duration_s=args.duration,
        motion=args.motion,
        distortion=args.distortion,
        static_start_s=args.static_start,
        cityscapes_every=args.cityscapes_every,
        time_offset_s=args.time_offset,
        stated_time_offset_s=stated,
        extrinsic_error=extrinsic_error,
        stops=tuple((start, length) for start, length, _ in stops),
        blackouts=blackouts,
        exposure_s=args.exposure,
    )
    if args.imu_yaml is not None:
        config.imu_noise = read_euroc_imu_yaml(args.imu_yaml).noise
    generate_sequence(config, args.out, progress=not args.no_progress)
    print(f"wrote {args.out}")
    return 0


def parse_extrinsic_error(text: str) -> tuple[float, ...]:
    """`ROLL,PITCH,YAW[,X,Y,Z]` (degrees, metres) as a tuple of 3 or 6 floats; a one-line MdvioError naming
    `--extrinsic-error` unless each is a finite number, the angles within +-45 deg and the shifts within +-1 m."""
    flag = f"--extrinsic-error {text!r}"
    parts = text.split(",")
    if len(parts) not in (3, 6):
        raise MdvioError(f"{flag}: expected 3 or 6 comma-separated numbers ROLL,PITCH,YAW[,X,Y,Z], got {len(parts)}")
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        raise MdvioError(f"{flag}: expected numbers ROLL,PITCH,YAW[,X,Y,Z] (degrees, metres)") from None
    if not all(math.isfinite(v) for v in values):
        raise MdvioError(f"{flag}: holds NaN or inf")
    if any(abs(v) > MAX_EXTRINSIC_ERROR_DEG for v in values[:3]):
        raise MdvioError(f"{flag}: each angle must be within +-{MAX_EXTRINSIC_ERROR_DEG:.0f} degrees")
    if any(abs(v) > MAX_EXTRINSIC_ERROR_M for v in values[3:]):
        raise MdvioError(f"{flag}: each of X, Y, Z must be within +-{MAX_EXTRINSIC_ERROR_M:.0f} m")
    return values


def parse_spans(flag: str, text: str | None, kinds: tuple[str, ...]) -> tuple[tuple[float, float, str], ...]:
    """`START:LENGTH[:KIND][,...]` (seconds) as (start, length, kind) triples in time order, `kinds[0]` where
    no kind is given; a one-line MdvioError naming `flag` unless each is finite, START >= 0, LENGTH > 0, the
    kind one of `kinds` and the spans apart."""
    if text is None:
        return ()
    spans = []
    for part in text.split(","):
        fields = part.split(":")
        if not 2 <= len(fields) <= (3 if kinds else 2):
            form = "START:LENGTH[:KIND]" if kinds else "START:LENGTH"
            raise MdvioError(f"{flag} {text!r}: expected {form}, comma-separated, got {part!r}")
        try:
            start, length = float(fields[0]), float(fields[1])
        except ValueError:
            raise MdvioError(f"{flag} {text!r}: {part!r} is not two numbers START:LENGTH (seconds)") from None
        kind = fields[2] if len(fields) == 3 else (kinds[0] if kinds else "")
        if kinds and kind not in kinds:
            raise MdvioError(f"{flag} {text!r}: kind {kind!r} is not one of {', '.join(kinds)}")
        if not (math.isfinite(start) and math.isfinite(length) and start >= 0 and 0 < length <= MAX_DURATION_S):
            raise MdvioError(f"{flag} {text!r}: START must be >= 0 and LENGTH > 0 seconds")
        spans.append((start, length, kind))
    spans.sort()
    for (a, la, _), (b, _, _) in zip(spans, spans[1:], strict=False):
        if b < a + la + (2.0 if flag == "--stops" else 0.0):
            raise MdvioError(f"{flag} {text!r}: the spans overlap (a stop also needs 2 s to slow down and set off)")
    return tuple(spans)
