"""The protocol parser on every real line, on the samples, and on random garbage."""

from __future__ import annotations

import contextlib
import gzip
import math
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import FIXTURES, shared_path
from understudy.protocol import (
    Command,
    Hear,
    Init,
    ProtocolError,
    See,
    SenseBody,
    ServerParam,
    Think,
    Unknown,
    clean,
    format_command,
    parse_command,
    parse_line,
    parse_message,
    parse_see,
    split_commands,
)
from understudy.protocol.see import _parse_located
from understudy.protocol.see_reference import parse_see_reference
from understudy.soccer.scene import ObjectType, Scene


def _lines(path: Path) -> list[str]:
    with gzip.open(path, "rt") as f:
        return [line.rstrip("\n") for line in f]


def test_every_recorded_log_line_parses(player_logs: list[Path]) -> None:
    assert player_logs
    failures = []
    for path in player_logs:
        for i, line in enumerate(_lines(path), 1):
            try:
                parse_line(line, "Carleton")
            except ProtocolError as e:
                failures.append(f"{path.name}:{i}: {e}")
    assert failures == []


@pytest.mark.parametrize("source", ["pitch", "rcssserver"])
def test_every_protocol_sample_parses(source: str) -> None:
    """The first messages a client gets, of every version: from the pitch, and from the real
    server (the shared samples)."""
    folder = FIXTURES if source == "pitch" else shared_path()
    samples = sorted((folder / "protocol-samples").glob("v*_*.txt"))
    assert len(samples) >= 4
    kinds: set[str] = set()
    for path in samples:
        for line in path.read_text().splitlines():
            _t, _port, message = line.split(None, 2)
            m = parse_message(message)
            assert not isinstance(m, Unknown), message[:80]
            kinds.add(type(m).__name__)
    assert {"Init", "ServerParam", "SenseBody", "See", "Hear", "PlayerType"} <= kinds


def test_commands_round_trip_on_recorded_logs(krislet_logs_anywhere: list[Path]) -> None:
    seen = set()
    for line in _lines(krislet_logs_anywhere[0]):
        item = parse_line(line, "Carleton")
        if isinstance(item, Command):
            assert parse_command(format_command(item)) == item
            seen.add(item.kind)
    assert {"init", "move", "dash", "turn"} <= seen


def test_see_objects_by_type_and_name() -> None:
    s = parse_see(
        "(see 7 ((b) 5.5 -3 0.1 -0.2) ((g r) 40 2) ((f p r c) 30 -4) ((l b) 20 -80)"
        ' ((p "A" 2 goalie) 10 20 0 0 30 10) ((p "B" 4) 12 -20) ((p "A") 30 1) ((p) 40 2)'
        " ((B) 1 150) ((F) 2 -170) ((P) 1.5 100))",
        team="A",
    )
    assert s.time == 7
    got = [(o.type, o.name, o.team, o.unum, o.goalie, o.close) for o in s.objects]
    assert got == [
        (ObjectType.BALL, "b", None, None, False, False),
        (ObjectType.GOAL, "g r", None, None, False, False),
        (ObjectType.FLAG, "f p r c", None, None, False, False),
        (ObjectType.LINE, "l b", None, None, False, False),
        (ObjectType.TEAMMATE, "p", "A", 2, True, False),
        (ObjectType.OPPONENT, "p", "B", 4, False, False),
        (ObjectType.TEAMMATE, "p", "A", None, False, False),
        (ObjectType.UNKNOWN, "p", None, None, False, False),
        (ObjectType.BALL, "b", None, None, False, True),
        (ObjectType.FLAG, "F", None, None, False, True),
        (ObjectType.UNKNOWN, "P", None, None, False, True),
    ]
    ball, teammate = s.objects[0], s.objects[4]
    assert (ball.dist_change, ball.dir_change) == (0.1, -0.2)
    assert (teammate.body_dir, teammate.head_dir) == (30.0, 10.0)
    assert ball.x == pytest.approx(5.5 * math.cos(math.radians(-3)))
    assert ball.y == pytest.approx(5.5 * math.sin(math.radians(-3)))


