"""The editor's request handling, apart from the HTTP plumbing: token, routes, limits.

:meth:`EditorApp.handle` maps (method, target, headers, body) to a
:class:`Response`. Routes are a fixed table: no part of a request path ever
becomes a file-system path; the only files read are the page's own assets
(package data), the plan image and the layout.

Order of checks: the token (403), the path (404), the method (405), then for
``PUT /api/layout`` the content type (415), the body length (411 / 413) and
the JSON (400), and last the layout's validation (400 with ``error`` and
``field``).
"""

from __future__ import annotations

import hmac
import html
import json
import secrets
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any
from urllib.parse import parse_qs, urlsplit

from mapcal.editor.document import BROWSER_IMAGE_TYPES, LayoutDocument
from mapcal.errors import InputError, LayoutFieldError, MapcalError

#: Largest PUT body accepted, bytes (1 MiB; a layout with thousands of marks is ~100 kB).
MAX_BODY_BYTES = 1 << 20

#: Bodies refused (too big, wrong type) are still read and dropped up to this size, so that the
#: client sees the answer rather than a reset connection; larger ones are cut off.
DRAIN_LIMIT_BYTES = 16 << 20

#: Header that may carry the token instead of ``?token=``.
TOKEN_HEADER = "X-Mapcal-Token"

#: Content-Security-Policy of every response: only this server's own scripts, styles and images.
CONTENT_SECURITY_POLICY = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self'; "
                           "connect-src 'self'; font-src 'self'; object-src 'none'; base-uri 'none'; "
                           "form-action 'none'; frame-ancestors 'none'")

SECURITY_HEADERS = {
    "Content-Security-Policy": CONTENT_SECURITY_POLICY,
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",
    "Cross-Origin-Resource-Policy": "same-origin",
    "Cache-Control": "no-store",
}

#: Page assets: request path -> (package resource, content type).
STATIC_FILES = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/editor.js": ("editor.js", "text/javascript; charset=utf-8"),
    "/editor.css": ("editor.css", "text/css; charset=utf-8"),
    "/favicon.svg": ("favicon.svg", "image/svg+xml"),
}

#: Where the page's HTML takes the token (in its script, style and image URLs).
TOKEN_PLACEHOLDER = "__MAPCAL_TOKEN__"
#: Where it takes the layout's file name.
FILE_PLACEHOLDER = "__MAPCAL_FILE__"


def new_token() -> str:
    """A random URL-safe token of 192 bits (``secrets.token_urlsafe(24)``)."""
    return secrets.token_urlsafe(24)


@dataclass(frozen=True)
class Response:
    """An HTTP response: status, body and headers (the security headers are added by the server)."""

    status: int
    body: bytes = b""
    content_type: str = "application/json"
    headers: Mapping[str, str] = field(default_factory=dict)
    close: bool = False


def json_response(status: int, obj: Any, *, close: bool = False) -> Response:
    """A JSON response (UTF-8, no NaN)."""
    return Response(status, json.dumps(obj, allow_nan=False).encode("utf-8"), close=close)


def error_response(status: int, message: str, field_path: str | None = None, *,
                   close: bool = False) -> Response:
    """``{"error": message}`` (plus ``"field"`` when known) with ``status``."""
    obj: dict[str, Any] = {"error": message}
    if field_path is not None:
        obj["field"] = field_path
    return json_response(status, obj, close=close)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"key {key!r} appears twice")
        out[key] = value
    return out


def parse_json_body(body: bytes) -> Any:
    """Parse a request body as strict JSON (UTF-8, no NaN/Infinity, no repeated keys).

    Raises
    ------
    InputError
        With what is wrong, for a 400 response.
    """
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"request body is not UTF-8 (byte {exc.start})") from exc
    try:
        return json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise InputError(f"request body is not JSON: {exc.msg} at line {exc.lineno} "
                         f"column {exc.colno}") from exc
    except (ValueError, RecursionError) as exc:
        raise InputError(f"request body is not acceptable JSON: {exc}") from exc


