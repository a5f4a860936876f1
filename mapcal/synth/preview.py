"""Side-by-side PNG of a scenario folder: floor plan and SLAM sensor map.

Run ``python -m mapcal.synth.preview SCENARIO_DIR OUT.png``. Reads only the
written files (``layout.yaml``, its image, ``sensor_map.yaml``, ``slam.tum``,
``ground_truth.yaml`` when present).
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

from mapcal.atomic import atomic_write_bytes
from mapcal.errors import InputError, MapcalError
from mapcal.gridmap import load_map
from mapcal.imageio import load_yaml_mapping, read_gray_image
from mapcal.keypoints import read_slam_poses


def render_preview(scenario_dir: str | Path, out_png: str | Path, dpi: int = 110) -> Path:
    """Render the floor plan (with landmarks and labels) beside the sensor map (with the tour).

    Parameters
    ----------
    scenario_dir : path-like
        A folder written by ``mapcal synth``.
    out_png : path-like
        Output image.
    dpi : int

    Returns
    -------
    Path
        ``out_png``.
    """
    # the Figure API renders with its own Agg canvas: no process-wide backend switch, no pyplot state
    from matplotlib.figure import Figure

    d = Path(scenario_dir)
    layout = load_yaml_mapping(d / "layout.yaml", what="layout file")
    plan, _ = read_gray_image(d / str(layout.get("image", "")), what="floor plan")
    smap = load_map(d / "sensor_map.yaml")
    slam = read_slam_poses(d / "slam.tum").pose if (d / "slam.tum").exists() else None
    truth = (load_yaml_mapping(d / "ground_truth.yaml", what="ground truth", max_bytes=50_000_000)
             if (d / "ground_truth.yaml").exists() else {})

    fig = Figure(figsize=(15, 6.2), layout="constrained")
    ax0, ax1 = fig.subplots(1, 2)
    ax0.imshow(plan, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
    for lm in layout.get("landmarks", []):
        u, v = lm["pixel"]
        ax0.plot(u, v, "o", ms=9, mfc="none", mec="tab:orange", mew=2)
        ax0.annotate(f"light {lm['id']}", (u, v), xytext=(6, -8), textcoords="offset points",
                     color="tab:orange", fontsize=8, weight="bold")
    for lab in layout.get("labels", []):
        u, v = lab["pixel"]
        ax0.plot(u, v, "+", color="tab:blue", ms=6)
        if lab["id"] in ("D49", "D50", "TB", "B01"):
            ax0.annotate(lab["id"], (u, v), xytext=(4, 4), textcoords="offset points",
                         color="tab:blue", fontsize=8)
    ax0.set_title(f"floor plan {layout.get('image')} (nominal {layout.get('nominal_resolution')} "
                  "m/px): landmarks (orange), label poses (blue)", fontsize=10)
    ax0.set_xlabel("u [px]")
    ax0.set_ylabel("v [px]")

    x0, y0 = smap.origin[0], smap.origin[1]
    ext = (x0, x0 + smap.width * smap.resolution, y0, y0 + smap.height * smap.resolution)
    ax1.imshow(smap.image, cmap="gray", vmin=0, vmax=255, extent=ext, interpolation="nearest")
    if slam is not None and len(slam):
        ax1.plot(slam[:, 0], slam[:, 1], "-", color="tab:red", lw=0.6, alpha=0.7,
                 label="SLAM trajectory")
    for lid, lm in (truth.get("landmarks") or {}).items():
        ax1.plot(*lm["slam"], "o", ms=9, mfc="none", mec="tab:orange", mew=2)
        ax1.annotate(f"light {lid}", lm["slam"], xytext=(6, -8), textcoords="offset points",
                     color="tab:orange", fontsize=8, weight="bold")
    ax1.set_title(f"SLAM sensor map ({smap.resolution} m/cell, SLAM frame) and robot tour",
                  fontsize=10)
    ax1.set_xlabel("x [m]")
    ax1.set_ylabel("y [m]")
    ax1.legend(loc="lower right", fontsize=8)
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=dpi)
    return atomic_write_bytes(out_png, png.getvalue())


def main(argv: list[str] | None = None) -> int:
    """``python -m mapcal.synth.preview SCENARIO_DIR OUT.png``; exit 2 on bad input."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m mapcal.synth.preview SCENARIO_DIR OUT.png", file=sys.stderr)
        return 2
    try:
        if not Path(args[0]).is_dir():
            raise InputError(f"{args[0]}: not a scenario folder (made by mapcal synth)")
        print(render_preview(args[0], args[1]))
    except MapcalError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
