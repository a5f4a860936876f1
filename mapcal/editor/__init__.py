"""``mapcal edit``: a local web page to place landmarks and labels on a floor plan.

The editor is a small HTTP server from the standard library (``http.server``)
bound to 127.0.0.1, guarded by a random token, serving one page (plain
HTML/CSS/JS shipped in :mod:`mapcal.editor` as package data) and a JSON API
(docs/formats.md, "Layout editor"):

- :mod:`mapcal.editor.document` — the layout being edited: read, validate
  with :func:`mapcal.layout.parse_layout_mapping`, write atomically;
- :mod:`mapcal.editor.calibration_view` — a calibration's per-landmark
  residuals and per-label uncertainty, in plan pixels;
- :mod:`mapcal.editor.app` — the request router (token, paths, limits), pure;
- :mod:`mapcal.editor.server` — the HTTP adapter and :func:`run_editor`.
"""

from mapcal.editor.server import run_editor

__all__ = ["run_editor"]
