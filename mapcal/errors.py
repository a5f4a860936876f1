"""The ``MapcalError`` family.

Every error a user can cause (bad file, bad field, impossible request) is a
subclass of :class:`MapcalError`. The command line catches this family once,
prints ``error: <message>`` and exits with status 2; any other exception is a
bug and exits with status 1.

Messages name the input (file, field, option), the offending value and what
would fix it, e.g. ``map.yaml: field 'resolution' must be a finite number > 0,
got -0.05``.
"""

import reprlib
from typing import Any


class MapcalError(Exception):
    """Base class of every error mapcal reports to the user.

    ``json_object`` is the object a ``--json`` command prints for this failure
    when the job that raised it built one (``mapcal route``: the route object
    with what the request had resolved before it failed); None otherwise.
    """

    json_object: dict[str, Any] | None = None


class InputError(MapcalError):
    """An input file, field or option value is missing, malformed or out of range."""


class LayoutFieldError(InputError):
    """A field of a floor-plan layout is invalid.

    ``field`` names it as a path into the layout mapping (``"landmarks[1].id"``,
    ``"labels[0].pixel"``, ``"free_thresh"``) so that an editor can show the
    message next to the field it concerns.
    """

    def __init__(self, message: str, field: str) -> None:
        super().__init__(message)
        self.field = field

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        return (type(self), (str(self), self.field))


class SizeLimitError(InputError):
    """An input is larger than the configured limit (decompression-bomb guard)."""


class ParamsError(InputError):
    """A parameter file or parameter value is invalid (unknown key, bad value)."""


class OutputError(MapcalError):
    """An output location cannot be used (exists and is not empty, not writable)."""


class CalibrationError(MapcalError):
    """Calibration cannot be computed from the given key points."""


class AssociationError(CalibrationError):
    """VLP observations and SLAM poses could not be paired by time."""


class DegenerateGeometryError(CalibrationError):
    """Key points are coincident, collinear or do not span an axis for the chosen model."""


class PlanningError(MapcalError):
    """A route cannot be planned (start/goal invalid, goal unreachable)."""


class StartOutsideMap(PlanningError):
    """The start lies outside the map (Nav2's StartOutsideMapBounds)."""


class GoalOutsideMap(PlanningError):
    """The goal lies outside the map (Nav2's GoalOutsideMapBounds)."""


class PoseOccupied(PlanningError):
    """The start or goal is in an obstacle with no passable cell within the tolerance."""


class QueryError(MapcalError):
    """A place query names no label, or several labels equally well."""


class DependencyError(MapcalError):
    """An optional dependency (e.g. OMPL) needed for the request is not installed."""


class BagError(InputError):
    """A robot recording (ROS 1 / ROS 2 bag) cannot be read or lacks what was asked of it."""


#: Longest value repr put into a message, in characters.
MAX_REPR = 80


def short_repr(value: object, limit: int = MAX_REPR) -> str:
    """``repr(value)`` capped at ``limit`` characters, for error messages.

    Never formats more than it shows: strings and bytes are cut before
    ``repr`` and containers are summarised by type and length, so a huge (or
    alias-expanded) value costs nothing to describe.

    >>> short_repr("x" * 100_000, limit=20)
    "'xxxxxxxxxxxxxxxxxxxx...' (100000 characters)"
    >>> short_repr([1, 2])
    '[1, 2]'
    """
    if isinstance(value, str):
        if len(value) <= limit:
            return repr(value)
        return f"{value[:limit]!r}"[:-1] + f"...' ({len(value)} characters)"
    if isinstance(value, (bytes, bytearray)):
        if len(value) <= limit:
            return repr(value)
        return f"{bytes(value[:limit])!r}"[:-1] + f"...' ({len(value)} bytes)"
    if isinstance(value, (list, tuple, dict, set, frozenset)):
        r = reprlib.Repr()  # bounded: at most 3 levels and 8 items per level are formatted
        r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 3, 8, 8, 8, 8
        r.maxstring, r.maxother, r.maxlong = 30, 30, 40
        text = r.repr(value)
        return text if len(text) <= limit else text[:limit] + "..."
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 4 * limit:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."

