"""Options and printing shared by the command modules (``calibrate``, ``demo``, ``bag-info``,
``bag-export``).

Command modules import this helper module, never each other. The calibration
library is imported only by the functions that need it, so that ``bag-info``
starts quickly.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from mapcal.vlp import OUTLINE_FITS, POSE_METHODS, TRACK_MAX_DT_S, TRACK_MAX_SPEED

if TYPE_CHECKING:
    from mapcal.bags.streams import BagStreamOptions
    from mapcal.calibrate import Calibration, CalibrationOptions
    from mapcal.vlp.pipeline import VlpOptions

TIME_OFFSET_HELP = ("VLP clock minus SLAM clock, seconds; subtracted from VLP times "
                    "(a VLP clock 2 s ahead needs --time-offset 2), or 'auto' to estimate it "
                    "from the streams within --max-offset. Default 0")


def _offset(text: str) -> float | str:
    """``--time-offset``: seconds or ``auto``."""
    if text.strip().lower() == "auto":
        return "auto"
    return _float("--time-offset")(text)


def _float(name: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} expects a number, got {text!r}") from None
        return value
    return parse


def add_calibration_arguments(p: argparse.ArgumentParser, *,
                              time_offset_help: str = TIME_OFFSET_HELP) -> None:
    """The calibration options shared by ``calibrate`` (and ``demo``)."""
    from mapcal.calibrate import METHODS, MODEL_CHOICES, REFINE_CHOICES, WALL_RULES, WARPS

    p.add_argument("--method", choices=METHODS, default="lsq",
                   help="thesis (chapter-5 pairwise method), lsq (least squares, default) or "
                        "ransac (robust, needs >= 4 landmarks)")
    p.add_argument("--model", choices=MODEL_CHOICES, default="auto",
                   help="similarity (rotation, one scale), axis-scale (a scale per plan axis) or "
                        "auto (default: axis-scale when >= 3 well-spread landmarks support it)")
    p.add_argument("--warp", choices=WARPS, default="thesis",
                   help="map warping: thesis (forward mapping, default) or fast (cv2.warpAffine)")
    p.add_argument("--max-dt", type=_float("--max-dt"), default=0.1, metavar="S",
                   help="pair a VLP observation only when SLAM poses lie within S seconds on both "
                        "sides (default 0.1)")
    p.add_argument("--time-offset", type=_offset, default=0.0, metavar="S|auto",
                   help=time_offset_help)
    p.add_argument("--max-offset", type=_float("--max-offset"), default=5.0, metavar="S",
                   help="--time-offset auto searches +-S seconds (default 5)")
    p.add_argument("--resolution", type=_float("--resolution"), default=None, metavar="M",
                   help="metres per pixel of the calibrated map (default: the sensor map's)")
    p.add_argument("--no-reject", dest="reject", action="store_false",
                   help="lsq: keep every landmark (default: with >= 4 landmarks, leave out one "
                        "whose leave-one-out residual shows it misplaced, and name it)")
    p.add_argument("--wall-rule", choices=WALL_RULES, default="keep",
                   help="keep (default): a calibrated cell holding any plan wall pixel is a wall, "
                        "so thin walls survive shrinking; average: the thesis' plain "
                        "8-neighbourhood average")
    p.add_argument("--refine", choices=REFINE_CHOICES, default="walls",
                   help="walls (default): after the landmark fit, align the plan's walls to the "
                        "sensor map's obstacles, kept only when it helps; none: landmarks only")
    p.add_argument("--no-map-aspect", dest="map_aspect", action="store_false",
                   help="with 2 landmarks and --model auto, keep a similarity instead of fitting "
                        "the plan's aspect ratio to the sensor map's walls")


def options_from_args(args: argparse.Namespace) -> CalibrationOptions:
    """CalibrationOptions from parsed arguments (validated there)."""
    from mapcal.calibrate import CalibrationOptions

    auto = args.time_offset == "auto"
    return CalibrationOptions(method=args.method, model=args.model, warp=args.warp,
                              max_dt=args.max_dt, time_offset=0.0 if auto else args.time_offset,
                              resolution=args.resolution, map_aspect=args.map_aspect,
                              time_offset_auto=auto, max_offset=args.max_offset,
                              reject=args.reject, wall_rule=args.wall_rule, refine=args.refine)


def print_summary(cal: Calibration, out: Path, notes: list[str]) -> None:
    """The few lines ``calibrate`` prints on success."""
    print(f"calibrated with {cal.method} / {cal.model} ({cal.model_reason})")
    print(f"  {len(cal.keypoints)} landmarks, RMS residual {cal.rms_residual_m:.3f} m; "
          f"sensor rotation {cal.sensor_rotation_deg:.1f} deg; plan scale "
          f"{cal.layout_scale[0]:.3f} x {cal.layout_scale[1]:.3f}")
    if cal.refinement is not None:
        print(f"  wall refinement: {cal.refinement.reason}")
    if cal.time_offset_estimated:
        print(f"  clock offset (VLP minus SLAM) estimated {cal.time_offset_s:+.3f} s "
              f"± {cal.time_offset_sigma_s or 0.0:.3f} s")
    for w in cal.warnings:
        print(f"  warning: {w}")
    for n in notes:
        print(f"  label: {n}")
    print(f"wrote {out}/: calibration.yaml, calibrated_map, aligned_sensor_map and fused_map "
          "(.yaml/.pgm), overlay.png, labels.yaml, report.md")


def add_bag_stream_arguments(p: argparse.ArgumentParser) -> None:
    """Where the VLP and SLAM streams are in a bag (DESIGN 4.8), for ``bag-export`` and ``calibrate``."""
    g = p.add_argument_group("bag streams (DESIGN 4.8)")
    g.add_argument("--vlp-topic", metavar="T", default=None,
                   help="VLP topic (default: the one topic whose name contains 'vlp')")
    g.add_argument("--vlp-fields", metavar="landmark_id=PATH,x=PATH,y=PATH", default=None,
                   help="field paths of a custom VLP message (optional t=PATH; default: the "
                        "header stamp); without it the topic must be PointStamped, PoseStamped "
                        "or PoseWithCovarianceStamped")
    g.add_argument("--vlp-radius", type=_float("--vlp-radius"), default=2.0, metavar="M",
                   help="position-only VLP messages: the landmark is the nearest layout landmark "
                        "within M metres (default 2.0)")
    g.add_argument("--slam-topic", metavar="T", default=None,
                   help="SLAM pose topic (PoseStamped, PoseWithCovarianceStamped, Odometry, e.g. "
                        "/amcl_pose); default: the /tf chain of --slam-frames")
    g.add_argument("--slam-frames", metavar="PARENT,CHILD", default=None,
                   help="tf chain of the SLAM pose (default map,base_link; base_footprint when "
                        "there is no base_link)")
    g.add_argument("--transform-tolerance", type=_float("--transform-tolerance"), default=0.0,
                   metavar="S", help="seconds by which the localiser future-dates the PARENT "
                                     "edge (AMCL's transform_tolerance, e.g. 1.0); default 0")
    add_msg_def_argument(g)


def add_msg_def_argument(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--msg-def`` (DESIGN 4.8), the same for ``bag-info``, ``bag-export`` and ``calibrate``."""
    p.add_argument("--msg-def", action="append", default=[], metavar="FILE_OR_DIR",
                   help=".msg file (laid out as pkg/msg/Name.msg) or folder, for bags without "
                        "embedded message definitions; repeatable")


