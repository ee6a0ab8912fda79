"""Pictures as SVG text: a case drawn on the pitch (the paper's Figure 1) and the charts that go
with it (action mixes, weight sets, per-type distance breakdowns, fitness curves, confusion
matrices, per-action precision/recall/F).

Pure functions from values to strings, so the retrieval service's `/ui` pages and the demo's
`report.html` draw the same pictures without a plotting library. Every drawn object of a scene is
one element of class `obj` (with `data-type`), so a test or a browser can count them.

The case view is egocentric, as the player saw it: the viewer at the bottom centre, its head
facing up, the view cone (90° in normal view width) as a wedge; server directions grow
clockwise, so an object at direction +30° is drawn 30° to the right of straight ahead.

>>> from understudy.protocol import parse_see, parse_command
>>> s = parse_see('(see 0 ((b) 10 0) ((f c) 20 -30) ((p "A" 2) 5 10))', 'A')
>>> svg = case_svg(s, parse_command('(dash 80)'))
>>> svg.count('class="obj ')
3
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from html import escape

from understudy.protocol import Command
from understudy.soccer.scene import OBJECT_TYPES, ObjectType, Scene, SeenObject

__all__ = [
    "TYPE_COLOURS",
    "action_mix_svg",
    "breakdown_svg",
    "case_svg",
    "confusion_svg",
    "fitness_svg",
    "grouped_bars_svg",
    "prf_svg",
    "weights_svg",
]

TYPE_COLOURS: dict[ObjectType, str] = {
    ObjectType.BALL: "#f28e2b",
    ObjectType.GOAL: "#d4a100",
    ObjectType.FLAG: "#6b6b6b",
    ObjectType.LINE: "#2f2f2f",
    ObjectType.TEAMMATE: "#2c6fbb",
    ObjectType.OPPONENT: "#d62728",
    ObjectType.UNKNOWN: "#9467bd",
}
ACTION_COLOURS: dict[str, str] = {
    "dash": "#4e79a7", "turn": "#59a14f", "kick": "#e15759", "move": "#bab0ac",
    "turn_neck": "#76b7b2", "catch": "#edc948", "say": "#b07aa1",
}  # fmt: skip
SERIES = ("#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#b07aa1")
FONT = 'font-family="system-ui, -apple-system, Segoe UI, Helvetica, Arial, sans-serif"'


def _f(v: float) -> str:
    return f"{v:.1f}"


def _svg(width: float, height: float, body: list[str], label: str) -> str:
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {_f(width)} {_f(height)}" '
        f'width="{_f(width)}" height="{_f(height)}" role="img" aria-label="{escape(label)}" '
        f'{FONT} font-size="11">' + "".join(body) + "</svg>"
    )


def action_colour(kind: str) -> str:
    """A stable colour per action kind (unlisted kinds grey)."""
    return ACTION_COLOURS.get(kind, "#999999")


# -- the case view ----------------------------------------------------------------------------


def _nice_step(extent: float) -> float:
    for step in (2.0, 5.0, 10.0, 20.0, 25.0):
        if extent / step <= 6:
            return step
    return 50.0


def _describe(o: SeenObject) -> str:
    who = o.name
    if o.type.is_player:
        who = "player" if o.team is None else f'"{o.team}"' + (f" {o.unum}" if o.unum else "")
        who += " goalie" if o.goalie else ""
    where = f"{o.distance:g} m" if o.distance is not None else "distance unknown"
    return f"{o.type.label} {who}: {where} at {o.direction:g}°"


def _arrow(x0: float, y0: float, x1: float, y1: float, colour: str, width: float) -> str:
    """A line with a filled head at (x1, y1)."""
    dx, dy = x1 - x0, y1 - y0
    n = math.hypot(dx, dy) or 1.0
    ux, uy = dx / n, dy / n
    head = 9.0
    bx, by = x1 - ux * head, y1 - uy * head
    px, py = -uy * head * 0.5, ux * head * 0.5
    return (
        f'<line x1="{_f(x0)}" y1="{_f(y0)}" x2="{_f(bx)}" y2="{_f(by)}" stroke="{colour}" '
        f'stroke-width="{width}" stroke-linecap="round"/>'
        f'<polygon points="{_f(x1)},{_f(y1)} {_f(bx + px)},{_f(by + py)} '
        f'{_f(bx - px)},{_f(by - py)}" fill="{colour}"/>'
    )


def _action_marks(action: Command, cx: float, cy: float, reach: float) -> list[str]:
    """The action from the viewer: dash an arrow along the body (length ∝ power), turn an arc
    (its moment in degrees, clockwise positive), kick an arrow in the kick direction."""
    colour = "#111111"
    nums = action.numbers
    out: list[str] = []
    if action.kind == "dash" and nums:
        power = max(-100.0, min(100.0, nums[0]))
        angle = math.radians(nums[1]) if len(nums) > 1 else 0.0
        length = max(14.0, reach * abs(power) / 100.0) * (1 if power >= 0 else -1)
        out.append(
            _arrow(
                cx, cy, cx + length * math.sin(angle), cy - length * math.cos(angle), colour, 3.0
            )
        )
    elif action.kind == "kick" and len(nums) >= 2:
        power = max(0.0, min(100.0, nums[0]))
        a = math.radians(nums[1])
        length = max(14.0, reach * power / 100.0)
        out.append(
            _arrow(
                cx,
                cy,
                cx + length * math.sin(a),
                cy - length * math.cos(a),
                TYPE_COLOURS[ObjectType.BALL],
                3.0,
            )
        )
    elif action.kind in ("turn", "turn_neck") and nums:
        moment = max(-180.0, min(180.0, nums[0]))
        r = 30.0
        end = math.radians(moment)
        x1, y1 = cx + r * math.sin(end), cy - r * math.cos(end)
        large = 1 if abs(moment) > 180 else 0
        sweep = 1 if moment >= 0 else 0
        out.append(
            f'<path d="M {_f(cx)} {_f(cy - r)} A {r} {r} 0 {large} {sweep} {_f(x1)} '
            f'{_f(y1)}" fill="none" stroke="{colour}" stroke-width="3"/>'
        )
        # the head points along the arc's tangent at its end
        t = 1.0 if moment >= 0 else -1.0
        tx, ty = math.cos(end) * t, math.sin(end) * t
        out.append(_arrow(x1 - tx * 6, y1 - ty * 6, x1 + tx * 4, y1 + ty * 4, colour, 3.0))
    return out


def _object_mark(o: SeenObject, x: float, y: float, direction_only: bool) -> str:
    colour = TYPE_COLOURS[o.type]
    title = f"<title>{escape(_describe(o))}</title>"
    attrs = (
        f'class="obj obj-{o.type.label}" data-type="{o.type.label}" data-name="{escape(o.name)}"'
    )
    hollow = direction_only or o.close
    fill = "white" if hollow else colour
    dash = ' stroke-dasharray="2 2"' if direction_only else ""
    if o.type is ObjectType.BALL:
        shape = (
            f'<circle cx="{_f(x)}" cy="{_f(y)}" r="6" fill="{fill}" stroke="#000" '
            f'stroke-width="1.2"{dash}/>'
        )
    elif o.type is ObjectType.GOAL:
        shape = (
            f'<rect x="{_f(x - 8)}" y="{_f(y - 4)}" width="16" height="8" fill="{fill}" '
            f'stroke="#5c4600" stroke-width="1"{dash}/>'
        )
    elif o.type is ObjectType.FLAG:
        shape = (
            f'<polygon points="{_f(x)},{_f(y - 5)} {_f(x + 4.5)},{_f(y + 3.5)} '
            f'{_f(x - 4.5)},{_f(y + 3.5)}" fill="{fill}" stroke="{colour}" '
            f'stroke-width="1"{dash}/>'
        )
    elif o.type is ObjectType.LINE:
        # the server gives a line's distance along the line of sight to where it crosses it,
        # and the angle between the two: the crossing is straight ahead, the line runs through it
        a = math.radians(o.direction)
        ux, uy = math.sin(a) * 2000, -math.cos(a) * 2000
        shape = (
            f'<line x1="{_f(x - ux)}" y1="{_f(y - uy)}" x2="{_f(x + ux)}" y2="{_f(y + uy)}" '
            f'stroke="{colour}" stroke-width="2.5" stroke-opacity="0.75"{dash}/>'
            f'<rect x="{_f(x - 4)}" y="{_f(y - 4)}" width="8" height="8" fill="{fill}" '
            f'stroke="{colour}" stroke-width="1"/>'
        )
    else:
        shape = (
            f'<circle cx="{_f(x)}" cy="{_f(y)}" r="7" fill="{fill}" stroke="{colour}" '
            f'stroke-width="2"{dash}/>'
        )
        if o.goalie:
            shape += (
                f'<circle cx="{_f(x)}" cy="{_f(y)}" r="10" fill="none" '
                f'stroke="{colour}" stroke-width="1"/>'
            )
        if o.body_dir is not None and math.isfinite(o.body_dir):
            a = math.radians(o.body_dir)
            shape += (
                f'<line x1="{_f(x)}" y1="{_f(y)}" x2="{_f(x + 11 * math.sin(a))}" '
                f'y2="{_f(y - 11 * math.cos(a))}" stroke="{colour}" stroke-width="1.5"/>'
            )
        label = str(o.unum) if o.unum is not None else ("?" if o.type is ObjectType.UNKNOWN else "")
        if label:
            text_colour = colour if hollow else "white"
            shape += (
                f'<text x="{_f(x)}" y="{_f(y + 3.5)}" text-anchor="middle" '
                f'font-size="9" font-weight="bold" fill="{text_colour}">{label}</text>'
            )
    return f"<g {attrs}>{title}{shape}</g>"


def case_svg(
    scene: Scene,
    action: Command | None = None,
    *,
    width: float = 520,
    height: float = 420,
    view_angle: float = 90.0,
    title: str | None = None,
    legend: bool = True,
) -> str:
    """A scene as the viewer saw it, every object by type, and the action as an arrow."""
    top = 26.0 if legend else 8.0
    caption = 34.0
    cx, cy = width / 2, height - caption - 42.0
    ranged = [o for o in scene.objects if o.distance is not None and o.type is not ObjectType.LINE]
    xs = [o.distance * math.sin(math.radians(o.direction)) for o in ranged if o.distance]
    ys = [o.distance * math.cos(math.radians(o.direction)) for o in ranged if o.distance]
    ahead = max([10.0, *ys]) * 1.06
    side = max([5.0, *(abs(x) for x in xs)]) * 1.06
    behind = max([1.0, *(-y for y in ys)]) * 1.1
    scale = min((cy - top - 6) / ahead, (width / 2 - 14) / side, 36.0 / behind)
    reach = min(cy - top, width / 2) * 0.42  # a full-power dash's arrow

    def at(r: float, direction: float) -> tuple[float, float]:
        a = math.radians(direction)
        return cx + r * scale * math.sin(a), cy - r * scale * math.cos(a)

    body = [f'<rect x="0" y="0" width="{_f(width)}" height="{_f(height)}" rx="6" fill="#e4f0df"/>']
    # the view cone, clipped to the panel
    far = 2 * max(width, height) / scale
    half = view_angle / 2
    (lx, ly), (rx, ry) = at(far, -half), at(far, half)
    body.append(
        f'<clipPath id="panel-clip"><rect x="0" y="{_f(top)}" width="{_f(width)}" '
        f'height="{_f(height - top - caption)}"/></clipPath>'
    )
    body.append('<g clip-path="url(#panel-clip)">')
    body.append(
        f'<polygon class="view-cone" points="{_f(cx)},{_f(cy)} {_f(lx)},{_f(ly)} '
        f'{_f(rx)},{_f(ry)}" fill="#fff7c2" fill-opacity="0.85" stroke="#c9b44c" '
        'stroke-width="1"/>'
    )
    step = _nice_step(ahead)
    r = step
    while r * scale < max(width, height):
        body.append(
            f'<circle cx="{_f(cx)}" cy="{_f(cy)}" r="{_f(r * scale)}" fill="none" '
            'stroke="#9cb894" stroke-width="0.6" stroke-dasharray="3 4"/>'
        )
        tx, ty = at(r, -half)
        if ty > top + 8 and tx > 4:
            body.append(
                f'<text x="{_f(tx - 4)}" y="{_f(ty + 3)}" fill="#6f8c68" '
                f'text-anchor="end" font-size="9">{r:g} m</text>'
            )
        r += step
    body.append("</g>")
    # the viewer: a dark disc with its nose pointing where its head faces
    body.append(
        f'<g class="viewer"><title>the viewer (head facing up)</title>'
        f'<circle cx="{_f(cx)}" cy="{_f(cy)}" r="7" fill="#111"/>'
        f'<polygon points="{_f(cx)},{_f(cy - 13)} {_f(cx - 4)},{_f(cy - 5)} '
        f'{_f(cx + 4)},{_f(cy - 5)}" fill="#111"/></g>'
    )
    marks = []
    for o in scene.objects:
        if o.type is ObjectType.LINE:
            x, y = at((cy - top - 10) / scale if o.distance is None else o.distance, 0.0)
            marks.append(_object_mark(o, x, y, o.distance is None))
        elif o.distance is None:
            # direction only (low view quality): on the cone's rim, hollow and dashed
            x, y = at((cy - top - 10) / scale, o.direction)
            marks.append(_object_mark(o, x, y, True))
        else:
            x, y = at(o.distance, o.direction)
            marks.append(_object_mark(o, x, y, False))
    # players and the ball on top of flags and lines
    order = {ObjectType.LINE: 0, ObjectType.FLAG: 1, ObjectType.GOAL: 2}
    paired = sorted(zip(scene.objects, marks, strict=True), key=lambda p: order.get(p[0].type, 3))
    body.extend(m for _, m in paired)
    if action is not None:
        body.extend(_action_marks(action, cx, cy, reach))
    if legend:
        x = 8.0
        for t in OBJECT_TYPES:
            body.append(
                f'<rect x="{_f(x)}" y="8" width="10" height="10" rx="2" fill="{TYPE_COLOURS[t]}"/>'
            )
            body.append(f'<text x="{_f(x + 13)}" y="17" fill="#333">{t.label}</text>')
            x += 16 + 6.2 * len(t.label) + 8
    what = title if title is not None else f"see at time {scene.time}"
    if action is not None:
        what += f" → {action.text()}"
    counts = scene.counts()
    seen = ", ".join(f"{n} {t.label}" for t, n in counts.items() if n)
    body.append(
        f'<text x="8" y="{_f(height - 20)}" fill="#222" font-size="12">{escape(what)}</text>'
    )
    body.append(
        f'<text x="8" y="{_f(height - 6)}" fill="#666" font-size="10">'
        f"{escape(seen or 'nothing in view')}</text>"
    )
    return _svg(width, height, body, what)


# -- charts -----------------------------------------------------------------------------------


def _hbars(
    rows: Sequence[tuple[str, float, str, str]],
    *,
    width: float,
    vmax: float,
    label: str,
    label_width: float = 78,
) -> str:
    """Horizontal bars: (label, value, colour, value text) per row."""
    row_h, pad = 20.0, 6.0
    height = pad * 2 + row_h * max(1, len(rows))
    bar_w = width - label_width - 92
    body = []
    for i, (name, v, colour, text) in enumerate(rows):
        y = pad + i * row_h
        w = 0.0 if vmax <= 0 else max(0.0, v) / vmax * bar_w
        body.append(
            f'<text x="{_f(label_width - 6)}" y="{_f(y + 14)}" text-anchor="end" '
            f'fill="#333">{escape(name)}</text>'
        )
        body.append(
            f'<rect x="{_f(label_width)}" y="{_f(y + 3)}" width="{_f(bar_w)}" '
            'height="14" fill="#f1f1f1"/>'
        )
        body.append(
            f'<rect class="bar" x="{_f(label_width)}" y="{_f(y + 3)}" width="{_f(w)}" '
            f'height="14" fill="{colour}"><title>{escape(name)}: {escape(text)}</title>'
            "</rect>"
        )
        body.append(
            f'<text x="{_f(label_width + bar_w + 6)}" y="{_f(y + 14)}" '
            f'fill="#333">{escape(text)}</text>'
        )
    return _svg(width, height, body, label)


def action_mix_svg(kinds: Mapping[str, int], *, width: float = 360) -> str:
    """Cases per action kind, most frequent first, with their share."""
    total = sum(kinds.values())
    rows = [
        (k, float(n), action_colour(k), f"{n:,} ({n / total:.1%})" if total else "0")
        for k, n in sorted(kinds.items(), key=lambda kv: (-kv[1], kv[0]))
    ]
    return _hbars(
        rows, width=width, vmax=float(max(kinds.values(), default=0)), label="cases per action kind"
    )


def weights_svg(weights: Mapping[str, float], *, width: float = 360) -> str:
    """A weight set as one bar per object type (ObjectType order)."""
    rows = [
        (
            t.label,
            float(weights.get(t.label, 0.0)),
            TYPE_COLOURS[t],
            f"{weights.get(t.label, 0.0):.3f}",
        )
        for t in OBJECT_TYPES
    ]
    vmax = max([v for _, v, _, _ in rows] + [1e-9])
    return _hbars(rows, width=width, vmax=vmax, label="weight per object type")


def breakdown_svg(
    terms: Sequence[float], weights: Sequence[float], *, scale: float, width: float = 240
) -> str:
    """One distance as a stacked bar of its per-type parts w_t·D_t (ObjectType order); `scale`
    is the distance that fills the bar, so neighbours drawn with the same scale compare."""
    height = 16.0
    body = [f'<rect x="0" y="2" width="{_f(width)}" height="12" fill="#f1f1f1"/>']
    x = 0.0
    for t, d, w in zip(OBJECT_TYPES, terms, weights, strict=True):
        part = d * w
        if part <= 0:
            continue
        seg = part / scale * width if scale > 0 else 0.0
        body.append(
            f'<rect class="part" data-type="{t.label}" x="{_f(x)}" y="2" '
            f'width="{_f(seg)}" height="12" fill="{TYPE_COLOURS[t]}"><title>'
            f"{t.label}: {w:.3f} × {d:.3f} = {part:.4f}</title></rect>"
        )
        x += seg
    return _svg(width, height, body, "the distance's parts by object type")


def grouped_bars_svg(
    groups: Sequence[str],
    series: Sequence[tuple[str, Sequence[float]]],
    *,
    width: float = 420,
    height: float = 220,
    vmax: float = 1.0,
    label: str = "",
    percent: bool = False,
) -> str:
    """Vertical bars: for each group one bar per series, a legend, a 0..vmax axis."""
    left, right, top, bottom = 36.0, 8.0, 26.0, 24.0
    plot_w, plot_h = width - left - right, height - top - bottom
    body = []
    for i in range(5):
        v = vmax * i / 4
        y = top + plot_h - plot_h * i / 4
        body.append(
            f'<line x1="{_f(left)}" y1="{_f(y)}" x2="{_f(width - right)}" y2="{_f(y)}" '
            'stroke="#e3e3e3"/>'
        )
        text = f"{v:.0%}" if percent else f"{v:g}"
        body.append(
            f'<text x="{_f(left - 4)}" y="{_f(y + 4)}" text-anchor="end" '
            f'fill="#666" font-size="10">{text}</text>'
        )
    gw = plot_w / max(1, len(groups))
    bw = min(28.0, gw * 0.8 / max(1, len(series)))
    for g, name in enumerate(groups):
        x0 = left + g * gw + (gw - bw * len(series)) / 2
        for s, (sname, values) in enumerate(series):
            v = values[g]
            h = 0.0 if vmax <= 0 else max(0.0, min(v, vmax)) / vmax * plot_h
            body.append(
                f'<rect class="bar" x="{_f(x0 + s * bw)}" y="{_f(top + plot_h - h)}" '
                f'width="{_f(bw - 2)}" height="{_f(h)}" fill="{SERIES[s % len(SERIES)]}">'
                f"<title>{escape(name)} {escape(sname)}: {v:.3f}</title></rect>"
            )
        body.append(
            f'<text x="{_f(left + g * gw + gw / 2)}" y="{_f(height - 8)}" '
            f'text-anchor="middle" fill="#333">{escape(name)}</text>'
        )
    x = left
    for s, (sname, _) in enumerate(series):
        body.append(
            f'<rect x="{_f(x)}" y="8" width="10" height="10" '
            f'fill="{SERIES[s % len(SERIES)]}"/><text x="{_f(x + 13)}" y="17" '
            f'fill="#333">{escape(sname)}</text>'
        )
        x += 24 + 6.5 * len(sname)
    return _svg(width, height, body, label)


def prf_svg(per_action: Mapping[str, Mapping[str, float]], *, width: float = 360) -> str:
    """Precision, recall and F per action kind (the metrics' `per_action` JSON)."""
    kinds = list(per_action)
    series = [
        (m, [float(per_action[k][key]) for k in kinds])
        for m, key in (("precision", "precision"), ("recall", "recall"), ("F", "f1"))
    ]
    return grouped_bars_svg(
        kinds, series, width=width, label="precision, recall and F per action", percent=True
    )


def confusion_svg(confusion: Mapping[str, Mapping[str, int]], *, cell: float = 46) -> str:
    """The confusion matrix: actual kinds down, predicted across; each row shaded by its share,
    so the diagonal stands out however rare a kind is."""
    actual = list(confusion)
    # predicted kinds in the rows' order, so the diagonal is the diagonal
    predicted = actual + sorted({p for row in confusion.values() for p in row} - set(actual))
    left, top = 84.0, 52.0
    width = left + cell * len(predicted) + 8
    height = top + cell * len(actual) + 8
    body = [
        f'<text x="{_f(left + cell * len(predicted) / 2)}" y="12" text-anchor="middle" '
        'fill="#555">predicted</text>',
        f'<text x="10" y="{_f(top + cell * len(actual) / 2)}" fill="#555" '
        f'transform="rotate(-90 10 {_f(top + cell * len(actual) / 2)})" '
        'text-anchor="middle">actual</text>',
    ]
    for j, p in enumerate(predicted):
        body.append(
            f'<text x="{_f(left + j * cell + cell / 2)}" y="{_f(top - 8)}" '
            f'text-anchor="middle" fill="#333">{escape(p)}</text>'
        )
    for i, a in enumerate(actual):
        row = confusion[a]
        total = sum(row.values())
        body.append(
            f'<text x="{_f(left - 6)}" y="{_f(top + i * cell + cell / 2 + 4)}" '
            f'text-anchor="end" fill="#333">{escape(a)}</text>'
        )
        for j, p in enumerate(predicted):
            n = int(row.get(p, 0))
            share = n / total if total else 0.0
            base = "44,111,187" if a == p else "214,39,40"
            fill = f"rgba({base},{0.08 + 0.85 * share:.3f})" if n else "#fafafa"
            text = "white" if share > 0.55 else "#222"
            body.append(
                f'<rect class="cell" x="{_f(left + j * cell)}" y="{_f(top + i * cell)}" '
                f'width="{_f(cell - 2)}" height="{_f(cell - 2)}" fill="{fill}">'
                f"<title>actual {escape(a)}, predicted {escape(p)}: {n} "
                f"({share:.1%} of the row)</title></rect>"
            )
            body.append(
                f'<text x="{_f(left + j * cell + cell / 2 - 1)}" '
                f'y="{_f(top + i * cell + cell / 2 + 3)}" text-anchor="middle" '
                f'fill="{text}">{n}</text>'
            )
    return _svg(width, height, body, "confusion matrix")


def fitness_svg(
    best: Sequence[float],
    mean: Sequence[float] | None = None,
    *,
    generations: int | None = None,
    width: float = 420,
    height: float = 220,
) -> str:
    """The GA's best-so-far fitness (and each generation's mean) per generation; the x axis
    runs to `generations` so a job still running shows how far it has come."""
    left, right, top, bottom = 44.0, 10.0, 24.0, 28.0
    plot_w, plot_h = width - left - right, height - top - bottom
    n = max(generations or 0, len(best), 2)
    values = [*best, *(mean or [])]
    lo = min(values, default=0.0)
    hi = max(values, default=1.0)
    if hi - lo < 0.02:
        lo, hi = lo - 0.01, hi + 0.01
    lo, hi = max(0.0, lo - (hi - lo) * 0.08), min(1.0, hi + (hi - lo) * 0.08)

    def pt(i: int, v: float) -> str:
        x = left + plot_w * i / (n - 1)
        y = top + plot_h * (1 - (v - lo) / (hi - lo)) if hi > lo else top + plot_h / 2
        return f"{_f(x)},{_f(y)}"

    body = []
    for i in range(5):
        v = lo + (hi - lo) * i / 4
        y = top + plot_h * (1 - i / 4)
        body.append(
            f'<line x1="{_f(left)}" y1="{_f(y)}" x2="{_f(width - right)}" y2="{_f(y)}" '
            'stroke="#e3e3e3"/><text x="{0}" y="{1}" text-anchor="end" fill="#666" '
            'font-size="10">{2}</text>'.format(_f(left - 4), _f(y + 4), f"{v:.3f}")
        )
    body.append(
        f'<text x="{_f(left + plot_w / 2)}" y="{_f(height - 6)}" text-anchor="middle" '
        f'fill="#555">generation (of {n})</text>'
    )
    if mean:
        points = " ".join(pt(i, v) for i, v in enumerate(mean))
        body.append(
            f'<polyline class="mean" points="{points}" fill="none" '
            'stroke="#f28e2b" stroke-width="1.2" stroke-dasharray="4 3"/>'
        )
    if best:
        points = " ".join(pt(i, v) for i, v in enumerate(best))
        body.append(
            f'<polyline class="best" points="{points}" fill="none" '
            'stroke="#2c6fbb" stroke-width="2"/>'
        )
    body.append(
        '<rect x="50" y="7" width="10" height="3" fill="#2c6fbb"/><text x="64" y="12" '
        'fill="#333">best so far</text>'
    )
    if mean:
        body.append(
            '<rect x="140" y="7" width="10" height="3" fill="#f28e2b"/>'
            '<text x="154" y="12" fill="#333">generation mean</text>'
        )
    if best:
        body.append(
            f'<text x="{_f(width - right)}" y="12" text-anchor="end" fill="#2c6fbb">'
            f"best F {best[-1]:.4f}</text>"
        )
    else:
        body.append(
            f'<text x="{_f(left + plot_w / 2)}" y="{_f(top + plot_h / 2)}" '
            'text-anchor="middle" fill="#888">no generation scored yet</text>'
        )
    return _svg(width, height, body, "GA fitness per generation")