def test_v5_long_names_and_unquoted_teams() -> None:
    s = parse_see(
        "(see 0 ((flag r t) 64.1 -41) ((goal r) 48.9 -9) ((ball) 3 0)"
        " ((player TeamB 2) 5.5 -42 0 0 0 29) ((line r) 48.4 90))",
        team="TeamA",
    )
    assert [(o.type, o.name) for o in s.objects] == [
        (ObjectType.FLAG, "f r t"),
        (ObjectType.GOAL, "g r"),
        (ObjectType.BALL, "b"),
        (ObjectType.OPPONENT, "p"),
        (ObjectType.LINE, "l r"),
    ]


def test_v13_pointing_and_tackle_flags() -> None:
    s = parse_see(
        '(see 3 ((p "A" 2) 10 20 0 0 30 10 45 t) ((p "B" 3) 20 5 k) ((p "B" 4) 9 1 60))', team="A"
    )
    a, b, c = s.objects
    assert (a.point_dir, a.flag) == (45.0, "t")
    assert (b.distance, b.flag) == (20.0, "k")
    assert c.point_dir == 60.0


def test_negative_zero_and_nul_padding() -> None:
    s = parse_see(clean(b"(see 0 ((b) -0 -0))\x00\x00\x00"))
    assert s.objects[0].distance == 0.0


@pytest.mark.parametrize(
    ("text", "position"),
    [
        ("(see 1 ((b) 1 2)", 16),
        ("(see 1 ((b) 1 x))", 7),
        ("(see 1 ((zz) 1 2))", 9),
        ("(see 1 ((b) 1 2 3))", 11),
        ("(see x)", 0),
    ],
)
def test_malformed_see_names_the_position(text: str, position: int) -> None:
    with pytest.raises(ProtocolError) as err:
        parse_see(text)
    assert err.value.position == position
    assert "position" in str(err.value)


def test_error_is_located_with_source_and_line() -> None:
    with pytest.raises(ProtocolError) as err:
        parse_message("(init l)")
    e = err.value.located(source="x.lsf", line=12)
    assert "x.lsf, line 12" in str(e)


def test_server_messages_typed() -> None:
    assert parse_message("(init r 3 before_kick_off)") == Init("r", 3, "before_kick_off")
    assert parse_message("(hear 0 referee kick_off_l)") == Hear(0, "referee", "kick_off_l")
    assert parse_message('(hear 12 -30 our 3 "hi")') == Hear(12, "player", '"hi"', -30.0)
    sb = parse_message(
        "(sense_body 5 (view_mode high normal) (stamina 8000 1) (speed 0.2 3)"
        " (arm (movable 0) (expires 0)))"
    )
    assert isinstance(sb, SenseBody)
    assert sb.view_mode == ("high", "normal")
    assert sb.number("stamina") == 8000.0
    assert sb.values["arm.movable"] == (0.0,)
    sp = parse_message('(server_param (goal_width 14.02)(game_log_dir "./"))')
    assert isinstance(sp, ServerParam)
    assert sp.values == {"goal_width": 14.02, "game_log_dir": "./"}
    assert isinstance(parse_message("(see 0)"), See)
    assert parse_message("(fancy_new 1 2)") == Unknown("fancy_new", "(fancy_new 1 2)")
    assert parse_message("(think)") == Think()
    with pytest.raises(ProtocolError):
        parse_message("(think 3)")


def test_commands_typed_and_formatted() -> None:
    assert parse_command("(init Team (version 9) (goalie))") == Command("init", ("Team", 9.0, True))
    assert format_command(Command("init", ("Team", 19.0, False))) == "(init Team (version 19))"
    assert parse_command("(dash 100 30)") == Command("dash", (100.0, 30.0))
    assert parse_command("(change_view wide high)") == Command("change_view", ("wide", "high"))
    assert parse_command('(say "hello")') == Command("say", ('"hello"',))
    assert parse_command("(bye)").text() == "(bye)"
    for bad in ("(dash)", "(dash x)", "(kick 1)", "(fly 1)", "(turn 1 2)", "dash 1"):
        with pytest.raises(ProtocolError):
            parse_command(bad)


