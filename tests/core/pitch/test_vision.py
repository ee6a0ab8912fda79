"""Vision against real sees: the rcss19 match's game record replayed through `see_message`."""

from __future__ import annotations

import itertools
import math
import random
import re
from collections import Counter

from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import shared_path
from understudy.cases.limits import read_lines
from understudy.cases.rcg import read_snapshots
from understudy.pitch.vision import (
    BallState,
    PlayerState,
    Snapshot,
    ViewMode,
    quantize_distance,
    see_message,
)
from understudy.protocol import parse_see
from understudy.soccer.scene import ObjectType

_OBJ = re.compile(r"\(\([^()]*\)[^()]*\)")


def _compare(player: str, side: str, frames: int) -> Counter[str]:
    base = shared_path("rcss19-krislet-match2")
    frames_iter = read_snapshots(base / "match.rcg.gz")
    try:
        snaps = {s.time: s for s in itertools.islice(frames_iter, frames)}
    finally:
        frames_iter.close()
    log = base / "players" / f"{player}.lsf.gz"
    sees = [line.strip() for _, line in read_lines(log) if line.startswith("(see ")]
    times = Counter(s.split()[1] for s in sees)
    unum = int(player[-1])
    stats: Counter[str] = Counter()
    for real in sees:
        t = int(real.split()[1])
        # a stalled cycle (several sees share its number) cannot be matched to one frame
        if t < 5 or times[str(t)] > 1 or t not in snaps:
            continue
        mine = see_message(snaps[t], (side, unum), 9)
        r, m = parse_see(real, "TeamA"), parse_see(mine, "TeamA")
        rn = {o.name: o for o in r.objects if not o.type.is_player}
        mn = {o.name: o for o in m.objects if not o.type.is_player}
        stats["sees"] += 1
        stats["named"] += len(rn)
        stats["same_names"] += len(rn.keys() & mn.keys())
        stats["extra_names"] += len(mn.keys() ^ rn.keys())
        for k in rn.keys() & mn.keys():
            stats["dist_equal"] += rn[k].distance == mn[k].distance
            stats["dir_equal"] += rn[k].direction == mn[k].direction
        stats["players_real"] += sum(o.type.is_player for o in r.objects)
        stats["players_mine"] += sum(o.type.is_player for o in m.objects)
        rs, ms = Counter(_OBJ.findall(real)), Counter(_OBJ.findall(mine))
        stats["objects"] += sum(rs.values())
        stats["objects_identical"] += sum((rs & ms).values())
    return stats


def test_replayed_sees_match_the_real_server() -> None:
    s = _compare("TeamA_1", "l", 900) + _compare("TeamB_2", "r", 900)
    assert s["sees"] > 500
    # the same objects are seen (cone, feel range, lines) ...
    assert s["extra_names"] == 0
    assert s["players_real"] == s["players_mine"]
    # ... at the same quantised distances and integer directions
    assert s["dist_equal"] / s["same_names"] > 0.999
    assert s["dir_equal"] / s["same_names"] > 0.999
    # whole objects differ only where the server draws at random (velocity and names on the
    # 20-40 m and 40-60 m ramps) or the game record rounded a velocity
    assert s["objects_identical"] / s["objects"] > 0.9


def test_quantisation_rule() -> None:
    assert f"{quantize_distance(55.7, 0.1):g}" == "54.6"
    assert quantize_distance(7.0, 0.01) == 7.0


def _snap(
    me: PlayerState, others: tuple[PlayerState, ...] = (), ball: BallState = BallState(0.0, 0.0)
) -> Snapshot:
    return Snapshot(7, ball, (me, *others))


def test_view_cone_feel_range_and_synch_width() -> None:
    me = PlayerState("l", 1, "A", 0.0, 0.0, body=0.0)
    behind = BallState(-2.0, 0.0)
    assert "((B) 2 180)" in see_message(_snap(me, ball=behind), ("l", 1), 9)
    far_behind = BallState(-10.0, 0.0)
    assert "(b)" not in see_message(_snap(me, ball=far_behind), ("l", 1), 9).lower()
    side = BallState(math.cos(math.radians(50)) * 10, math.sin(math.radians(50)) * 10)
    assert "((b)" not in see_message(_snap(me, ball=side), ("l", 1), 9)
    assert "((b) 10 50" in see_message(_snap(me, ball=side), ("l", 1), 9, ViewMode("wide"))
    assert "((b) 10 50" in see_message(_snap(me, ball=side), ("l", 1), 19)  # 120° in v18+


def test_players_lose_number_then_team_with_distance() -> None:
    me = PlayerState("l", 1, "A", 0.0, 0.0)
    near = PlayerState("r", 2, "B", 10.0, 0.0, body=90.0, goalie=True)
    mid = PlayerState("r", 3, "B", 35.0, 1.0)
    far = PlayerState("r", 4, "B", 52.0, -3.0)
    text = see_message(_snap(me, (near, mid, far)), ("l", 1), 9)
    assert '((p "B" 2 goalie) 10 0 0 0 90 90)' in text
    assert '((p "B") 36.6 2)' in text
    assert "((p) 54.6 -3)" in text
    v19 = see_message(_snap(me, (far,)), ("l", 1), 19)
    assert '((p "B") 54.6 -3)' in v19  # team names at every distance from v18


def test_low_quality_gives_directions_only() -> None:
    me = PlayerState("l", 1, "A", -10.0, 0.0)
    scene = parse_see(see_message(_snap(me), ("l", 1), 9, ViewMode("normal", "low")), "A")
    assert scene.objects and all(o.distance is None for o in scene.objects)


coords = st.floats(-60, 60, allow_nan=False)
angles = st.floats(-180, 180, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    x=coords,
    y=coords,
    body=angles,
    neck=st.floats(-90, 90),
    bx=coords,
    by=coords,
    version=st.integers(7, 19),
    width=st.sampled_from(["narrow", "normal", "wide"]),
)
def test_any_state_gives_a_parseable_deterministic_see(
    x: float, y: float, body: float, neck: float, bx: float, by: float, version: int, width: str
) -> None:
    me = PlayerState("l", 1, "A", x, y, 0.3, -0.2, body, neck)
    other = PlayerState("r", 5, "B", x + 4.0, y - 1.0, 0.1, 0.0, 45.0, 10.0)
    snap = Snapshot(3, BallState(bx, by, 1.0, 0.5), (me, other))
    a = see_message(snap, ("l", 1), version, ViewMode(width))
    assert a == see_message(snap, ("l", 1), version, ViewMode(width))
    scene = parse_see(a, "A")
    assert scene.time == 3
    assert sum(o.type == ObjectType.LINE for o in scene.objects) <= 2
    noisy = see_message(snap, ("l", 1), version, ViewMode(width), rng=random.Random(1))
    assert parse_see(noisy, "A").time == 3
