"""``mapcal synth --seed N --out DIR``: a synthetic scenario with ground truth (docs/formats.md)."""

from __future__ import annotations

import argparse
import json

from mapcal.atomic import FORCE_HELP, atomic_output_dir, prepare_output
from mapcal.synth import SynthParams
from mapcal.synth.camera_params import CameraFrameParams
from mapcal.synth.params import LAYOUT_KINDS, MAX_PLAN_PIXELS

_DEFAULTS = SynthParams()
_CAM = CameraFrameParams()


def _frame_size(text: str) -> tuple[int, int]:
    """``--frame-size WxH``: two positive integers."""
    parts = text.lower().split("x")
    try:
        w, h = (int(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frame-size expects WxH, e.g. 640x480, got "
                                         f"{text!r}") from None
    return w, h


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``synth`` sub-command."""
    p = subparsers.add_parser(
        "synth", help="generate a synthetic office scenario with ground truth",
        description="Generate an office floor from a seed and write what a real user has -- a "
                    "floor plan (layout.yaml + floor.png), a SLAM sensor map (sensor_map.yaml + "
                    ".pgm, map_saver format), VLP observations (vlp.csv) and SLAM poses "
                    "(slam.tum), with --camera-frames also ceiling-camera frames for `mapcal "
                    "vlp` -- plus ground_truth.yaml (world_to_slam, time_offset = VLP clock "
                    "minus SLAM clock, labels and corners in world, SLAM and layout pixels). "
                    "The same seed and options always give the same files.")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be empty "
                   "or absent unless --force)")
    p.add_argument("--landmarks", type=int, default=_DEFAULTS.landmarks, metavar="N",
                   help=f"number of VLP lights (default {_DEFAULTS.landmarks})")
    p.add_argument("--layout-kind", choices=LAYOUT_KINDS, default=_DEFAULTS.layout_kind,
                   help="blueprint: accurate plan (scale error < 1%%); floormap: rough plan "
                        "(per-axis scale error 3-15%%, moved/missing furniture, blur) "
                        f"(default {_DEFAULTS.layout_kind})")
    p.add_argument("--resolution", type=float, default=_DEFAULTS.resolution, metavar="M",
                   help=f"sensor map resolution, m/cell (default {_DEFAULTS.resolution})")
    p.add_argument("--plan-resolution", type=float, default=_DEFAULTS.plan_resolution,
                   metavar="M", help="nominal floor-plan resolution, m/px, up to 0.5; the plan "
                                     "(width x height / M^2) may have at most "
                                     f"{MAX_PLAN_PIXELS:,} pixels "
                                     f"(default {_DEFAULTS.plan_resolution})")
    p.add_argument("--width", type=float, default=_DEFAULTS.width, metavar="M",
                   help=f"building width (x), metres, 8..200 (default {_DEFAULTS.width:g})")
    p.add_argument("--height", type=float, default=_DEFAULTS.height, metavar="M",
                   help=f"building height (y), metres, 6..200 (default {_DEFAULTS.height:g})")
    p.add_argument("--bag-format", choices=("none", "ros1", "mcap"), default="none",
                   help="also write the streams as a robot recording: ros1 (recording.bag) or "
                        "mcap (ROS 2 folder recording/) with /tf, /tf_static, /slam_pose and "
                        "/vlp/pose (default none)")
    p.add_argument("--time-offset", type=float, default=None, metavar="S",
                   help="VLP clock minus SLAM clock, seconds (default: drawn from the seed, "
                        "within ±0.2 s)")
    g = p.add_argument_group("ceiling-camera frames for `mapcal vlp` (DESIGN 4.10)")
    g.add_argument("--camera-frames", action="store_true",
                   help="also render the tour's ceiling-camera frames into camera/: "
                        "camera.yaml, leds.yaml, tilt.csv, frames/<t>.png and the per-frame "
                        "truth.csv (only frames with a light in view)")
    g.add_argument("--frame-size", type=_frame_size, default=(_CAM.width, _CAM.height),
                   metavar="WxH", help="centred crop of the 2048x1536 thesis camera (f 1450 px, "
                                       f"20 us row time) (default {_CAM.width}x{_CAM.height}, "
                                       "~0.17 MB per PNG frame)")
    g.add_argument("--frame-rate", type=float, default=_CAM.rate_hz, metavar="HZ",
                   help=f"frame-rate cap, Hz (default {_CAM.rate_hz:g})")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate the options, generate the scenario and write it atomically."""
    from mapcal.synth import generate, write_scenario  # OpenCV and SciPy: not for --help
    params = SynthParams(seed=args.seed, width=args.width, height=args.height,
                         landmarks=args.landmarks, layout_kind=args.layout_kind,
                         resolution=args.resolution, plan_resolution=args.plan_resolution,
                         time_offset=args.time_offset)
    camera = CameraFrameParams(width=args.frame_size[0], height=args.frame_size[1],
                               rate_hz=args.frame_rate) if args.camera_frames else None
    target = prepare_output(args.out, force=args.force)
    scenario = generate(params)
    with atomic_output_dir(target) as tmp:
        files = write_scenario(scenario, tmp, bag_format=args.bag_format, camera=camera)
    frames = sorted((target.path / "camera" / "frames").glob("*.png")) if camera else []
    tour = scenario.truth["tour"]
    summary = {
        "out": str(args.out),
        "files": [f.name for f in files],
        "seed": params.seed,
        "layout_kind": params.layout_kind,
        "landmarks": params.landmarks,
        "labels": len(scenario.truth["labels"]),
        "corners": len(scenario.truth["corners"]),
        "sensor_map_size": [scenario.sensor_map.width, scenario.sensor_map.height],
        "tour_length_m": tour["length_m"],
        "tour_duration_s": tour["duration_s"],
        "vlp_observations": tour["vlp_observations"],
        "world_to_slam": scenario.truth["world_to_slam"],
        "time_offset": scenario.truth["time_offset"],
    }
    if camera is not None:
        summary["camera_frames"] = {"frames": len(frames), "size": [camera.width, camera.height],
                                    "rate_hz": camera.rate_hz,
                                    "bytes": sum(f.stat().st_size for f in frames)}
    if args.json:
        print(json.dumps(summary))
        return 0
    w2s = summary["world_to_slam"]
    print(f"scenario:    seed {params.seed}, {params.width:g} x {params.height:g} m, "
          f"{params.layout_kind}, {params.landmarks} landmarks -> {args.out}")
    print(f"files:       {', '.join(summary['files'])}")
    print(f"sensor map:  {summary['sensor_map_size'][0]} x {summary['sensor_map_size'][1]} cells "
          f"at {params.resolution:g} m")
    print(f"tour:        {tour['length_m']:.1f} m in {tour['duration_s']:.0f} s, "
          f"{tour['vlp_observations']} VLP observations, {tour['slam_poses']} SLAM poses")
    print(f"truth:       world_to_slam x {w2s['x']:.3f} y {w2s['y']:.3f} yaw {w2s['yaw']:.4f} rad, "
          f"time_offset {summary['time_offset']:+.3f} s, {summary['labels']} labels, "
          f"{summary['corners']} corners")
    if camera is not None:
        cf = summary["camera_frames"]
        print(f"camera:      {cf['frames']} frames {camera.width}x{camera.height} at <= "
              f"{camera.rate_hz:g} Hz with a light in view, {cf['bytes'] / 1e6:.1f} MB -> "
              f"{args.out}/camera/ (mapcal vlp --frames {args.out}/camera/frames --camera "
              f"{args.out}/camera/camera.yaml --leds {args.out}/camera/leds.yaml --tilt "
              f"{args.out}/camera/tilt.csv)")
    return 0
