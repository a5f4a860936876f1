"""``route.png``: map, inflated costmap, global path and simulated trajectory."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from mapcal.nav.costmap import Costmap


def render_route_png(costmap: Costmap, waypoints: np.ndarray,
                     trajectory: np.ndarray | None = None, title: str = "") -> bytes:
    """PNG bytes of the costmap with the plan (and the simulated trajectory).

    Parameters
    ----------
    costmap : Costmap
        OccupancyGrid order; drawn with row 0 at the bottom (map frame, metres).
    waypoints : ndarray of shape (N, 3)
        Global plan, map frame.
    trajectory : ndarray of shape (M, 3), optional
        Simulated robot poses.
    title : str
        Figure title.
    """
    c = costmap.costs
    h, w = c.shape
    x0, y0 = costmap.origin[0], costmap.origin[1]
    extent = (x0, x0 + w * costmap.resolution, y0, y0 + h * costmap.resolution)
    rgb = np.full((h, w, 3), 1.0)
    inflated = (c > 0) & (c < 253)
    shade = c.astype(float) / 252.0
    rgb[inflated] = np.column_stack([np.ones(inflated.sum()), 1.0 - 0.7 * shade[inflated],
                                     1.0 - 0.9 * shade[inflated]])
    rgb[c == 253] = (0.95, 0.55, 0.2)
    rgb[c == 254] = (0.0, 0.0, 0.0)
    rgb[c == 255] = (0.75, 0.75, 0.75)
    fig = Figure(figsize=(8, 8 * h / max(w, 1) + 0.6), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(rgb, origin="lower", extent=extent, interpolation="nearest",
              cmap=ListedColormap(["white"]))
    if len(waypoints):
        ax.plot(waypoints[:, 0], waypoints[:, 1], "-", color="tab:green", lw=2, label="global plan")
        ax.plot(*waypoints[0, :2], "o", color="tab:blue", ms=8, label="start")
        ax.plot(*waypoints[-1, :2], "*", color="tab:red", ms=14, label="goal")
    if trajectory is not None and len(trajectory):
        ax.plot(trajectory[:, 0], trajectory[:, 1], "--", color="tab:purple", lw=1.5,
                label="simulated robot (DWA)")
    known = np.argwhere(c != 255)
    if len(known):
        lo = known.min(axis=0) - 10
        hi = known.max(axis=0) + 11
        ax.set_xlim(x0 + max(lo[1], 0) * costmap.resolution, x0 + min(hi[1], w) * costmap.resolution)
        ax.set_ylim(y0 + max(lo[0], 0) * costmap.resolution, y0 + min(hi[0], h) * costmap.resolution)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=8)
    if title:
        # label ids may hold '$' (matplotlib mathtext) or lone surrogates: draw them literally
        text = title.encode("utf-8", "replace").decode("utf-8").replace("$", r"\$")
        ax.set_title(text.replace("; ", "\n"), fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    return buf.getvalue()
