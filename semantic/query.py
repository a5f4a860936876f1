"""Place queries: "go to D49", "johnny", "from B01 to D50".

Matching is insensitive to case, spacing, Unicode form (NFKC + casefold),
typographic quotes and dashes. A text is compared against each label's id,
name and aliases at three levels, the first level with a match wins:

1. *exact*: the normalised text equals the normalised id, name or alias
   (an id match beats a name/alias match of another label);
2. *compact*: equal after dropping accents and everything but letters and
   digits (``"d 49"``, ``"D-49"``, ``"johnnys cubicle"``, ``"cafe"`` for "Café");
3. *words*: every word of the text starts a word of the name/alias/id
   (``"johnny"`` finds "Johnny's cubicle", ``"frederick cub"`` too).

Several labels at the winning level raise :class:`~mapcal.errors.QueryError`
listing them; no match raises it with the closest suggestions (difflib).
"""

from __future__ import annotations

import difflib
import re
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass

from mapcal.errors import QueryError
from mapcal.ids import fold_text, id_key
from mapcal.semantic.labels import Label

__all__ = ["RouteQuery", "normalise", "parse_route_query", "resolve_label"]

_LEAD = re.compile(
    r"^(?:(?:please|pls|hey|robot|ok|okay)[\s,]+)*"
    r"(?:(?:go|goto|drive|move|head|navigate|travel|walk|run|get|come|route|plan|path|bring|take)"
    r"(?:\s+(?:me|us|it|the\s+robot|yourself))?(?:\s+|$))?"
    r"(?:(?:to|towards|toward|over\s+to)(?:\s+|$))?"
    r"(?:the(?:\s+|$))?"
)
_TRAIL = re.compile(r"(?:[\s,]+(?:please|pls|thanks|thank\s+you|now))*[\s.!?,;:]*$")
_FROM = re.compile(r"^(?:.*?\s)?from\s+")
_TO_SEP = re.compile(r"\s+(?:to|towards|till|until)\s+|\s*(?:-->|->|=>|>)\s*")
_ARROW_SEP = re.compile(r"\s*(?:-->|->|=>|>)\s*")
_FROM_SEP = re.compile(r"\s+from\s+")
_WORD = re.compile(r"[^\W_]+")

#: Words that never identify a place on their own (ignored in word matching).
_FILLER = frozenset({"to", "the", "a", "an", "of", "at", "in", "on", "me", "go", "from", "and", "s"})

#: Longest query text accepted (characters); longer input is not a place name.
MAX_QUERY_CHARS = 500


@dataclass(frozen=True)
class RouteQuery:
    """A parsed route request: go to ``goal``, from ``start`` (``None``: the robot's pose)."""

    start: Label | None
    goal: Label


def normalise(text: str) -> str:
    """Normalise for matching: :func:`mapcal.ids.fold_text` (the one id rule), for query text.

    NFKC, typographic quotes/dashes to ASCII, casefold, single spaces; label ids
    are compared by the same folding (:func:`mapcal.ids.id_key`).
    """
    if not isinstance(text, str):
        raise QueryError(f"query must be text, got {type(text).__name__}")
    return fold_text(text)


def _fold(text: str) -> str:
    """Drop accents (NFKD, no combining marks): "café" -> "cafe"."""
    return "".join(ch for ch in unicodedata.normalize("NFKD", text) if not unicodedata.combining(ch))


def _compact(text: str) -> str:
    return "".join(_WORD.findall(_fold(text)))


def _words(text: str) -> list[str]:
    # "johnny's" -> "johnny", "s" dropped: possessive endings are not words people type
    return [w for w in _WORD.findall(re.sub(r"'s\b", "", _fold(text)))]


def _keys(label: Label) -> tuple[str, list[str]]:
    """(normalised id, normalised name and aliases)."""
    return id_key(label.id), [normalise(label.name), *(normalise(a) for a in label.aliases)]


def _all_keys(label: Label) -> set[str]:
    lid, names = _keys(label)
    return {lid, *names}


