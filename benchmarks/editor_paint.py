"""Frame time of the layout editor's plan view on a 10 000 x 8 000 plan, against naive drawing.

The page (``mapcal edit``) draws only the visible part of the plan, from a downsampled copy
when zoomed out. The reference, in the same browser and page, draws the whole full-size image
with the view transform each frame (what a plain ``ctx.drawImage(img, ...)`` would do).
Each frame is flushed with a 1-pixel ``getImageData`` so that the time includes rasterising.

Needs Playwright for Python and Chromium (``/usr/bin/chromium`` or ``$MAPCAL_CHROMIUM``)::

    python benchmarks/editor_paint.py              # 10000 x 8000, 40 frames per view
    python benchmarks/editor_paint.py --size 4000 3000 --frames 20
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import cv2
import numpy as np
from playwright.sync_api import sync_playwright

from mapcal.editor.server import open_editor

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]

FRAME_JS = """([frames, naive]) => {
  const E = window.mapcalEditor, canvas = document.getElementById('plan');
  const ctx = canvas.getContext('2d'), img = E.state.levels[0].img, dpr = window.devicePixelRatio || 1;
  const t0 = performance.now();
  for (let k = 0; k < frames; k++) {
    E.state.view.tx += (k % 2 ? -3 : 3);
    if (naive) {
      const s = E.state.view;
      ctx.setTransform(dpr * s.scale, 0, 0, dpr * s.scale, dpr * s.tx, dpr * s.ty);
      ctx.drawImage(img, -0.5, -0.5);
      ctx.setTransform(1, 0, 0, 1, 0, 0);
    } else {
      E.repaint();
    }
    ctx.getImageData(0, 0, 1, 1);
  }
  return (performance.now() - t0) / frames;
}"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, nargs=2, default=[10000, 8000], metavar=("W", "H"))
    parser.add_argument("--frames", type=int, default=40)
    args = parser.parse_args()
    w, h = args.size
    with tempfile.TemporaryDirectory() as tmp:
        plan = np.full((h, w), 255, np.uint8)
        plan[::250, :] = 0
        plan[:, ::250] = 0
        cv2.imwrite(str(Path(tmp) / "plan.png"), plan, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        t0 = time.perf_counter()
        server = open_editor(Path(tmp) / "layout.yaml", image_path=Path(tmp) / "plan.png")
        print(f"open_editor on a {w} x {h} plan: {time.perf_counter() - t0:.3f} s (header read, no decode)")
        threading.Thread(target=server.serve_forever, daemon=True).start()
        with sync_playwright() as pw:
            chromium = os.environ.get("MAPCAL_CHROMIUM", "/usr/bin/chromium")
            browser = pw.chromium.launch(executable_path=chromium,
                                         args=ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            t0 = time.perf_counter()
            page.goto(server.url)
            page.wait_for_selector("body[data-ready=true]", timeout=60000)
            print(f"page ready (image fetched, decoded, downsampled): {time.perf_counter() - t0:.2f} s")
            for name, zoom in (("whole plan (fit)", None), ("zoomed in (scale 2)", 2.0)):
                if zoom is not None:
                    page.evaluate("(z) => { const v = window.mapcalEditor.state.view;"
                                  " v.scale = z; v.tx = -4000; v.ty = -3000; }", zoom)
                ours = page.evaluate(FRAME_JS, [args.frames, False])
                naive = page.evaluate(FRAME_JS, [args.frames, True])
                print(f"{name:22s} editor {ours:7.2f} ms/frame   naive full drawImage {naive:7.2f} ms/frame"
                      f"   ratio naive/editor {naive / ours:5.1f}")
            browser.close()
        server.shutdown()
        server.server_close()


if __name__ == "__main__":
    main()
