"""A synthetic match's game logs for the replay's tests: every cycle's ball and players on a
seeded random walk, written as rcssserver 19's text `.rcg` (ULG6) and `.rcl`, fast enough for
a 6,000-cycle match of 22 players in about a second."""

from __future__ import annotations

import random
from pathlib import Path

from understudy.cases.lsf import LsfWriter
from understudy.report.replay import PlayerTrack, Replay

LEFT, RIGHT = "Alpha", "Beta"
KINDS = ("dash 60", "turn 30", "kick 50 10")


def _num(v: float) -> str:
    return f"{v:.4f}".rstrip("0").rstrip(".")


def write_match(
    folder: Path, cycles: int = 200, players: int = 11, seed: int = 0, name: str = "match"
) -> tuple[Path, Path]:
    """`name.rcg` and `name.rcl` in `folder` for `cycles` cycles of `players` a side."""
    rng = random.Random(seed)
    keys = [(s, n) for s in "lr" for n in range(1, players + 1)]
    where = {k: [rng.uniform(-50, 50), rng.uniform(-32, 32), rng.uniform(-180, 180)] for k in keys}
    ball = [0.0, 0.0]
    rcg = ["ULG6", "(playmode 1 kick_off_l)", f"(team 1 {LEFT} {RIGHT} 0 0)"]
    rcl = []
    score = 0
    for t in range(1, cycles + 1):
        if t == 2:
            rcg.append("(playmode 2 play_on)")
        if t % 97 == 0:
            score += 1
            rcg.append(f"(team {t} {LEFT} {RIGHT} {score} 0)")
        ball[0] = max(-52.0, min(52.0, ball[0] + rng.uniform(-1, 1)))
        ball[1] = max(-34.0, min(34.0, ball[1] + rng.uniform(-1, 1)))
        parts = [f"(show {t} ((b) {_num(ball[0])} {_num(ball[1])} 0 0)"]
        for side, unum in keys:
            p = where[(side, unum)]
            p[0] = max(-52.0, min(52.0, p[0] + rng.uniform(-0.6, 0.6)))
            p[1] = max(-34.0, min(34.0, p[1] + rng.uniform(-0.6, 0.6)))
            p[2] = (p[2] + rng.uniform(-20, 20) + 180) % 360 - 180
            flags = "0x9" if unum == 1 else "0x1"
            neck = (t // 50) % 3 * 30 - 30
            width = 90 if (t // 40) % 2 else 180
            parts.append(
                f"(({side} {unum}) 0 {flags} {_num(p[0])} {_num(p[1])} 0 0 {_num(p[2])} {neck}"
                f" (v h {width}) (s 8000 1 1 130600) (c 0 0 0 0 0 0 0 0 0 0 0 0))"
            )
            team = LEFT if side == "l" else RIGHT
            rcl.append(f"{t},0\tRecv {team}_{unum}: ({KINDS[rng.randrange(3)]})")
        rcg.append(" ".join(parts) + ")")
    rcg_path, rcl_path = folder / f"{name}.rcg", folder / f"{name}.rcl"
    rcg_path.write_text("\n".join(rcg) + "\n")
    rcl_path.write_text("\n".join(rcl) + "\n")
    return rcg_path, rcl_path


def synthetic_replay(cycles: int, players: int = 11, seed: int = 0) -> Replay:
    """A replay built directly (no logs): `players` a side on a random walk, each sending a
    command every cycle, the left side with an original's command every other cycle, for
    measuring the player on a whole match without parsing one."""
    rng = random.Random(seed)
    frames = range(cycles)
    tracks = []
    for side in "lr":
        for unum in range(1, players + 1):
            x, y, body = rng.uniform(-50, 50), rng.uniform(-32, 32), 0.0
            xs, ys, bodies = [], [], []
            for _ in frames:
                x = max(-52.0, min(52.0, x + rng.uniform(-0.6, 0.6)))
                y = max(-34.0, min(34.0, y + rng.uniform(-0.6, 0.6)))
                body = (body + rng.uniform(-20, 20) + 180) % 360 - 180
                xs.append(round(x, 2))
                ys.append(round(y, 2))
                bodies.append(float(round(body)))
            commands = tuple((f, f"({KINDS[rng.randrange(3)]})") for f in frames)
            originals = (
                tuple((f, f"({KINDS[rng.randrange(3)]})", rng.random() < 0.8) for f in frames[::2])
                if side == "l"
                else ()
            )
            tracks.append(
                PlayerTrack(
                    side, unum, unum == 1, tuple(xs), tuple(ys), tuple(bodies),
                    (0.0,) * cycles, (90.0,) * cycles, commands, originals,
                )
            )  # fmt: skip
    ball = tuple((round(rng.uniform(-52, 52), 2), round(rng.uniform(-34, 34), 2)) for _ in frames)
    return Replay(
        LEFT, RIGHT, tuple(range(1, cycles + 1)), ball, tuple(tracks), ((0, "play_on"),),
        ((0, 0, 0),),
    )  # fmt: skip


def write_aggregate(
    folder: Path, rcl: Path, unum: int, answers: dict[int, str | None]
) -> tuple[Path, str]:
    """A puppet's aggregate log for left player `unum` (as `proxy play --aggregate` writes
    one): a see at each cycle of `answers`, answered with the given command, or with the very
    command the player sent that cycle (the command log's) where it is None. The log and its
    name, as `build_replay` takes them."""
    said = {
        int(line.split(",")[0]): line.split(": ")[1]
        for line in rcl.read_text().splitlines()
        if f"Recv {LEFT}_{unum}:" in line
    }
    path = folder / f"puppet_{unum}.lsf"
    with LsfWriter(path) as w:
        w.write(f"(init {LEFT} (version 15))")
        w.write(f"(init l {unum} before_kick_off)")
        for t, answer in answers.items():
            w.write(f"(see {t} ((b) 10 0))")
            w.write(said[t] if answer is None else answer)
    return path, path.name
