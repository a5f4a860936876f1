"""``mapcal edit LAYOUT.yaml``: place landmarks and labels on a floor plan in the browser."""

from __future__ import annotations

import argparse
import os
import sys
from urllib.parse import urlsplit

from mapcal.editor import run_editor


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``edit`` sub-command."""
    p = subparsers.add_parser(
        "edit", help="place landmarks and labels on a floor plan in the browser (writes layout.yaml)",
        description="Serve a local web page (http://127.0.0.1 only, guarded by a random token) to "
                    "place VLP landmarks and labels on a floor plan and save LAYOUT.yaml, validated "
                    "as 'mapcal calibrate' validates it. Prints one line 'mapcal edit: URL' on "
                    "stdout; stops on Ctrl-C or SIGTERM.")
    p.add_argument("layout", metavar="LAYOUT.yaml",
                   help="layout to edit; created when missing and --image is given")
    p.add_argument("--image", metavar="PLAN.png", default=None,
                   help="the floor-plan image of a new layout (an existing layout names its own)")
    p.add_argument("--port", type=int, default=0, metavar="N",
                   help="TCP port on 127.0.0.1 (default 0: any free port)")
    p.add_argument("--no-browser", action="store_true", help="print the URL but do not open a browser")
    p.add_argument("--calibration", metavar="DIR", default=None,
                   help="a 'mapcal calibrate --out' folder: show its per-landmark residuals and "
                        "inlier state and per-label uncertainty on the plan; a calibration of "
                        "another floor plan is refused, landmarks removed or moved since it was "
                        "made are warned about")
    p.add_argument("--max-pixels", type=int, default=None, metavar="N",
                   help="refuse larger plan images (default 400000000 or $MAPCAL_MAX_PIXELS)")
    p.set_defaults(func=run)


def _has_display() -> bool:
    """Whether a graphical browser can be shown (on Linux/BSD: an X11 or Wayland session)."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def _open_browser(url: str) -> bool:
    """Open ``url`` in a graphical browser, its output kept off our stdout (which holds the URL line)."""
    import webbrowser

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 1)
            return webbrowser.open(url)
    except webbrowser.Error:
        return False
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def run(args: argparse.Namespace) -> int:
    """Serve the editor until Ctrl-C or SIGTERM."""

    def ready(url: str) -> None:
        print(f"mapcal edit: {url}", flush=True)
        if not args.no_browser:
            if not _has_display():
                port = urlsplit(url).port
                print(f"mapcal edit: no display here; open the URL above in a browser on this machine, or "
                      f"from another one through 'ssh -L {port}:127.0.0.1:{port} THIS_HOST'", file=sys.stderr)
            elif not _open_browser(url):
                print("mapcal edit: no browser found; open the URL above", file=sys.stderr)
        print("mapcal edit: serving; Ctrl-C stops", file=sys.stderr, flush=True)

    def warn(line: str) -> None:
        print(f"mapcal edit: warning: {line}", file=sys.stderr, flush=True)

    run_editor(args.layout, image_path=args.image, port=args.port, calibration_dir=args.calibration,
               max_pixels=args.max_pixels, on_ready=ready, on_warning=warn)
    return 0