def _candidates(text: str, labels: Sequence[Label]) -> list[Label]:
    """Labels matching normalised ``text`` at the first level that has any."""
    if not text:
        return []
    keyed = [(lab, *_keys(lab)) for lab in labels]
    by_id = [lab for lab, lid, _ in keyed if lid == text]
    if by_id:
        return by_id
    exact = [lab for lab, _, names in keyed if text in names]
    if exact:
        return exact
    compact = _compact(text)
    if compact:
        hits = [lab for lab, lid, names in keyed if compact in {_compact(k) for k in (lid, *names)}]
        if hits:
            return hits
    words = [w for w in _words(text) if w not in _FILLER]
    if not words:
        return []
    hits = []
    for lab, lid, names in keyed:
        # whole words of the id, word prefixes of names and aliases: 'D5' is a typo, not D50
        if all(w in _words(lid) for w in words) or any(
                all(any(k.startswith(w) for k in _words(key)) for w in words) for key in names):
            hits.append(lab)
    return hits


def _suggest(text: str, labels: Sequence[Label], n: int = 3) -> list[Label]:
    keys: dict[str, Label] = {}
    for lab in labels:
        lid, names = _keys(lab)
        for k in (lid, *names):
            keys.setdefault(k, lab)
    out: list[Label] = []
    for k in difflib.get_close_matches(text, list(keys), n=2 * n, cutoff=0.5):
        if keys[k] not in out:
            out.append(keys[k])
    return out[:n]


def _as_typed(part: str, text: str) -> str:
    """The span of ``text`` (as the user typed it) that normalised ``part`` came from.

    ``part`` is a piece of ``normalise(text)`` (e.g. the goal of "go to D4": "d4"); its
    words are looked up case-insensitively as whole words of ``text``, the last such
    span wins (the goal comes last in "from d4 to D4"). ``part`` itself when not found.
    """
    words = part.split()
    if not words:
        return part
    pattern = r"(?<!\w)" + r"\s+".join(re.escape(w) for w in words) + r"(?!\w)"
    found = list(re.finditer(pattern, unicodedata.normalize("NFKC", text), re.IGNORECASE))
    return found[-1].group(0) if found else part


def resolve_label(text: str, labels: Sequence[Label], *, shown: str | None = None) -> Label:
    """Find the one label ``text`` names (by id, name or alias).

    Parameters
    ----------
    text : str
        What a person typed: ``"D49"``, ``" d49 "``, ``"Johnny’s cubicle"``, ``"johnny"``.
    labels : sequence of Label
        The known places.
    shown : str, optional
        How messages quote the text (default ``text`` stripped), e.g. the
        part of a query as the user typed it.

    Returns
    -------
    Label

    Raises
    ------
    QueryError
        No label matches (the message suggests the closest ones), or several
        match equally well (the message lists them).

    Examples
    --------
    >>> labs = [Label("D49", "Johnny's cubicle", 1.0, 2.0, None, ("johnny",)),
    ...         Label("D50", "Frederick's cubicle", 3.0, 2.0)]
    >>> resolve_label("JOHNNY", labs).id
    'D49'
    >>> resolve_label("cubicle", labs)
    Traceback (most recent call last):
    ...
    mapcal.errors.QueryError: 'cubicle' is ambiguous: it matches D49 (Johnny's cubicle),
    D50 (Frederick's cubicle); use the id
    """
    norm = normalise(text)
    if len(norm) > MAX_QUERY_CHARS:
        raise QueryError(f"place name is {len(norm)} characters long; the limit is {MAX_QUERY_CHARS}")
    if not norm:
        raise QueryError("empty place name; give a label id, name or alias (e.g. 'D49')")
    hits = _candidates(norm, labels)
    if len(hits) == 1:
        return hits[0]
    shown = text.strip() if shown is None else shown
    if hits:
        listed = ", ".join(lab.describe() for lab in hits[:8])
        more = f" and {len(hits) - 8} more" if len(hits) > 8 else ""
        raise QueryError(f"{shown!r} is ambiguous: it matches {listed}{more}; use the id")
    if not labels:
        raise QueryError(f"no label matches {shown!r}: the labels file has no labels")
    close = _suggest(norm, labels)
    if close:
        hint = "did you mean " + " or ".join(lab.describe() for lab in close) + "?"
    else:
        known = ", ".join(lab.id for lab in labels[:10])
        hint = f"known labels: {known}{' ...' if len(labels) > 10 else ''}"
    raise QueryError(f"no label matches {shown!r}; {hint}")