def msg_defs_from_args(args: argparse.Namespace) -> tuple[Path, ...]:
    """The ``--msg-def`` files and folders given, in order."""
    return tuple(Path(p) for p in args.msg_def)


def bag_options_from_args(args: argparse.Namespace) -> BagStreamOptions:
    """BagStreamOptions from parsed arguments (validated there)."""
    from mapcal.bags.streams import BagStreamOptions, parse_slam_frames, parse_vlp_fields

    return BagStreamOptions(
        vlp_topic=args.vlp_topic,
        vlp_fields=parse_vlp_fields(args.vlp_fields) if args.vlp_fields else (),
        vlp_radius=args.vlp_radius, slam_topic=args.slam_topic,
        slam_frames=parse_slam_frames(args.slam_frames) if args.slam_frames else None,
        transform_tolerance=args.transform_tolerance,
        msg_defs=msg_defs_from_args(args))


def add_camera_vlp_arguments(p: argparse.ArgumentParser | argparse._ArgumentGroup, *,
                             required: bool, method_flag: str = "--method",
                             fit_flag: str = "--fit") -> None:
    """Camera VLP inputs and settings (DESIGN 4.10), shared by ``vlp`` and ``calibrate --frames``.

    ``method_flag`` / ``fit_flag`` name the pose method and outline fit options
    (``calibrate`` has its own ``--method``, so it passes ``--vlp-method``); their
    values land in ``args.vlp_method`` and ``args.vlp_fit``.
    """
    p.add_argument("--image-topic", metavar="T",
                   help="bag image topic (default: the bag's only Image/CompressedImage topic)")
    p.add_argument("--imu-topic", metavar="T",
                   help="bag sensor_msgs/Imu topic for the attitude when --tilt is not given "
                        "(default: the bag's only Imu topic, if any)")
    p.add_argument("--camera", required=required, metavar="CAMERA.yaml",
                   help="ROS camera_info YAML plus row_time_s and mount")
    p.add_argument("--leds", required=required, metavar="LEDS.yaml",
                   help="LED database: id, world [x, y, z], diameter_m, code, bit_rate_hz")
    p.add_argument("--tilt", metavar="TILT.csv",
                   help="robot attitude t,roll,pitch,yaw (radians, R = Rz Ry Rx); without it "
                        "the robot is level and the yaw must come from frames with >= 2 LEDs")
    p.add_argument("--tilt-max-dt", type=_float("--tilt-max-dt"), default=0.1, metavar="S",
                   help="tilt samples needed within S seconds before and after each frame "
                        "(default 0.1)")
    p.add_argument(method_flag, dest="vlp_method", choices=POSE_METHODS, default="plane",
                   help="camera height from the known LED and mount heights (plane, default, "
                        "more accurate) or from the LED's apparent size (range, eq. 3-6)")
    p.add_argument(fit_flag, dest="vlp_fit", choices=OUTLINE_FITS, default="circle",
                   help="outline model in tilt-rectified coordinates (default circle)")
    p.add_argument("--min-periods", type=_float("--min-periods"), default=1.5, metavar="P",
                   help="answer unknown when the LED spans fewer than P code periods of rows "
                        "(default 1.5)")
    p.add_argument("--track-max-dt", type=_float("--track-max-dt"), default=TRACK_MAX_DT_S,
                   metavar="S",
                   help="with an attitude: a blob too short to decode takes the id of an LED "
                        "decoded within S seconds, when it is where that LED must be and no other "
                        f"LED can be (robot at most {TRACK_MAX_SPEED:g} m/s); 0 turns it off "
                        f"(default {TRACK_MAX_DT_S:g})")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="frames processed in parallel (default 2)")


def vlp_options_from_args(args: argparse.Namespace) -> VlpOptions:
    """VlpOptions from :func:`add_camera_vlp_arguments`'s arguments (validated there)."""
    from mapcal.vlp.decode import DecodeParams
    from mapcal.vlp.pipeline import VlpOptions
    from mapcal.vlp.pose import PoseParams
    from mapcal.vlp.track import TrackParams

    return VlpOptions(decode=DecodeParams(min_periods=args.min_periods),
                      pose=PoseParams(method=args.vlp_method, fit=args.vlp_fit),
                      tilt_max_gap_s=args.tilt_max_dt, workers=args.workers,
                      track=TrackParams(max_dt_s=args.track_max_dt))