_atoms = st.sampled_from(
    [
        "see",
        "0",
        "12",
        "-3.5",
        "(",
        ")",
        "((b)",
        "((f c)",
        "(p",
        '"T"',
        "k",
        "t",
        " ",
        "1e5",
        "-0",
        "x",
        "\x00",
        '"',
        '((p "A" 2)',
    ]
)


@settings(max_examples=400, deadline=None)
@given(st.lists(_atoms, max_size=30).map("".join))
def test_random_messages_raise_only_protocol_error(text: str) -> None:
    for parse in (parse_see, parse_message, parse_command, parse_line):
        with contextlib.suppress(ProtocolError):
            parse(text)


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_mutated_real_messages_raise_only_protocol_error(data: st.DataObject) -> None:
    base = data.draw(
        st.sampled_from(
            [
                '(see 0 ((f c) 57.4 -30) ((b) 3.3 4 0.1 0) ((p "Carleton" 2) 5.5 -42 0 0 0 29))',
                "(sense_body 0 (view_mode high normal) (stamina 8000 1) (speed 0 0))",
                "(init Carleton (version 9))",
                "(dash 603.0)",
                "(hear 0 referee kick_off_l)",
                "(server_param (goal_width 14.02)(half_time 300))",
            ]
        )
    )
    i = data.draw(st.integers(0, len(base)))
    j = data.draw(st.integers(i, min(len(base), i + 5)))
    junk = data.draw(st.text(max_size=4))
    text = base[:i] + junk + base[j:]
    with contextlib.suppress(ProtocolError):
        parse_line(text, "Carleton")


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["b", "g l", "f c", "f p l t", "l r", 'p "T" 3', "p", "P"]),
            st.floats(0, 120, allow_nan=False).map(lambda v: round(v, 1)),
            st.integers(-180, 180),
        ),
        max_size=12,
    )
)
def test_see_values_survive_formatting(objs: list[tuple[str, float, int]]) -> None:
    text = "(see 5 " + " ".join(f"(({n}) {d} {a})" for n, d, a in objs) + ")"
    s = parse_see(text, team="T")
    assert [(o.distance, o.direction) for o in s.objects] == [(d, float(a)) for _n, d, a in objs]


_names = st.sampled_from(
    [
        "b",
        "B",
        "g l",
        "G",
        "f c",
        "f p l t",
        "F",
        "l r",
        "ball",
        "flag r t",
        "goal l",
        "line b",
        'p "T" 3',
        'p "U" 1 goalie',
        'p "T"',
        "p",
        "P",
        "player T 2",
        "f x",
        'p "T" x',
        "zz",
    ]
)
_values = st.lists(
    st.sampled_from(["1", "-0", "12.5", "-3", "1e2", "0.1", "t", "k", "x"]), max_size=8
).map(" ".join)


_sides = st.sampled_from([None, "l", "r"])


@settings(max_examples=500, deadline=None)
@given(st.lists(st.tuples(_names, _values), max_size=8), st.sampled_from([None, "T"]), _sides)
def test_fast_see_parser_equals_the_reference(
    objs: list[tuple[str, str]], team: str | None, side: str | None
) -> None:
    text = "(see 3 " + " ".join(f"(({n}) {v})" for n, v in objs) + ")"
    try:
        expected = parse_see_reference(text, team, side)
    except ProtocolError:
        with pytest.raises(ProtocolError):
            parse_see(text, team, side)
        return
    assert parse_see(text, team, side) == expected


@pytest.mark.parametrize("side", [None, "r"])
def test_fast_see_parser_equals_the_reference_on_recorded_sees(
    player_logs: list[Path], side: str | None
) -> None:
    sees = [line for line in _lines(player_logs[0]) if line.startswith("(see")][:500]
    right = side == "r"
    for text in sees:
        expected = parse_see_reference(text, "Carleton", side)
        assert parse_see(text, "Carleton", side) == expected
        # Real sees take the fast path; the general one, which takes the rest, must agree too.
        assert _parse_located(text, "Carleton", right) == expected


