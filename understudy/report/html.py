"""The demo's `report.html`: one self-contained page (inline SVG, and the match player's script
with its matches inline) of what the demo did and measured, drawn with
`understudy.report.drawing`, the same pictures as the service's `/ui`, and the same replay.

`render_report(figures, case, replays)` takes the demo's figures (the `figures.json` object)
and, optionally, a case to draw with its nearest neighbours and matches to replay side by side.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from html import escape
from typing import Any

from understudy.protocol import Command
from understudy.report import drawing
from understudy.report.replay import Replay, embed, player_assets
from understudy.soccer.scene import OBJECT_TYPES, Scene

__all__ = ["CaseFigure", "Neighbourhood", "render_report"]


@dataclass(frozen=True, slots=True)
class CaseFigure:
    """A case to draw: its scene, its action, and a caption."""

    scene: Scene
    action: Command
    caption: str


@dataclass(frozen=True, slots=True)
class Neighbourhood:
    """A test case and its nearest base cases under some weights, with each distance's
    per-type terms (ObjectType order)."""

    query: CaseFigure
    predicted: str
    weights: tuple[float, ...]
    weights_name: str
    neighbours: Sequence[tuple[CaseFigure, float, Sequence[float]]]


CSS = """
body{margin:0;font:14px/1.45 system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;
color:#1f2328;background:#f6f8fa}
header{background:#1f3a5f;color:#fff;padding:14px 28px}header h1{margin:0;font-size:21px}
header p{margin:4px 0 0;color:#c9d6ea}
main{max-width:1200px;margin:0 auto;padding:10px 28px 48px}
h2{font-size:17px;margin:28px 0 8px;border-bottom:1px solid #d8dee4;padding-bottom:4px}
table{border-collapse:collapse;background:#fff;border:1px solid #d8dee4}
th,td{text-align:left;padding:5px 10px;border-bottom:1px solid #d8dee4;vertical-align:middle}
th{background:#eef2f6;font-size:13px}td.num,th.num{text-align:right;
font-variant-numeric:tabular-nums}
.card{background:#fff;border:1px solid #d8dee4;border-radius:8px;padding:10px 12px}
.grid{display:flex;flex-wrap:wrap;gap:14px;align-items:flex-start}
.muted{color:#59636e}code{background:#eef2f6;padding:1px 4px;border-radius:4px;font-size:12.5px}
.big{font-size:20px;font-weight:600}svg{display:block}
"""


def _num(v: Any, fmt: str = "{:.4f}") -> str:
    return "–" if v is None else fmt.format(v)


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], numeric: set[int]) -> str:
    h = "".join(
        f'<th class="{"num" if i in numeric else ""}">{escape(c)}</th>' for i, c in enumerate(head)
    )
    body = "".join(
        "<tr>"
        + "".join(f'<td class="{"num" if i in numeric else ""}">{c}</td>' for i, c in enumerate(r))
        + "</tr>"
        for r in rows
    )
    return f"<table><tr>{h}</tr>{body}</table>"


def _settings(f: Mapping[str, Any]) -> str:
    s = f.get("settings") or {}
    shown = [
        "players",
        "cycles",
        "play_cycles",
        "population",
        "generations",
        "base",
        "validation",
        "test",
        "k",
        "seed",
        "server",
    ]
    rows = [[escape(k), escape(str(s.get(k)))] for k in shown if k in s]
    split = (f.get("training") or {}).get("split")
    if split:
        rows.append(["split used", escape(", ".join(f"{k} {v}" for k, v in split.items()))])
    return _table(["setting", "value"], rows, set())


def _record(f: Mapping[str, Any]) -> str:
    r = f.get("record") or {}
    cbs = f.get("case_bases") or {}
    score = r.get("score") or ["?", "?"]
    teams = r.get("teams") or ["?", "?"]
    cards = "".join(
        f'<div class="card"><b>{escape(name)}</b> <span class="muted">{c["cases"]:,} cases from '
        f"{c['logs']} logs</span>{drawing.action_mix_svg(c['kinds'], width=340)}</div>"
        for name, c in cbs.items()
    )
    return (
        f'<h2>1 · The recorded match</h2><p><span class="big">{escape(str(teams[0]))} '
        f'{score[0]} – {score[1]} {escape(str(teams[1]))}</span> <span class="muted">after '
        f"{r.get('cycles', '?')} cycles; {r.get('logs', 0)} player logs written by the "
        f'record proxy</span></p><div class="grid">{cards}</div>'
    )


def _training(f: Mapping[str, Any]) -> str:
    t = f.get("training") or {}
    if not t:
        return ""
    weights = f.get("weights") or {}
    cards = "".join(
        f'<div class="card"><b>{escape(n)}</b>{drawing.weights_svg(w, width=300)}</div>'
        for n, w in weights.items()
    )
    curve = drawing.fitness_svg(
        t.get("best_per_generation") or [],
        t.get("mean_per_generation") or None,
        generations=t.get("generations"),
        width=520,
        height=240,
    )
    return (
        f"<h2>2 · Learning the weights</h2><p>Trainer job <code>{escape(str(t.get('job')))}"
        f"</code>: {t.get('generations')} generations in {_num(t.get('elapsed_s'), '{:.2f}')}"
        f" s, best validation global F {_num(t.get('validation_fitness'))}.</p>"
        f'<div class="grid"><div class="card">{curve}</div>{cards}</div>'
    )


def _evaluation(f: Mapping[str, Any]) -> str:
    ev = f.get("evaluation") or {}
    if not ev:
        return ""
    kinds = sorted({k for m in ev.values() for k in m.get("per_action", {})})
    rows = [
        [
            f"<b>{escape(n)}</b>",
            _num(m["accuracy"]),
            _num(m["global_f"]),
            *(_num(m["per_action"].get(k, {}).get("f1")) for k in kinds),
        ]
        for n, m in ev.items()
    ]
    table = _table(
        ["weights", "accuracy", "global F", *(f"F {k}" for k in kinds)],
        rows,
        set(range(1, 3 + len(kinds))),
    )
    first = next(iter(ev.values()))
    compare = drawing.grouped_bars_svg(
        ["accuracy", "global F"],
        [(n, [m["accuracy"], m["global_f"]]) for n, m in ev.items()],
        width=340,
        label="accuracy and global F per weight set",
        percent=True,
    )
    details = "".join(
        f'<div class="card"><b>{escape(n)}</b>{drawing.confusion_svg(m["confusion"])}'
        f"{drawing.prf_svg(m['per_action'], width=300)}</div>"
        for n, m in ev.items()
    )
    return (
        f'<h2>3 · Equal, expert and learned weights</h2><p class="muted">The same '
        f"{first.get('base_size')} base cases (from the watched team's logs) and "
        f"{first.get('test_size')} test cases (from the other team's), k = "
        f"{(f.get('settings') or {}).get('k', 1)}; global F is the mean of the per-action "
        f"F-measures, so a rare kick counts as much as a frequent dash.</p>"
        f'<div class="grid">{table}<div class="card">{compare}</div></div>'
        f'<p class="muted">Confusion matrices (rows: what the player did; columns: what the '
        f"imitator chose) and precision / recall / F per action:</p>"
        f'<div class="grid">{details}</div>'
    )


def _case(n: Neighbourhood | None) -> str:
    if n is None:
        return ""
    scale = max([d for _, d, _ in n.neighbours] + [1e-9])
    rows = []
    for i, (c, d, terms) in enumerate(n.neighbours, 1):
        parts = ", ".join(
            f"{t.label} {w * x:.3f}"
            for t, w, x in zip(OBJECT_TYPES, n.weights, terms, strict=True)
            if w * x > 0
        )
        rows.append(
            f'<div class="card">{drawing.case_svg(c.scene, c.action, width=300, height=250, legend=False, title=f"#{i} · {c.caption}")}'  # noqa: E501
            f"<div>distance <b>{d:.4f}</b></div>"
            f"{drawing.breakdown_svg(terms, n.weights, scale=scale, width=280)}"
            f'<div class="muted" style="font-size:11.5px;max-width:290px">{escape(parts)}'
            "</div></div>"
        )
    q = n.query
    return (
        f"<h2>4 · A case and its nearest neighbours</h2><p>A test case as the player saw "
        f"it ({escape(q.caption)}): it did <code>{escape(q.action.text())}</code>; its "
        f"{len(n.neighbours)} nearest base cases under the <b>{escape(n.weights_name)}</b> "
        f"weights choose <code>{escape(n.predicted)}</code>. Each bar splits a distance "
        f"into its parts, weight × term per object type.</p>"
        f'<div class="grid"><div class="card" id="case" data-objects="{len(q.scene.objects)}">'
        f"{drawing.case_svg(q.scene, q.action)}</div>"
        f'</div><div class="grid" style="margin-top:14px">{"".join(rows)}</div>'
    )


def _imitation(f: Mapping[str, Any]) -> str:
    im = f.get("imitation") or {}
    if not im:
        return ""
    score = im.get("score") or ["?", "?"]
    teams = im.get("teams") or ["?", "?"]
    q = im.get("imitators") or {}
    sh = im.get("shadow") or {}
    mix = im.get("mix") or {}
    kinds = sorted({k for m in mix.values() for k in m})
    series = []
    for team, m in mix.items():
        total = sum(m.values()) or 1
        series.append((team, [m.get(k, 0) / total for k in kinds]))
    mix_svg = (
        drawing.grouped_bars_svg(
            kinds, series, width=340, percent=True, label="share of each action kind"
        )
        if kinds
        else ""
    )
    per_player = _table(
        ["player", "scored sees", "accuracy", "global F"],
        [
            [str(p["unum"]), f"{p['scored']:,}", _num(p["accuracy"]), _num(p["global_f"])]
            for p in sh.get("per_player") or []
        ],
        {1, 2, 3},
    )
    return (
        f"<h2>5 · The imitators against the original team</h2>"
        f"{_fidelity(im.get('live_fidelity'))}"
        f'<p><span class="big">{escape(str(teams[0]))} {score[0]} – {score[1]} '
        f'{escape(str(teams[1]))}</span> <span class="muted">after {im.get("cycles", "?")} '
        f"cycles</span></p><p>The imitators answered {q.get('sees', 0):,} sees with "
        f"{q.get('queries', 0):,} retrieval queries (slowest player: p50 "
        f"{_num(q.get('p50_ms_max'), '{:.1f}')} ms, p99 {_num(q.get('p99_ms_max'), '{:.1f}')}"
        f" ms); {q.get('deadline_misses', 0)} deadline misses, {q.get('fallbacks', 0)} "
        f"fallbacks. Shadowing the original team, the imitator chose what the real player did"
        f" in <b>{_num(sh.get('accuracy'), '{:.1%}')}</b> of {sh.get('scored', 0):,} scored "
        f"sees (mean global F {_num(sh.get('global_f_mean'))}).</p>"
        f'<div class="grid">{per_player}<div class="card"><div class="muted">action mix'
        f"</div>{mix_svg}</div></div>"
    )


def _fidelity(lf: Mapping[str, Any] | None) -> str:
    if not lf:
        return ""
    parts = [*(lf.get("by_situation") or {}).items()]
    sources = {"retrieved": "answered by retrieval", "fallback": "the safe command (no answer)"}
    parts += [(sources.get(k, k), v) for k, v in (lf.get("by_source") or {}).items()]
    rows = [
        [escape(k.replace("_", " ")), f"{v['count']:,}", _num(v["kind"]), _num(v["kind_params"])]
        for k, v in parts
    ]
    table = _table(["situation, or answer", "sees", "kind", "kind and parameters"], rows, {1, 2, 3})
    return (
        f"<p>Live fidelity: each imitator had the built-in Krislet as its puppet, fed the very "
        f"messages the imitator got; on {lf.get('paired', 0):,} of the imitators' own sees the "
        f"two commands were of the same kind in <b>{_num(lf.get('kind'), '{:.1%}')}</b>, of "
        f"the same kind and effect (turn within 1°, power within 10 %, direction within 5°) "
        f"in <b>{_num(lf.get('kind_params'), '{:.1%}')}</b> ({lf.get('original_silent', 0):,}"
        f" sees the original left unanswered are not scored).</p>{table}"
    )


def _goals(g: Mapping[str, Any]) -> str:
    if g.get("low") is None:
        return _num(g.get("mean"), "{:.2f}")
    return f"{g['mean']:.2f} [{g['low']:.2f}, {g['high']:.2f}]"


def _near_ball(t: Mapping[str, Any]) -> str:
    share = _num(t.get("near_ball_share"), "{:.1%}")
    m = t.get("near_ball_by_match") or {}
    if m.get("low") is None:
        return share
    return f"{share} [{max(m['low'], 0.0):.1%}, {m['high']:.1%}]"


def _match_level(f: Mapping[str, Any]) -> str:
    ml = f.get("match_level") or {}
    teams = [ml[k] for k in ("imitators", "original") if k in ml]
    if not teams:
        return ""
    kinds = sorted({k for t in teams for k in t.get("mix") or {}})
    rows = []
    for t in teams:
        lf = t.get("live_fidelity") or {}
        rows.append(
            [
                escape(str(t.get("team"))),
                _goals(t["goals_for"]),
                _goals(t["goals_against"]),
                *(_num((t.get("mix") or {}).get(k, 0.0), "{:.1%}") for k in kinds),
                _near_ball(t),
                _num(t.get("ball_distance_mean"), "{:.1f}"),
                _num(t.get("kicks_per_player"), "{:.2f}"),
                _num(lf.get("kind"), "{:.1%}") if lf else "–",
                _num(lf.get("kind_params"), "{:.1%}") if lf else "–",
            ]
        )
    head = [
        "team",
        "goals for (95 % interval)",
        "goals against",
        *kinds,
        "within 1 m of the ball (per match, 95 % interval)",
        "distance to the ball (m)",
        "kicks per player",
        "live fidelity: kind",
        "kind and parameters",
    ]
    return (
        f"<h2>6 · Match level: both teams against {escape(str(ml.get('opponent')))}</h2>"
        f'<p class="muted">{ml.get("matches")} fast matches of {ml.get("cycles")} cycles for '
        "each team on the pitch (movement noise on, the agents' seeds differing from match to "
        "match); goals with the mean and Student's t 95 % interval, the action mix as shares "
        "of body commands, play near the ball from the pitch's true positions during play_on."
        f"</p>{_table(head, rows, set(range(1, len(head))))}"
    )


def _replays(replays: Sequence[tuple[str, Replay]]) -> str:
    if not replays:
        return ""
    return (
        '<h2>Replays</h2><p class="muted">The first fast match of each team against the same'
        " opponent, side by side at the same cycle: each player's command that cycle and, for the"
        " imitators, their puppet's (the original Krislet's) answer to the same see, marked"
        f" \u2260 where they do not agree.</p>{embed(replays, 'matches')}"
    )


def render_report(
    figures: Mapping[str, Any],
    case: Neighbourhood | None = None,
    replays: Sequence[tuple[str, Replay]] = (),
) -> str:
    """The whole report page (`replays`: label and replay, shown side by side)."""
    wall = figures.get("wall_s")
    files = "".join(f"<li><code>{escape(p)}</code></li>" for p in figures.get("files") or [])
    return (
        '<!doctype html><html lang="en"><head><meta charset="utf-8"><title>Understudy demo '
        f'report</title><link rel="icon" href="data:,"><style>{CSS}</style>'
        f"{player_assets() if replays else ''}</head><body>"
        "<header><h1>Understudy · demo report</h1><p>Watch a player, learn how much each kind of"
        " object matters to it, and play in its place (case-based imitation, Floyd, Esfandiari "
        f"&amp; Lam 2008). Ran in {_num(wall, '{:.0f}')} s on "
        f"{escape(str((figures.get('settings') or {}).get('where', 'the practice pitch')))}."
        f"</p></header><main><h2>Settings</h2>{_settings(figures)}{_record(figures)}"
        f"{_training(figures)}{_evaluation(figures)}{_case(case)}{_imitation(figures)}"
        f"{_match_level(figures)}{_replays(replays)}"
        f"<h2>Files</h2><ul>{files}</ul></main></body></html>"
    )
