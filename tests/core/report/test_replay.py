"""The replay holds what the game log says (positions, angles, views, mode, score), the
command log's commands and a puppet's answers; its compact JSON reads back the same; a
malformed or oversized log is refused, naming the file and the line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import shared_path
from tests.replays import LEFT, RIGHT, write_aggregate, write_match
from understudy.cases.limits import LogLimits, LogTooLarge
from understudy.cases.rcg import GameLog, ShowRecord
from understudy.report.replay import (
    PlayerTrack,
    Replay,
    ReplayError,
    build_replay,
    decode,
    to_dict,
    to_json,
)


def _frames(rcg: Path) -> dict[int, ShowRecord]:
    return {r.time: r for r in GameLog(rcg) if isinstance(r, ShowRecord) and r.stall == 0}


def _assert_matches_log(replay: Replay, rcg: Path, every: int = 1) -> None:
    """Every `every`-th frame of the (decoded) replay against the game log's own."""
    frames = _frames(rcg)
    assert list(replay.times) == sorted(frames)
    tracks = {(p.side, p.unum): p for p in replay.players}
    for i, t in enumerate(replay.times):
        if i % every:
            continue
        shown = frames[t]
        assert replay.ball[i] == pytest.approx(
            (shown.snapshot.ball.x, shown.snapshot.ball.y), abs=0.0051
        )
        on_field = {(p.side, p.unum): p for p in shown.snapshot.players}
        for key, track in tracks.items():
            p = on_field.get(key)
            if p is None:
                assert track.x[i] is None
                continue
            assert (track.x[i], track.y[i]) == pytest.approx((p.x, p.y), abs=0.0051)
            assert track.body[i] == pytest.approx(p.body, abs=0.501)
            assert track.neck[i] == pytest.approx(p.neck, abs=0.501)
            assert track.view[i] == pytest.approx(shown.info[key].visible_angle, abs=0.501)


def test_positions_and_commands_equal_the_logs(tmp_path: Path) -> None:
    rcg, rcl = write_match(tmp_path, cycles=120, players=4)
    replay = build_replay(rcg, rcl)
    assert (replay.left, replay.right) == (LEFT, RIGHT)
    assert len(replay.players) == 8
    assert replay.modes[:2] == ((0, "kick_off_l"), (1, "play_on"))
    assert replay.scores == ((0, 0, 0), (96, 1, 0))  # the goal logged at cycle 97
    _assert_matches_log(replay, rcg)
    _assert_matches_log(decode(json.loads(to_json(replay))), rcg)
    said = {}
    for line in rcl.read_text().splitlines():
        stamp, rest = line.split("\t")
        team, text = rest.removeprefix("Recv ").split(": ")
        said[(team, int(stamp.split(",")[0]))] = text
    alpha_2 = next(p for p in replay.players if (p.side, p.unum) == ("l", 2))
    assert len(alpha_2.commands) == 120
    for frame, text in alpha_2.commands:
        assert said[(f"{LEFT}_2", replay.times[frame])] == text
    assert replay.players[0].goalie and not alpha_2.goalie


def test_puppet_answers_beside_the_imitators_commands(tmp_path: Path) -> None:
    rcg, rcl = write_match(tmp_path, cycles=30, players=2)
    aggregate = write_aggregate(tmp_path, rcl, 2, {5: None, 6: None, 9: "(turn 170)"})
    replay = build_replay(rcg, rcl, [aggregate])
    track = next(p for p in replay.players if (p.side, p.unum) == ("l", 2))
    frame_of = {t: i for i, t in enumerate(replay.times)}
    assert [(f, a) for f, _, a in track.originals] == [
        (frame_of[5], True),
        (frame_of[6], True),
        (frame_of[9], False),
    ]
    assert track.originals[2][1] == "(turn 170.0)"
    assert decode(to_dict(replay)).players[1].originals == track.originals