# Where the fast path hands over to the general one: a see in the server's layout, then a few
# changes of the kinds the fast path must notice (spacing, values float() takes but the grammar
# does not, flags, text around the items). The general path is the oracle: these are inputs it,
# not the reference, was written for (the reference takes any white space and what float() does).
_layout_names = [
    ("b", (1, 2, 4)),
    ("f c", (1, 2, 4)),
    ("g r", (1, 2, 4)),
    ("l b", (1, 2, 4)),
    ("F", (1, 2, 4)),
    ("flag r t", (1, 2, 4)),
    ('p "T" 3', (1, 2, 3, 4, 6, 7)),
    ('p "U" 1 goalie', (1, 2, 3, 4, 6, 7)),
    ("p", (1, 2, 3, 4, 6, 7)),
    ("player T 2", (1, 2, 3, 4, 6, 7)),
]
_numbers = st.sampled_from(["1", "-0", "12.5", "+3", "1e2", "0.1", "-45", "7."])
_odd_tokens = [
    "1e999",
    "t",
    "k",
    "nan",
    "inf",
    "1_0",
    "\u0663",
    ".",
    "x",
    "xy",
    "f c",
    "(",
    "(b)",
    ")",
]
_odd_spaces = ["", "  ", "\t", "\n", " \t"]


def _outcome(parse: Callable[[], Scene]) -> object:
    try:
        return parse()
    except ProtocolError as e:
        return (e.reason, e.position)


@settings(max_examples=1000, deadline=None)
@given(st.data(), st.sampled_from([None, "T"]), _sides)
def test_fast_see_path_equals_the_general_path_near_the_server_layout(
    data: st.DataObject, team: str | None, side: str | None
) -> None:
    items = []
    for name, counts in data.draw(st.lists(st.sampled_from(_layout_names), max_size=6)):
        n = data.draw(st.sampled_from(counts))
        values = data.draw(st.lists(_numbers, min_size=n, max_size=n))
        items.append(f"(({name}) {' '.join(values)})")
    tokens = ["(see", data.draw(st.sampled_from(["3", "0", "6000"])), *items]
    text = " ".join(tokens) + ")"
    for _ in range(data.draw(st.integers(0, 2))):
        spaces = [k for k, c in enumerate(text) if c == " "]
        if spaces and data.draw(st.booleans()):  # other white space, where the server has one
            i = data.draw(st.sampled_from(spaces))
            text = text[:i] + data.draw(st.sampled_from(_odd_spaces)) + text[i + 1 :]
        else:
            i = data.draw(st.integers(0, len(text)))
            j = data.draw(st.integers(i, min(len(text), i + 3)))
            text = text[:i] + data.draw(st.sampled_from(_odd_tokens + _odd_spaces)) + text[j:]
    assert _outcome(lambda: parse_see(text, team, side)) == _outcome(
        lambda: _parse_located(text, team, side == "r")
    )


_commands = st.sampled_from(
    [
        "(turn 60.00)",
        "(change_view wide)",
        "(turn_neck 0.0)",
        "(attentionto our 5)",
        "(done)",
        '(say "a(b)c")',
        '(say "q\\"(x")',
        "(dash 100 30)",
        "(init T (version 18) (goalie))",
    ]
)


@settings(max_examples=300, deadline=None)
@given(st.lists(_commands, min_size=1, max_size=8), st.lists(st.sampled_from(["", " ", "  "])))
def test_a_datagram_of_commands_splits_into_those_commands(
    parts: list[str], gaps: list[str]
) -> None:
    text = "".join(p + (gaps[i] if i < len(gaps) else "") for i, p in enumerate(parts))
    assert split_commands(text) == parts
    assert [parse_command(p) for p in split_commands(text)] == [parse_command(p) for p in parts]


@settings(max_examples=300, deadline=None)
@given(st.lists(_atoms, max_size=30).map("".join))
def test_splitting_loses_no_text(text: str) -> None:
    # the parts are the datagram's text in order, less only the white space between them
    assert "".join(split_commands(text)).replace(" ", "") == text.strip().replace(" ", "")
