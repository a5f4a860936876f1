"""Progress of long work on stderr, for terminals only.

Library functions that take a while (route planning, simulation, calibration,
exports) accept an optional ``progress`` callable, :data:`ProgressFn`,
``progress(stage, fraction)`` with fraction in 0..1 (or None when unknown),
and call it through :func:`report` (which ignores ``None``). They never print.

The CLI decides where it goes: :func:`cli_progress` gives a
:class:`TerminalProgress` when stderr is a terminal and the command's output is
not ``--json``, else None, so pipes, logs and JSON consumers never see it::

    from mapcal.progress import cli_progress

    with cli_progress(json_output=args.json) as progress:
        result = plan_route(..., progress=progress)

:class:`TerminalProgress` stays silent for the first ``delay`` seconds (short
work shows nothing), then redraws one line (``\\r``) at most every
``interval`` seconds, and erases it when closed.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

__all__ = ["ProgressFn", "TerminalProgress", "cli_progress", "report"]

#: ``progress(stage, fraction)``: stage is a short word ("costmap", "plan", "simulate"),
#: fraction the share done (0..1) or None when unknown.
ProgressFn = Callable[[str, float | None], None]


def report(progress: ProgressFn | None, stage: str, fraction: float | None = None) -> None:
    """Call ``progress(stage, fraction)`` unless ``progress`` is None.

    Parameters
    ----------
    progress : callable or None
    stage : str
        What is being done.
    fraction : float, optional
        Share done, 0..1 (clipped), or None when unknown.
    """
    if progress is not None:
        progress(stage, None if fraction is None else min(1.0, max(0.0, float(fraction))))


class TerminalProgress:
    """A one-line progress display on a terminal stream.

    Parameters
    ----------
    stream : text stream
        Where to draw (a terminal; the caller checks, see :func:`cli_progress`).
    label : str
        Prefix of the line, e.g. the command name.
    delay : float
        Seconds before anything is drawn (default 2.0: quick work stays silent).
    interval : float
        Smallest time between redraws, s.
    clock : callable
        Monotonic time source in seconds (tests pass a fake one).
    """

    def __init__(self, stream: TextIO, label: str = "mapcal", *, delay: float = 2.0,
                 interval: float = 0.2, clock: Callable[[], float] = time.monotonic) -> None:
        self.stream = stream
        self.label = label
        self.delay = delay
        self.interval = interval
        self.clock = clock
        self.started = clock()
        self.last_draw = -float("inf")
        self.width = 0

    def __call__(self, stage: str, fraction: float | None = None) -> None:
        """Record progress; draws when past the delay and the redraw interval."""
        now = self.clock()
        if now - self.started < self.delay or now - self.last_draw < self.interval:
            return
        self.last_draw = now
        done = "" if fraction is None else f" {100.0 * fraction:5.1f} %"
        text = f"{self.label}: {stage}{done} ({now - self.started:.0f} s)"
        pad = " " * max(0, self.width - len(text))
        self.stream.write("\r" + text + pad)
        self.stream.flush()
        self.width = len(text)

    def close(self) -> None:
        """Erase the line (if one was drawn)."""
        if self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.width = 0


@contextmanager
def cli_progress(json_output: bool = False, label: str = "mapcal", *,
                 stream: TextIO | None = None, delay: float = 2.0) -> Iterator[TerminalProgress | None]:
    """The progress callback a command should pass to the library: terminal only, never with JSON.

    Parameters
    ----------
    json_output : bool
        The command prints ``--json``: no progress at all.
    label : str
        Line prefix.
    stream : text stream, optional
        Default ``sys.stderr``; progress is shown only when ``stream.isatty()``.
    delay : float
        Seconds of silence before the first draw.

    Yields
    ------
    TerminalProgress or None
        None when progress must not be shown.
    """
    out = sys.stderr if stream is None else stream
    is_tty = getattr(out, "isatty", None)
    if json_output or not (callable(is_tty) and is_tty()):
        yield None
        return
    bar = TerminalProgress(out, label, delay=delay)
    try:
        yield bar
    finally:
        bar.close()
