"""Pictures as SVG: well-formed, one element per scene object, the action drawn."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from understudy.evaluate.offline import load_cases
from understudy.protocol import parse_command, parse_see
from understudy.report.drawing import (
    action_mix_svg,
    breakdown_svg,
    case_svg,
    confusion_svg,
    fitness_svg,
    prf_svg,
    weights_svg,
)
from understudy.soccer.scene import OBJECT_TYPES, ObjectType, Scene, SeenObject

NS = "{http://www.w3.org/2000/svg}"


def _objects(svg: str) -> list[ET.Element]:
    root = ET.fromstring(svg)
    return [e for e in root.iter(f"{NS}g") if "obj" in (e.get("class") or "").split()]


def test_every_object_of_recorded_cases_is_drawn_once(pitch_logs: list[Path]) -> None:
    cases, _ = load_cases(pitch_logs[:1])
    for c in cases[::23]:
        drawn = _objects(case_svg(c.scene, c.action))
        assert len(drawn) == len(c.scene.objects)
        by_type = {t.label: 0 for t in OBJECT_TYPES}
        for e in drawn:
            by_type[e.get("data-type") or ""] += 1
        assert by_type == {t.label: n for t, n in c.scene.counts().items()}


def test_close_and_direction_only_objects_are_drawn() -> None:
    s = parse_see("(see 5 ((B) 0.5 170) ((P) 1 -120) ((f c) 20) ((l b) 30 -80) ((g r) 40 3))", "A")
    svg = case_svg(s, parse_command("(turn 45)"))
    assert len(_objects(svg)) == 5
    assert "(turn 45.0)" in svg
    assert 'class="view-cone"' in svg


def test_each_action_draws_its_mark() -> None:
    s = parse_see("(see 0 ((b) 10 0))", "A")
    plain = case_svg(s)
    for text, mark in (
        ("(dash 80)", "<polygon"),
        ("(kick 50 -30)", "<polygon"),
        ("(turn -60)", "<path"),
    ):
        drawn = case_svg(s, parse_command(text))
        assert drawn.count(mark) > plain.count(mark), text


def test_an_empty_scene_still_draws() -> None:
    svg = case_svg(Scene(0, ()))
    assert _objects(svg) == []
    assert "nothing in view" in svg


players = st.builds(
    SeenObject,
    type=st.sampled_from([t for t in ObjectType if t.is_player] + [ObjectType.BALL]),
    name=st.just("p"),
    distance=st.one_of(st.none(), st.floats(0, 120)),
    direction=st.floats(-180, 180),
    unum=st.one_of(st.none(), st.integers(1, 11)),
    team=st.one_of(st.none(), st.just('A<&"')),
    dist_change=st.none(),
    dir_change=st.none(),
    body_dir=st.one_of(st.none(), st.floats(-180, 180)),
    head_dir=st.none(),
    goalie=st.booleans(),
    close=st.booleans(),
    point_dir=st.none(),
    flag=st.none(),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(players, max_size=25))
def test_any_scene_gives_well_formed_svg_with_one_mark_per_object(
    objects: list[SeenObject],
) -> None:
    scene = Scene(1, tuple(objects))
    assert len(_objects(case_svg(scene, parse_command("(dash -40)")))) == len(objects)


def test_charts_are_well_formed() -> None:
    per_action = {
        "dash": {"precision": 0.8, "recall": 0.9, "f1": 0.85},
        "kick": {"precision": 0.0, "recall": 0.0, "f1": 0.0},
    }
    confusion = {"dash": {"dash": 9, "kick": 1}, "kick": {"dash": 2, "kick": 0}}
    charts = [
        action_mix_svg({"dash": 10, "kick": 1}),
        action_mix_svg({}),
        weights_svg({"ball": 0.5, "flag": 0.5}),
        breakdown_svg([0.1] * 7, [1 / 7] * 7, scale=0.2),
        prf_svg(per_action),
        confusion_svg(confusion),
        fitness_svg([0.5, 0.6, 0.6], [0.4, 0.5, 0.55], generations=10),
        fitness_svg([]),
    ]
    for svg in charts:
        ET.fromstring(svg)
    root = ET.fromstring(confusion_svg(confusion))
    assert len([e for e in root.iter(f"{NS}rect") if e.get("class") == "cell"]) == 4