class EditorApp:
    """Routes and checks of one editor session.

    Parameters
    ----------
    document : LayoutDocument
        The layout being edited.
    calibration : dict or None
        :func:`mapcal.editor.calibration_view.load_calibration_view` output, or None.
    token : str, optional
        The session token (default: :func:`new_token`).
    """

    def __init__(self, document: LayoutDocument, calibration: dict[str, Any] | None = None,
                 token: str | None = None) -> None:
        self.document = document
        self.calibration = calibration
        self.token = token or new_token()
        self._converted_image: bytes | None = None

    def authorised(self, target: str, headers: Mapping[str, str]) -> bool:
        """True when ``?token=`` or the ``X-Mapcal-Token`` header carries the session token."""
        want = self.token.encode("utf-8")
        given = [v for k, v in headers.items() if k.lower() == TOKEN_HEADER.lower()]
        given += parse_qs(urlsplit(target).query, keep_blank_values=True).get("token", [])
        ok = False
        for value in given:  # compare every candidate: the time does not depend on which matched
            ok |= hmac.compare_digest(value.encode("utf-8", "surrogateescape"), want)
        return ok

    def handle(self, method: str, target: str, headers: Mapping[str, str],
               read_body: Callable[[int], bytes]) -> Response:
        """Answer one request.

        Parameters
        ----------
        method : str
            ``GET``, ``HEAD``, ``PUT``, ...
        target : str
            The request target (path and query) as sent.
        headers : mapping
            Request headers (names compared ignoring case).
        read_body : callable
            ``read_body(n)`` returns the request's ``n`` body bytes; called only
            once the length has been checked.
        """
        if not self.authorised(target, headers):
            return error_response(403, "missing or wrong token; open the URL that 'mapcal edit' printed")
        path = urlsplit(target).path
        if path in STATIC_FILES:
            return self._only(method, ("GET", "HEAD")) or self._static(path)
        if path == "/api/image":
            return self._only(method, ("GET", "HEAD")) or self._image()
        if path == "/api/calibration":
            return self._only(method, ("GET", "HEAD")) or json_response(200, self.calibration)
        if path == "/api/layout":
            if method in ("GET", "HEAD"):
                return self._read_layout()
            return self._only(method, ("GET", "HEAD", "PUT")) or self._put_layout(headers, read_body)
        return error_response(404, f"no such page: {path}")

    @staticmethod
    def _only(method: str, allowed: tuple[str, ...]) -> Response | None:
        if method in allowed:
            return None
        return Response(405, json.dumps({"error": f"method {method} not allowed"}).encode(),
                        headers={"Allow": ", ".join(allowed)})

    def _static(self, path: str) -> Response:
        name, ctype = STATIC_FILES[path]
        data = resources.files("mapcal.editor").joinpath("static", name).read_bytes()
        if name.endswith(".html"):
            data = data.replace(TOKEN_PLACEHOLDER.encode(), self.token.encode())
            data = data.replace(FILE_PLACEHOLDER.encode(), html.escape(self.document.path.name).encode())
        return Response(200, data, ctype)

    def _load_image(self) -> tuple[bytes, str]:
        """The plan as (bytes, content type): browser formats as stored, others converted to PNG once."""
        path = self.document.image.path
        ctype = BROWSER_IMAGE_TYPES.get(path.suffix.lower())
        if ctype is not None:
            return path.read_bytes(), ctype
        if self._converted_image is None:
            import cv2

            from mapcal.imageio import read_gray_image
            gray, alpha = read_gray_image(path, what="layout image")
            px = gray if alpha is None else cv2.merge([gray, gray, gray, alpha])
            ok, buf = cv2.imencode(".png", px)
            if not ok:  # pragma: no cover - OpenCV refuses only on an empty image
                raise InputError(f"{path}: cannot convert the plan to PNG for the browser")
            self._converted_image = buf.tobytes()
        return self._converted_image, "image/png"

    def _image(self) -> Response:
        try:
            data, ctype = self._load_image()
        except OSError as exc:
            return error_response(500, f"{self.document.image.path}: cannot read the plan ({exc.strerror})")
        except MapcalError as exc:
            return error_response(500, str(exc))
        return Response(200, data, ctype)

    def _read_layout(self) -> Response:
        try:
            return json_response(200, self.document.read())
        except LayoutFieldError as exc:
            return error_response(409, f"the layout on disk is no longer valid: {exc}", exc.field)
        except MapcalError as exc:
            return error_response(409, f"the layout on disk cannot be read: {exc}")

    @staticmethod
    def _drain(lower: Mapping[str, str], read_body: Callable[[int], bytes]) -> None:
        """Read and drop a refused body of known, bounded length."""
        try:
            left = int(lower.get("content-length", "0"))
        except ValueError:
            return
        if left > DRAIN_LIMIT_BYTES:
            return
        while left > 0:
            chunk = read_body(min(left, 1 << 16))
            if not chunk:
                return
            left -= len(chunk)

    def _put_layout(self, headers: Mapping[str, str], read_body: Callable[[int], bytes]) -> Response:
        lower = {k.lower(): v for k, v in headers.items()}
        if "chunked" in lower.get("transfer-encoding", "").lower():
            return error_response(411, "send the layout with a Content-Length, not chunked", close=True)
        ctype = lower.get("content-type", "").split(";", 1)[0].strip().lower()
        if ctype != "application/json":
            self._drain(lower, read_body)
            return error_response(415, f"PUT /api/layout takes Content-Type application/json, got "
                                       f"{ctype or 'none'}", close=True)
        try:
            length = int(lower.get("content-length", ""))
        except ValueError:
            return error_response(411, "PUT /api/layout needs a Content-Length", close=True)
        if length < 0:
            return error_response(400, "negative Content-Length", close=True)
        if length > MAX_BODY_BYTES:
            self._drain(lower, read_body)
            return error_response(413, f"layout is {length} bytes, above the {MAX_BODY_BYTES}-byte limit",
                                  close=True)
        try:
            data = parse_json_body(read_body(length))
            saved = self.document.save(data)
        except LayoutFieldError as exc:
            return error_response(400, str(exc), exc.field)
        except InputError as exc:
            return error_response(400, str(exc))
        except MapcalError as exc:  # OutputError: the folder stopped being writable
            return error_response(500, str(exc))
        return json_response(200, saved)
