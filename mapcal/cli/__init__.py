"""The ``mapcal`` command: argument parsing, exit codes and printing.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a
``run(args) -> int`` function. :func:`main` is the only place that turns a
:class:`~mapcal.errors.MapcalError` into ``error: ...`` and exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import json
import re
import signal
import sys
from collections.abc import Sequence
from types import FrameType, ModuleType
from typing import NoReturn

from mapcal import __version__
from mapcal.errors import MapcalError

#: Sub-command modules, in the order ``mapcal --help`` lists them.
COMMANDS = ("demo", "calibrate", "route", "navigate", "export", "edit", "vlp", "bag_info", "bag_export",
            "synth", "info", "formats")


_NEGATIVE_VALUE = re.compile(r"^-\d|^-\.\d")
_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
#: Options whose value is X,Y[,YAW]: a lone number followed by another is a mistyped pair.
POSE_OPTIONS = ("--from", "--to")


def check_split_coordinates(argv: Sequence[str]) -> str | None:
    """A message for ``--from -1.5 2.0`` (a pose split by a space), else None.

    argparse would take ``-1.5`` as the pose and ``2.0`` as the QUERY; the
    coordinates of a pose are joined by commas.
    """
    args = list(argv)
    for i, tok in enumerate(args):
        name, eq, value = tok.partition("=")
        if name not in POSE_OPTIONS:
            continue
        if eq:
            nxt = args[i + 1] if i + 1 < len(args) else ""
        else:
            value = args[i + 1] if i + 1 < len(args) else ""
            nxt = args[i + 2] if i + 2 < len(args) else ""
        both = _NUMBER.match(value) and _NUMBER.match(nxt)
        plain_ids = value.isdigit() and nxt.isdigit()  # --from 101 102: label 101, query "102"
        if both and not plain_ids:
            return (f"{name} {value} {nxt}: coordinates are one argument joined by commas; "
                    f"did you mean {name} {value},{nxt}?")
    return None


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one ``error: ...`` line and exit status 2.

    Sub-command parsers inherit the class, so ``mapcal route --planner x``
    reports like every other bad input.
    """

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {self.prog}: {message} (see '{self.prog} --help')\n")


def _quiet_opencv() -> None:
    """Keep OpenCV's own log lines (e.g. on a truncated image) off stderr; mapcal reports instead."""
    try:
        import cv2

        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    except (ImportError, AttributeError):  # pragma: no cover - other OpenCV builds
        pass


def join_negative_values(argv: Sequence[str]) -> list[str]:
    """Attach values that start with a minus sign to the option before them.

    argparse takes ``--from -1.5,2.0`` for two options; joining gives
    ``--from=-1.5,2.0``, which it parses as intended. Only long options
    without an ``=`` are joined, and only when the next token looks like a
    negative number (``-1``, ``-1.5,2``, ``-.5``).
    """
    out: list[str] = []
    i = 0
    args = list(argv)
    while i < len(args):
        tok = args[i]
        if (
            tok.startswith("--")
            and "=" not in tok
            and tok != "--"
            and i + 1 < len(args)
            and _NEGATIVE_VALUE.match(args[i + 1])
        ):
            out.append(f"{tok}={args[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def command_module(name: str) -> str | None:
    """The module in :data:`COMMANDS` implementing the sub-command ``name`` (``bag-info`` -> ``bag_info``)."""
    module = name.replace("-", "_")
    return module if module in COMMANDS else None


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Build the top-level parser with every available sub-command, or only the module ``only``.

    Importing a sub-command's module pulls in its libraries (SciPy, OMPL, ...); when the
    command line names its command, :func:`main` registers just that one, so that e.g.
    ``mapcal edit`` starts without importing the planners.
    """
    parser = OneLineErrorParser(
        prog="mapcal",
        description=(
            "Calibrate a floor plan against a SLAM occupancy map with VLP landmarks, "
            "route to named places and export maps for ROS / Nav2."
        ),
    )
    parser.add_argument("--version", action="version", version=f"mapcal {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in command_modules(only):
        module.register(sub)
    return parser


def command_modules(only: str | None = None) -> list[ModuleType]:
    """The modules of :data:`COMMANDS` (or just the module ``only``), imported, in order.

    A command module that is absent or fails to import raises, naming the module
    and the cause: a broken install must not lose a command silently.

    Raises
    ------
    RuntimeError
        A command module is missing from the install or cannot be imported.
    """
    modules = []
    for name in COMMANDS if only is None else (only,):
        qualified = f"mapcal.cli.{name}"
        try:
            modules.append(importlib.import_module(qualified))
        except ImportError as exc:
            raise RuntimeError(f"mapcal is installed incompletely: the '{name.replace('_', '-')}' "
                               f"command module {qualified} cannot be imported ({exc}); "
                               "reinstall mapcal") from exc
    return modules


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` (temporary outputs) runs."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


def _on_sigterm() -> None:
    """Turn SIGTERM into :class:`Terminated` (main thread only; elsewhere leave it alone)."""
    with contextlib.suppress(ValueError, OSError):  # not the main thread: leave it alone
        signal.signal(signal.SIGTERM, _raise_terminated)


def _one_line(exc: MapcalError) -> str:
    """The message on one line, capped (a message never echoes a 100 kB value in full)."""
    message = " ".join(str(exc).split()) or type(exc).__name__
    return message if len(message) <= 2000 else message[:2000] + " ..."


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``mapcal`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit status.

    0 success, 2 a :class:`MapcalError` (one ``error:`` line), 130 Ctrl-C,
    143 SIGTERM (both clean up their temporary outputs first), 1 a bug.
    """
    _on_sigterm()
    try:
        args_in = sys.argv[1:] if argv is None else list(argv)
        named = command_module(args_in[0]) if args_in and not args_in[0].startswith("-") else None
        parser = build_parser(named)
        split = check_split_coordinates(args_in)
        if split is not None:
            parser.error(split)
        args = parser.parse_args(join_negative_values(args_in))
        _quiet_opencv()   # after parsing: `--help` and usage errors need no OpenCV
        return _run(args)
    except Terminated:
        print("error: terminated (SIGTERM); no output was written", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("error: interrupted; no output was written", file=sys.stderr)
        return 130


def _run(args: argparse.Namespace) -> int:
    import warnings

    import numpy as np

    try:
        # numpy's floating-point warnings never reach stderr: overflow and invalid values are
        # checked where they matter and reported as errors
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return int(args.func(args) or 0)
    except MapcalError as exc:
        if getattr(args, "command", None) == "route" and getattr(args, "json", False):
            # DESIGN 5: --json prints its object on failure too
            # failures before planning (an unknown label, a bad pose) carry no route: the same
            # keys, empty, so a script can read d["planner"] or d["waypoints"] either way
            # (the route job fills in what it had resolved: mapcal.jobs.routing.ResolvedRequest)
            obj = dict(exc.json_object
                       or {"start": None, "goal": None, "planner": getattr(args, "planner", None),
                           "length_m": None, "cost": None, "plan_ms": None, "waypoints": [],
                           **({"simulation": None} if getattr(args, "simulate", False) else {})})
            obj.setdefault("reason", _one_line(exc))
            obj["reachable"] = False
            print(json.dumps(obj))
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OverflowError as exc:
        print(f"error: a number is too large to compute with ({exc}); check the inputs for "
              "values far outside a map's range", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
