"""Teams compared at match level, over several matches against the same opponent.

From the pitch's summaries (`understudy pitch --summary`: score, per player its commands (those
sent with the match under way count) and, from its true positions during play_on, the cycles
within 1 m of the ball, its distance to the ball and the kicks that reached it) and the
imitators' live fidelity (`proxy play --puppet`):

- `mean_interval`: a mean and its 95 % interval (Student's t), as goals are reported;
- `fidelity_sum`: the live fidelity of several matches together, from their JSON;
- `team_figures`: one team's goals for and against, action mix, share of play near the ball,
  distance to the ball, kicks per player and live fidelity;
- `paired_differences`: two teams' figures match by match, each difference with its interval,
  for matches played in pairs (the same opponent, seeds and kick-off spots).
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Final

from understudy.play.fidelity import BODY_KINDS

__all__ = ["fidelity_sum", "mean_interval", "paired_differences", "team_figures"]


def mean_interval(values: list[float], confidence: float = 0.95) -> dict[str, Any]:
    """The mean of `values` and its `confidence` interval (Student's t; none for one value).

    >>> mean_interval([1.0, 2.0, 3.0])
    {'mean': 2.0, 'low': -0.484, 'high': 4.484, 'n': 3, 'values': [1.0, 2.0, 3.0]}
    """
    from scipy import stats

    n = len(values)
    mean = sum(values) / n if n else None
    low = high = None
    if n > 1:
        sem = float(stats.sem(values))
        if sem > 0:
            lo, hi = stats.t.interval(confidence, n - 1, loc=mean, scale=sem)
            low, high = round(float(lo), 3), round(float(hi), 3)
        else:
            low = high = mean
    return {
        "mean": None if mean is None else round(mean, 3),
        "low": low,
        "high": high,
        "n": n,
        "values": values,
    }


def fidelity_sum(parts: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Live fidelity of several matches together, from each one's `live_fidelity` JSON."""
    if not parts:
        return None
    counts = {k: 0 for k in ("sees", "paired", "original_silent", "imitator_silent")}
    # per situation and per source: [count, kind agreeing, kind+params agreeing]
    by: dict[str, dict[str, list[float]]] = {"by_situation": {}, "by_source": {}}
    for f in parts:
        for k in counts:
            counts[k] += f[k]
        for split, tallies in by.items():
            for name, sit in f.get(split, {}).items():
                t = tallies.setdefault(name, [0, 0.0, 0.0])
                t[0] += sit["count"]
                t[1] += (sit["kind"] or 0) * sit["count"]
                t[2] += (sit["kind_params"] or 0) * sit["count"]

    def share(x: float, n: float) -> float | None:
        return round(x / n, 4) if n else None

    situations = by["by_situation"].values()
    n = sum(t[0] for t in situations)
    return {
        **counts,
        "kind": share(sum(t[1] for t in situations), n),
        "kind_params": share(sum(t[2] for t in situations), n),
        **{
            split: {
                k: {"count": t[0], "kind": share(t[1], t[0]), "kind_params": share(t[2], t[0])}
                for k, t in tallies.items()
            }
            for split, tallies in by.items()
        },
    }


def team_figures(
    summaries: list[dict[str, Any]], team: str, fidelity: list[dict[str, Any]] | None = None
) -> dict[str, Any]:
    """One team's match-level figures over matches (each a pitch summary): goals for and
    against (mean, 95 % interval), action mix (shares of its body commands sent with the match
    under way, pooled and per match with its interval), share of its player-cycles of play_on
    within 1 m of the ball (pooled, and per match with its interval), mean distance to the
    ball, kicks per player (that reached the ball, and kick commands), its kicks toward its own
    goal (from each summary's `own_goal_kicks`, where there is one) and live fidelity from its
    puppets."""
    goals_for, goals_against, near_by_match = [], [], []
    mixes: list[Counter[str]] = []
    own_goal: Counter[str] = Counter()
    mix: Counter[str] = Counter()
    play = near = kicks = kick_commands = 0
    distance = 0.0
    players = 0
    for s in summaries:
        side = s["teams"].index(team)
        goals_for.append(float(s["score"][side]))
        goals_against.append(float(s["score"][1 - side]))
        match_play = match_near = 0
        match_mix: Counter[str] = Counter()
        own_goal.update(s.get("own_goal_kicks", {}).get(team, {}))
        for p in s["players"]:
            if p["team"] != team:
                continue
            players += 1
            # the commands of the waits before kick-off say how long the team waited to start
            played = p["play_commands"]
            match_mix.update({k: v for k, v in played.items() if k in BODY_KINDS})
            match_play += p.get("play_cycles", 0)
            match_near += p.get("near_ball_cycles", 0)
            distance += (p.get("ball_distance_mean") or 0.0) * p.get("play_cycles", 0)
            kicks += p.get("ball_kicks", 0)
            kick_commands += played.get("kick", 0)
        mix.update(match_mix)
        mixes.append(match_mix)
        play += match_play
        near += match_near
        if match_play:
            near_by_match.append(round(match_near / match_play, 4))
    total = sum(mix.values()) or 1
    return {
        "matches": len(summaries),
        "goals_for": mean_interval(goals_for),
        "goals_against": mean_interval(goals_against),
        "mix": {k: round(v / total, 4) for k, v in sorted(mix.items())},
        # each kind's share match by match: the mix moves by several points between matches
        "mix_by_match": {
            k: mean_interval([round(m[k] / (sum(m.values()) or 1), 4) for m in mixes])
            for k in sorted(mix)
        },
        "near_ball_share": round(near / play, 4) if play else None,
        # a long spin beside a ball nobody else reaches fills one match, so the share swings
        # between matches of the same team; the interval says whether a gap is more than that
        "near_ball_by_match": mean_interval(near_by_match),
        "ball_distance_mean": round(distance / play, 3) if play else None,
        "kicks_per_player": round(kicks / players, 3) if players else None,
        "kick_commands_per_player": round(kick_commands / players, 3) if players else None,
        "own_goal_kicks": dict(own_goal) or None,
        "live_fidelity": fidelity_sum(fidelity or []),
    }


_PAIRED: Final = ("goals_for", "goals_against", "near_ball_share", "ball_distance_mean")


def paired_differences(
    pairs: list[tuple[dict[str, Any], dict[str, Any]]], team: str, other: str
) -> dict[str, Any]:
    """Per figure, `team`'s minus `other`'s match by match (mean, 95 % interval): goals for and
    against, each action's share, the share of play within 1 m of the ball and the distance to
    it. `pairs` are (summary of `team`'s match, of `other`'s): matches played alike, so that
    the differences lose the variation the two share and an interval says whether a gap is
    the teams'.

    >>> def match(team, goals): return {"score": [goals, 0], "teams": [team, "X"], "players": []}
    >>> pairs = [(match("A", 2), match("B", 1)), (match("A", 0), match("B", 0))]
    >>> paired_differences(pairs, "A", "B")["goals_for"]["values"]
    [1.0, 0.0]
    """
    diffs: dict[str, list[float]] = {}
    for ours, theirs in pairs:
        f, g = team_figures([ours], team), team_figures([theirs], other)
        values = {k: (_single(f[k]), _single(g[k])) for k in _PAIRED}
        for kind in sorted(set(f["mix"]) | set(g["mix"])):
            values[f"mix.{kind}"] = (f["mix"].get(kind, 0.0), g["mix"].get(kind, 0.0))
        for k, (x, y) in values.items():
            if x is not None and y is not None:
                diffs.setdefault(k, []).append(round(x - y, 4))
    return {k: mean_interval(v) for k, v in sorted(diffs.items())}


def _single(figure: Any) -> float | None:
    # a figure of one match: a goals interval's mean, or a share or distance as it is
    value = figure["mean"] if isinstance(figure, dict) else figure
    return None if value is None else float(value)
