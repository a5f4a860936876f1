"""Place queries: every form, ambiguity, suggestions, unicode and whitespace oddities."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import QueryError
from mapcal.semantic.labels import Label
from mapcal.semantic.query import RouteQuery, normalise, parse_route_query, resolve_label

LABELS = [
    Label("D49", "Johnny's cubicle", 1.0, 2.0, None, ("johnny",)),
    Label("D50", "Frederick's cubicle", 3.0, 2.0, 0.0, ("fred",)),
    Label("B01", "Test bench", 0.0, 0.0),
    Label("K1", "Kitchen to the left", 5.0, 5.0),       # a name containing "to"
    Label("L2", "Lab", 6.0, 1.0, None, ("d49x",)),
]
BY_ID = {lab.id: lab for lab in LABELS}


@pytest.mark.parametrize(
    ("text", "start", "goal"),
    [
        ("go to D49", None, "D49"),
        ("D49", None, "D49"),
        ("d49", None, "D49"),
        ("take me to Johnny's cubicle", None, "D49"),
        ("johnny", None, "D49"),
        ("from B01 to D50", "B01", "D50"),
        ("route B01 -> D50", "B01", "D50"),
        ("B01->D50", "B01", "D50"),
        ("route from b01 -> d50", "B01", "D50"),
        ("go to D50 from B01", "B01", "D50"),
        ("Please take me to Johnny's cubicle, please.", None, "D49"),
        ("navigate to the test bench!", None, "B01"),
        ("Go To   FRED", None, "D50"),
        ("Kitchen to the left", None, "K1"),           # whole text names a label: not a route
        ("from kitchen to the left to lab", "K1", "L2"),
        ("frederick", None, "D50"),                    # word prefix of the name
        ("johnnys cubicle", None, "D49"),              # compact form
        ("D-49", None, "D49"),
        ("d 49", None, "D49"),
        ("d49x", None, "L2"),                          # alias, not a prefix match of D49
    ],
)
def test_query_forms(text: str, start: str | None, goal: str) -> None:
    q = parse_route_query(text, LABELS)
    assert isinstance(q, RouteQuery)
    assert (q.start.id if q.start else None, q.goal.id) == (start, goal)


@pytest.mark.parametrize(
    "text",
    [
        "Johnny\u2019s cubicle",              # right single quotation mark
        "JOHNNY\u02bcS CUBICLE",              # modifier letter apostrophe
        "\uff24\uff14\uff19",                 # fullwidth D49 (NFKC)
        "\u00a0d49\u200b\t",                  # no-break space, zero-width space, tab
        "  johnny\n",
        "Johnny's\u3000cubicle",               # ideographic space
        "JOHNNY'S  CUBICLE",
        "johnnyʼs cubicle",
        "D\u200d49",                           # zero-width joiner inside the id
    ],
)
def test_unicode_and_whitespace(text: str) -> None:
    assert resolve_label(text, LABELS).id == "D49"


def test_id_beats_alias_of_another_label() -> None:
    labels = [Label("A1", "Alpha", 0.0, 0.0), Label("B2", "Beta", 1.0, 1.0, None, ("a1",))]
    assert resolve_label("a1", labels).id == "A1"


def test_ambiguous_lists_the_candidates() -> None:
    with pytest.raises(QueryError) as err:
        parse_route_query("go to cubicle", LABELS)
    msg = str(err.value)
    assert "ambiguous" in msg and "D49 (Johnny's cubicle)" in msg and "D50 (Frederick's cubicle)" in msg


def test_same_name_twice_is_ambiguous() -> None:
    labels = [Label("A", "Printer", 0.0, 0.0), Label("B", "printer", 1.0, 0.0)]
    with pytest.raises(QueryError, match="ambiguous.*A \\(Printer\\).*B \\(printer\\)"):
        resolve_label("PRINTER", labels)


@pytest.mark.parametrize(
    ("text", "suggested"),
    [("go to D94", "D49"), ("johny", "D49"), ("freddrick's cubicle", "D50"), ("test bnch", "B01"),
     ("from B01 to D5O", "D50")],
)
def test_unknown_suggests_closest(text: str, suggested: str) -> None:
    with pytest.raises(QueryError) as err:
        parse_route_query(text, LABELS)
    msg = str(err.value)
    assert msg.startswith("no label matches") and "did you mean" in msg and suggested in msg


def test_unknown_without_close_match_lists_known() -> None:
    with pytest.raises(QueryError, match="known labels: D49, D50, B01, K1, L2"):
        resolve_label("xyzzy quux", LABELS)


@pytest.mark.parametrize("text", ["", "   ", "\u200b", "go to", "from B01 to B01", "x" * 600])
def test_empty_same_and_oversized(text: str) -> None:
    with pytest.raises(QueryError):
        parse_route_query(text, LABELS)


def test_no_labels() -> None:
    with pytest.raises(QueryError, match="no labels"):
        resolve_label("D49", [])


def test_normalise() -> None:
    assert normalise("  \uff2a\uff4f\uff48\uff4e\uff4e\uff59\u2019s\u00a0 Cubicle ") == "johnny's cubicle"
    assert normalise("\u00df") == "ss"                 # casefold, not lower


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=80))
def test_any_text_raises_only_query_error(text: str) -> None:
    try:
        q = parse_route_query(text, LABELS)
    except QueryError:
        return
    assert q.goal in LABELS and (q.start is None or q.start in LABELS)


_words = st.sampled_from(["go to", "take me to", "from", "to", "->", "please", "D49", "d50",
                          "johnny", "fred", "B01", "the", "cubicle", ",", ".", "  ", "\u2019", "\u2192"])


@settings(max_examples=300, deadline=None)
@given(st.lists(_words, max_size=8).map(" ".join))
def test_query_like_text_raises_only_query_error(text: str) -> None:
    with contextlib.suppress(QueryError):
        parse_route_query(text, LABELS)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(LABELS), st.lists(st.sampled_from([" ", "\t", "\u00a0", "\u3000"]), max_size=3),
       st.lists(st.booleans(), min_size=3, max_size=3))
def test_id_with_any_case_and_padding_resolves(lab: Label, pad: list[str], upper: list[bool]) -> None:
    ident = "".join(ch.upper() if u else ch.lower() for ch, u in zip(lab.id, upper * 3, strict=False))
    text = "".join(pad) + ident + "".join(reversed(pad))
    assert resolve_label(text, LABELS) is lab
    assert parse_route_query("go to " + text, LABELS).goal is lab


def test_start_without_goal_and_names_with_from() -> None:
    labels = [*LABELS, Label("W1", "Away from window", 2.0, 2.0)]
    for text in ("from B01", "go from B01", "from the test bench"):
        with pytest.raises(QueryError, match="names a start but no goal"):
            parse_route_query(text, labels)
    assert parse_route_query("go to away from window", labels) == RouteQuery(None, labels[-1])
    q = parse_route_query("from away from window to d49", labels)
    assert (q.start.id, q.goal.id) == ("W1", "D49")


def test_accents_fold_at_the_compact_level() -> None:
    labels = [*LABELS, Label("C1", "Café Møller", 0.0, 0.0), Label("C2", "Salle réunion", 1.0, 0.0)]
    assert resolve_label("cafe møller", labels).id == "C1"      # ø is a letter of its own, é folds
    assert resolve_label("CAFÉ", labels).id == "C1"
    assert resolve_label("salle reunion", labels).id == "C2"
    assert resolve_label("Salle re\u0301union", labels).id == "C2"          # combining accent (NFD input)


def test_review_regressions_same_place_twice_and_id_prefixes() -> None:
    from mapcal.semantic.labels import Label

    labs = [Label("B01", "Cubicle B01", 0.0, 0.0, None), Label("D50", "Frederick's cubicle", 1.0, 0.0, None)]
    for text in ("B01 -> B01", "from B01 to B01", "go to B01 from B01"):
        with pytest.raises(QueryError, match="start and goal are both"):
            parse_route_query(text, labs)
    with pytest.raises(QueryError, match="no label matches 'D5'"):
        resolve_label("D5", labs)                  # an id prefix is a typo, not D50
    assert resolve_label("freder", labs).id == "D50"   # name prefixes still work
