"""The one rule for landmark and label ids: their text form, and when two ids are the same id.

Every reader of ids (the layout's landmarks and labels, ``labels.yaml``, the VLP
streams) and every query goes through this module, so an id that one of them
accepts is never refused, or matched differently, by another.

- :func:`id_text` is the form an id is stored and written in: the YAML
  integer ``1``, the float ``1.0`` and the text ``" 1 "`` all give ``"1"``;
  other text keeps its spelling ("D49"), stripped of surrounding spaces.
- :func:`id_key` is what ids are compared by: the text folded by
  :func:`fold_text` (Unicode NFKC, typographic quotes and dashes to ASCII,
  zero-width characters dropped, control characters to spaces, case folded,
  runs of spaces to one). ``"D49"`` and ``"d49"`` are the same id; so are
  ``"Lab 2"`` and ``"lab  2"``.
- An id whose key is empty (blank, or only control or zero-width
  characters) is refused, and so are two ids of one file with the same key.

Queries fold their text with the same :func:`fold_text`, which is why an id
equal to another ignoring case could never be asked for on its own.
"""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Iterable
from numbers import Integral, Real

from mapcal.errors import InputError

__all__ = ["duplicate_ids", "fold_text", "id_key", "id_text"]

#: Typographic characters people paste from documents, mapped to ASCII (or dropped).
_TRANSLATE = str.maketrans(
    {
        "\u2018": "'", "\u2019": "'", "\u201a": "'", "\u201b": "'", "\u2032": "'", "\u02bc": "'",
        "\u00b4": "'", "`": "'", "\u201c": '"', "\u201d": '"', "\u201e": '"', "\u2033": '"',
        "\u2010": "-", "\u2011": "-", "\u2012": "-", "\u2013": "-", "\u2014": "-", "\u2212": "-",
        "\u2192": "->", "\u27f6": "->", "\u21d2": "->", "\u00a0": " ", "\u200b": "",
        "\u200c": "", "\u200d": "", "\ufeff": "",
    }
)


def fold_text(text: str) -> str:
    r"""Fold text for comparison: NFKC, typographic quotes/dashes to ASCII, casefold, single spaces.

    Control characters (Unicode category C: ``\x00``, format and unassigned
    characters) become spaces, zero-width characters vanish, and leading,
    trailing and repeated whitespace collapses.

    Examples
    --------
    >>> fold_text("  Johnny\u2019s   CUBICLE ")
    "johnny's cubicle"
    >>> fold_text("\u200b\x00")
    ''
    """
    out = unicodedata.normalize("NFKC", text).translate(_TRANSLATE)
    out = "".join(ch if unicodedata.category(ch)[0] != "C" else " " for ch in out)
    return " ".join(out.casefold().split())


def id_key(text: str) -> str:
    """The key two ids are compared by: equal keys are the same id (:func:`fold_text`).

    Examples
    --------
    >>> id_key("D49") == id_key("d49")
    True
    """
    return fold_text(text)


def id_text(value: object, where: str = "id") -> str:
    r"""The stored text form of a landmark or label id.

    Parameters
    ----------
    value : int, float or str
        As read from YAML or CSV. Whole numbers (``1``, ``1.0``, ``"1.0"``)
        give their integer text; other text is kept as written, stripped.
    where : str
        Where the value was read, for the message ("layout.yaml: labels[2].id").

    Returns
    -------
    str

    Raises
    ------
    InputError
        Booleans, None, containers, non-finite or fractional numbers, and text
        that is empty once folded (blank, or only control / zero-width characters).

    Examples
    --------
    >>> id_text(1), id_text(" 1.0 "), id_text("D49")
    ('1', '1', 'D49')
    >>> id_text("\u200b", "labels[0].id")
    Traceback (most recent call last):
    ...
    mapcal.errors.InputError: labels[0].id: id '\u200b' is empty once spaces and invisible
    characters are removed; give the LED or label id
    """
    if isinstance(value, bool) or value is None:
        raise InputError(f"{where}: must be an integer or text, got {value!r}")
    if isinstance(value, Integral):
        return str(int(value))
    if isinstance(value, Real):
        number = float(value)
        if not math.isfinite(number) or number != int(number):
            raise InputError(f"{where}: numeric id must be a whole number, got {value!r}")
        return str(int(number))
    if not isinstance(value, str):
        raise InputError(f"{where}: must be an integer or text, got a {type(value).__name__}")
    text = value.strip()
    if not id_key(text):
        shown = f"id {value!r} is empty once spaces and invisible characters are removed" if value \
            else "id is empty"
        raise InputError(f"{where}: {shown}; give the LED or label id")
    try:
        num = float(text)
    except ValueError:
        return text
    if math.isfinite(num) and num == int(num) and text.lstrip("+-").replace(".", "", 1).isdigit():
        return str(int(num))
    return text


def duplicate_ids(ids: Iterable[str]) -> tuple[int, int] | None:
    """The first pair (earlier index, later index) of ids with the same :func:`id_key`, or None.

    Examples
    --------
    >>> duplicate_ids(["D49", "D50", "d49"])
    (0, 2)
    >>> duplicate_ids(["1", "2"]) is None
    True
    """
    seen: dict[str, int] = {}
    for k, text in enumerate(ids):
        key = id_key(text)
        if key in seen:
            return seen[key], k
        seen[key] = k
    return None