def _strip_phrase(text: str) -> str:
    text = _TRAIL.sub("", text)
    stripped = _LEAD.sub("", text, count=1)
    return stripped.strip()


def _splits(text: str, sep: re.Pattern[str]) -> list[tuple[str, str]]:
    """Every way to cut ``text`` at one match of ``sep``: (before, after)."""
    return [(text[: m.start()], text[m.end():]) for m in sep.finditer(text)
            if text[: m.start()].strip() and text[m.end():].strip()]


def _interpretations(norm: str) -> list[tuple[str | None, str]]:
    """Candidate (start text, goal text) readings of a normalised query, best first.

    "from A to B" (every "to"/arrow after the first "from", so names may contain
    "to"), "A -> B", "B from A", then the whole text as a goal.
    """
    out: list[tuple[str, str]] = []
    body = _TRAIL.sub("", norm)
    m = _FROM.match(body)
    if m:
        out += _splits(body[m.end():], _TO_SEP)
    lead_stripped = _LEAD.sub("", body, count=1)
    out += _splits(lead_stripped, _ARROW_SEP)
    out += [(a, b) for b, a in _splits(body, _FROM_SEP)]
    cleaned: list[tuple[str | None, str]] = [(_strip_phrase(a), _strip_phrase(b)) for a, b in out]
    return [*cleaned, (None, _strip_phrase(norm))]


def parse_route_query(text: str, labels: Sequence[Label]) -> RouteQuery:
    """Parse a route request into start and goal labels.

    Understands a bare place (``"D49"``, ``"johnny"``), polite and imperative
    forms (``"go to D49"``, ``"take me to Johnny's cubicle, please"``), and a
    start and goal (``"from B01 to D50"``, ``"route B01 -> D50"``,
    ``"go to D50 from B01"``). A text that names one label exactly is always
    that label, even if it contains "to" or "from".

    Parameters
    ----------
    text : str
        The request.
    labels : sequence of Label
        The known places.

    Returns
    -------
    RouteQuery
        ``start`` is ``None`` when the request names only a goal.

    Raises
    ------
    QueryError
        Empty request, unknown or ambiguous place (with suggestions or the
        candidates), or start and goal are the same label.
    """
    norm = normalise(text)
    if not norm:
        raise QueryError("empty query; say where to go, e.g. 'go to D49' or 'from B01 to D50'")
    if len(norm) > MAX_QUERY_CHARS:
        raise QueryError(f"query is {len(norm)} characters long; the limit is {MAX_QUERY_CHARS}")
    whole = _TRAIL.sub("", norm)
    exact = [lab for lab in labels if whole in _all_keys(lab)]
    if len(exact) == 1:
        return RouteQuery(None, exact[0])
    errors: list[QueryError] = []
    no_goal = QueryError(f"{text.strip()!r} names a start but no goal; say e.g. 'from B01 to D50'")
    says_from = "from" in _words(whole)
    same_place: QueryError | None = None
    for start_text, goal_text in _interpretations(norm):
        if start_text is not None and not goal_text:
            errors.append(no_goal)
            continue
        try:
            goal = resolve_label(goal_text, labels, shown=_as_typed(goal_text, text))
            start = None if start_text is None else \
                resolve_label(start_text, labels, shown=_as_typed(start_text, text))
        except QueryError as exc:
            errors.append(exc)
            continue
        if start is not None and start.id == goal.id:
            same_place = same_place or QueryError(
                f"{text.strip()!r}: start and goal are both {goal.describe()}; name two "
                "different places")
            errors.append(same_place)
            continue
        if start is None and same_place is not None and goal_text not in _all_keys(goal):
            raise same_place   # "B01 -> B01": the whole text matches only word by word
        if start is None and says_from and not any("from" in _words(k) for k in _all_keys(goal)):
            errors.append(no_goal)     # "from B01" alone: a start, not a goal
            continue
        return RouteQuery(start, goal)
    raise errors[0]