def test_a_malformed_line_is_named(tmp_path: Path) -> None:
    rcg, rcl = write_match(tmp_path, cycles=10, players=1)
    lines = rcg.read_text().splitlines()
    lines[6] = "(show 5 ((b) x y))"
    rcg.write_text("\n".join(lines))
    with pytest.raises(ReplayError, match=r"upload\.rcg, line 7"):
        build_replay(rcg, source="upload.rcg")
    rcg.write_text("not a game log\n")
    with pytest.raises(ReplayError, match=r"upload\.rcg: line 1: not a text game log"):
        build_replay(rcg, source="upload.rcg")
    good, _ = write_match(tmp_path, cycles=10, players=1, name="good")
    rcl.write_text(rcl.read_text() + "garbage\n")
    with pytest.raises(ReplayError, match=r"m\.rcl, line 21"):
        build_replay(good, rcl, rcl_source="m.rcl")


def test_caps_stop_reading(tmp_path: Path) -> None:
    rcg, _ = write_match(tmp_path, cycles=50, players=1)
    with pytest.raises(ReplayError, match=r"m\.rcg: line \d+: more than 20 cycles"):
        build_replay(rcg, max_frames=20, source="m.rcg")
    with pytest.raises(LogTooLarge, match=r"m\.rcg: line 31: more than 30 lines"):
        build_replay(rcg, limits=LogLimits(max_lines=30), source="m.rcg")


_value = st.integers(-6000, 6000)


@st.composite
def _replays(draw: st.DrawFn) -> Replay:
    n = draw(st.integers(1, 30))
    times = tuple(sorted(draw(st.sets(st.integers(0, 10_000), min_size=n, max_size=n))))
    texts = st.sampled_from(["(dash 50)", "(turn 30)", "(kick 10 5)", "(turn_neck 5) (dash 1)"])

    def series(scale: int, lo: int, hi: int, on: list[bool]) -> tuple[float | None, ...]:
        values = draw(st.lists(st.integers(lo, hi), min_size=n, max_size=n))
        return tuple(v / scale if o else None for v, o in zip(values, on, strict=True))

    players = []
    for side, unum in draw(
        st.sets(st.tuples(st.sampled_from("lr"), st.integers(1, 11)), max_size=4)
    ):
        on = draw(st.lists(st.booleans(), min_size=n, max_size=n))
        frames = sorted(draw(st.sets(st.integers(0, n - 1))))
        players.append(
            PlayerTrack(
                side, unum, draw(st.booleans()), series(100, -5500, 5500, on),
                series(100, -3500, 3500, on), series(1, -180, 180, on), series(1, -90, 90, on),
                series(1, 45, 180, on), tuple((f, draw(texts)) for f in frames),
                tuple((f, draw(texts), draw(st.booleans())) for f in frames),
            )
        )  # fmt: skip
    xs = draw(st.lists(_value, min_size=n, max_size=n))
    ys = draw(st.lists(_value, min_size=n, max_size=n))
    ball = tuple((x / 100, y / 100) for x, y in zip(xs, ys, strict=True))
    return Replay("A", "B", times, ball, tuple(players), ((0, "play_on"),), ((0, 0, 0),))


@settings(max_examples=60, deadline=None)
@given(_replays())
def test_the_compact_json_reads_back_the_same(replay: Replay) -> None:
    assert decode(json.loads(to_json(replay))) == replay


def test_the_real_servers_match(tmp_path: Path) -> None:
    folder = shared_path("rcss19-krislet-match2")
    rcg, rcl = folder / "match.rcg.gz", folder / "match.rcl.gz"
    replay = decode(json.loads(to_json(build_replay(rcg, rcl))))
    assert (replay.left, replay.right) == ("TeamA", "TeamB")
    assert replay.scores[-1][1:] == (2, 4)
    _assert_matches_log(replay, rcg, every=97)
    assert all(len(p.commands) > len(replay.times) / 3 for p in replay.players)
