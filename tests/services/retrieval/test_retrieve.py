"""POST /retrieve and /retrieve/batch answer what the core's k-NN answers."""

from __future__ import annotations

from pathlib import Path

import httpx

from tests.answers import PYRUS_LIKE
from tests.services.retrieval.conftest import Headers, MakeTeam, upload
from tests.sides import from_both_sides, situation
from understudy.cases.pairing import read_cases
from understudy.protocol import parse_see
from understudy.retrieve.index import CaseIndex
from understudy.retrieve.similarity import Matching, PairCost, Similarity
from understudy.retrieve.weights import Weights
from understudy.reuse.adaptation import CaseAttributes
from understudy.reuse.selection import Selection, Vote, select_action
from understudy.soccer.scene import Scene


def _query_cases(small_logs: list[Path]) -> list[tuple[str, str]]:
    cases, summary = read_cases(small_logs[2])
    assert summary.player is not None
    return [(c.see_text, summary.player.team) for c in cases[::40]]


async def test_retrieve_matches_the_core(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    base = [c for p in small_logs[:2] for c in read_cases(p)[0]]
    weights = Weights.of([0.4, 0.18, 0, 0.05, 0.37, 0, 0])
    # the service's similarity (the default), each matching; and the plain pair cost without
    # presence ranking, asked for in the request
    plain = {"pair": PairCost.PLAIN, "presence": False}
    # each vote too: the default (by rank) and the paper's majority
    for matching, extra, vote in [
        (Matching.GREEDY, {}, Vote.RANKED),
        (Matching.OPTIMAL, {}, Vote.MAJORITY),
        (Matching.GREEDY, plain, Vote.MAJORITY),
    ]:
        sim = Similarity(matching=matching, **extra)  # type: ignore[arg-type]
        index = CaseIndex.build([c.scene for c in base], [c.action for c in base], sim)
        for see, team in _query_cases(small_logs)[:5]:
            r = await client.post(
                "/retrieve",
                headers=loaded,
                json={
                    "case_base": "k",
                    "see": see,
                    "team": team,
                    "k": 7,
                    "matching": matching,
                    "weights": list(weights.values),
                    "selection": "mean",
                    **({} if vote is Vote.RANKED else {"vote": str(vote)}),
                    **extra,
                },
            )
            assert r.status_code == 200, r.text
            body = r.json()
            expected = index.knn(parse_see(see, team), weights, 7)
            assert [n["distance"] for n in body["neighbours"]] == [n.distance for n in expected]
            assert [n["kind"] for n in body["neighbours"]] == [
                base[n.index].action.kind for n in expected
            ]
            adapted = CaseAttributes.learn([c.scene for c in base], [c.action for c in base])
            adapt = adapted.adapter(parse_see(see, team))
            action = select_action(expected, index.actions, Selection.MEAN, adapt, vote)
            assert body["action"]["command"] == action.text()
            assert body["case_base_version"] == 1


def _objects(scene: Scene) -> list[dict[str, object]]:
    """A scene's objects as `POST /retrieve` takes them in `scene`."""
    fields = ("dist_change", "dir_change", "body_dir", "head_dir", "team", "unum")
    return [
        {
            "type": o.type.label,
            "name": o.name,
            "distance": o.distance,
            "direction": o.direction,
            "goalie": o.goalie,
            "close": o.close,
            **{f: getattr(o, f) for f in fields if getattr(o, f) is not None},
        }
        for o in scene.objects
    ]


async def test_json_scene_equals_see_text(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    see, team = _query_cases(small_logs)[3]
    scene = parse_see(see, team)
    a = await client.post(
        "/retrieve", headers=loaded, json={"case_base": "k", "see": see, "team": team}
    )
    b = await client.post(
        "/retrieve",
        headers=loaded,
        json={"case_base": "k", "scene": {"time": scene.time, "objects": _objects(scene)}},
    )
    assert a.status_code == b.status_code == 200, (a.text, b.text)
    assert a.json()["neighbours"] == b.json()["neighbours"]
    assert a.json()["action"] == b.json()["action"]


async def test_one_situation_seen_from_either_side_gets_one_answer(
    client: httpx.AsyncClient, loaded: Headers
) -> None:
    for me, ball in [((-20.0, 5.0, 10.0), (-14.0, 6.0)), ((30.0, -10.0, -150.0), (31.0, -10.5))]:
        left, right = from_both_sides(situation(me, ball, [(-10.0, 0.0), (5.0, 5.0)]))
        server_names = parse_see(right, "A")  # as JSON objects, named as the server names them
        bodies = [
            {"see": left, "team": "A", "side": "l"},
            {"see": right, "team": "A", "side": "r"},
            {"scene": {"time": 5, "objects": _objects(server_names)}, "side": "r"},
        ]
        answers = []
        for body in bodies:
            r = await client.post("/retrieve", headers=loaded, json={"case_base": "k", **body})
            assert r.status_code == 200, r.text
            answers.append((r.json()["action"], r.json()["neighbours"]))
        assert answers[0] == answers[1] == answers[2]
        # the same see without its side is another scene: the right-hand player's own goal is
        # then named as the one it attacks
        r = await client.post(
            "/retrieve", headers=loaded, json={"case_base": "k", "see": right, "team": "A"}
        )
        assert r.json()["neighbours"] != answers[0][1]


async def test_batch_answers_each_query(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    queries = _query_cases(small_logs)[:6]
    r = await client.post(
        "/retrieve/batch",
        headers=loaded,
        json={"case_base": "k", "k": 3, "queries": [{"see": s, "team": t} for s, t in queries]},
    )
    assert r.status_code == 200, r.text
    results = r.json()["results"]
    assert len(results) == len(queries)
    for (see, team), res in zip(queries, results, strict=True):
        one = await client.post(
            "/retrieve", headers=loaded, json={"case_base": "k", "see": see, "team": team, "k": 3}
        )
        assert one.json()["neighbours"] == res["neighbours"]


async def test_stored_weight_sets_by_name(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    see, team = _query_cases(small_logs)[1]
    w = [0, 0, 1, 0, 0, 0, 0]
    r = await client.put("/weight-sets/flags", headers=loaded, json={"weights": w})
    assert r.status_code == 200, r.text
    by_name = await client.post(
        "/retrieve",
        headers=loaded,
        json={"case_base": "k", "see": see, "team": team, "weights": "flags"},
    )
    inline = await client.post(
        "/retrieve", headers=loaded, json={"case_base": "k", "see": see, "team": team, "weights": w}
    )
    assert by_name.json()["neighbours"] == inline.json()["neighbours"]
    missing = await client.post(
        "/retrieve",
        headers=loaded,
        json={"case_base": "k", "see": see, "team": team, "weights": "nope"},
    )
    assert missing.status_code == 404 and "nope" in missing.json()["detail"]
    # a weight set changed or deleted through the service is used so at once (it is remembered)
    w2 = [1, 0, 0, 0, 0, 0, 0]
    assert (
        await client.put("/weight-sets/flags", headers=loaded, json={"weights": w2})
    ).status_code == 200
    by_name = await client.post(
        "/retrieve",
        headers=loaded,
        json={"case_base": "k", "see": see, "team": team, "weights": "flags"},
    )
    inline = await client.post(
        "/retrieve",
        headers=loaded,
        json={"case_base": "k", "see": see, "team": team, "weights": w2},
    )
    assert by_name.json()["neighbours"] == inline.json()["neighbours"]
    assert (await client.delete("/weight-sets/flags", headers=loaded)).status_code == 204
    gone = await client.post(
        "/retrieve",
        headers=loaded,
        json={"case_base": "k", "see": see, "team": team, "weights": "flags"},
    )
    assert gone.status_code == 404


async def test_new_version_after_import(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path], app: object
) -> None:
    see, team = _query_cases(small_logs)[0]
    q = {"case_base": "k", "see": see, "team": team}
    assert (await client.post("/retrieve", headers=loaded, json=q)).json()["case_base_version"] == 1
    r = await upload(client, loaded, "k", small_logs[2:])
    assert r.json()["case_base"]["version"] == 2
    # the rebuild runs in the background; answers come from version 1 until it is in
    first = (await client.post("/retrieve", headers=loaded, json=q)).json()
    assert first["case_base_version"] in (1, 2)
    await app.state.indexes.wait_built()  # type: ignore[attr-defined]
    assert (await client.post("/retrieve", headers=loaded, json=q)).json()["case_base_version"] == 2


async def test_adapted_reuse_follows_the_query_and_verbatim_keeps_the_neighbour(
    client: httpx.AsyncClient, make_team: MakeTeam, tmp_path: Path
) -> None:
    # a player that turns by the ball's direction: the rule is learned at the first retrieval,
    # kept with the case base version, and a new import makes it stale until relearned
    headers = await make_team("adapt")
    log = tmp_path / "turner.lsf"
    log.write_text(
        "(init Turner (version 9))\n(init l 1 before_kick_off)\n"
        + "".join(f"(see {t} ((b) 10 {d}))\n(turn {d})\n" for t, d in enumerate(range(-40, 41, 2)))
    )
    r = await client.post("/case-bases", json={"name": "turner"}, headers=headers)
    assert r.status_code == 201, r.text
    r = await upload(client, headers, "turner", [log])
    assert r.status_code == 200, r.text
    query = {"case_base": "turner", "see": "(see 99 ((b) 10 -13))", "k": 1}
    r = await client.post("/retrieve", headers=headers, json=query)
    assert r.status_code == 200, r.text
    neighbour = r.json()["neighbours"][0]["args"][0]
    assert neighbour in (-14.0, -12.0)
    assert r.json()["action"]["args"] == [-13.0]
    r = await client.post("/retrieve", headers=headers, json={**query, "reuse": "verbatim"})
    assert r.json()["action"]["args"] == [neighbour]
    detail = (await client.get("/case-bases/turner", headers=headers)).json()
    (rule,) = detail["adaptation"]["rules"]
    assert (rule["kind"], rule["attribute"], rule["slope"]) == ("turn", "b:direction", 1.0)
    assert detail["adaptation"]["version"] == detail["version"]
    r = await upload(client, headers, "turner", [_second(tmp_path)])
    assert r.status_code == 200, r.text
    assert (await client.get("/case-bases/turner", headers=headers)).json()["adaptation"] is None


def _second(tmp_path: Path) -> Path:
    log = tmp_path / "turner2.lsf"
    log.write_text(
        "(init Turner (version 9))\n(init l 2 before_kick_off)\n"
        + "".join(f"(see {t} ((b) 5 {d}))\n(turn {d})\n" for t, d in enumerate(range(-30, 31, 3)))
    )
    return log


async def test_context_features_match_the_core(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path]
) -> None:
    """A query's context, weighed by the context features, against the stored cases' contexts:
    the answer of the core's index built with the logs' contexts."""
    base = [c for p in small_logs[:2] for c in read_cases(p)[0]]
    index = CaseIndex.build(
        [c.scene for c in base], [c.action for c in base], contexts=[c.context for c in base]
    )
    queries, summary = read_cases(small_logs[2])
    assert summary.player is not None
    team = summary.player.team
    mapping = {"ball": 0.5, "goal": 0.2, "last_action": 0.2, "memory": 0.1, "body": 0.1}
    weights = Weights.from_mapping(mapping)
    put = await client.put("/weight-sets/ctx", headers=loaded, json={"weights": mapping})
    assert put.status_code == 200, put.text
    assert put.json()["weights"]["last_action"] == weights.feature_mapping()["last_action"]
    for q in queries[5::60]:
        assert q.context is not None
        for w in (mapping, "ctx"):
            r = await client.post(
                "/retrieve",
                headers=loaded,
                json={
                    "case_base": "k", "see": q.see_text, "team": team, "k": 5, "weights": w,
                    "context": q.context.to_json(),
                },
            )  # fmt: skip
            assert r.status_code == 200, r.text
            expected = index.knn(parse_see(q.see_text, team), weights, 5, q.context)
            got = r.json()["neighbours"]
            assert [n["distance"] for n in got] == [n.distance for n in expected]
    # without features, a context changes nothing
    q = queries[7]
    assert q.context is not None
    plain = {"case_base": "k", "see": q.see_text, "team": team, "weights": [1, 1, 0, 0, 1, 0, 0]}
    a = await client.post("/retrieve", headers=loaded, json=plain)
    b = await client.post(
        "/retrieve", headers=loaded, json={**plain, "context": q.context.to_json()}
    )
    assert a.json()["neighbours"] == b.json()["neighbours"]
    bad = await client.post(
        "/retrieve", headers=loaded, json={**plain, "context": {"last_action": "(sense_body)"}}
    )
    assert bad.status_code == 422 and "last_action" in bad.text


async def test_answers_return_the_extras_of_the_reused_case(
    client: httpx.AsyncClient, loaded: Headers, small_logs: list[Path], tmp_path: Path
) -> None:
    log = tmp_path / "Pyrus_2.lsf"
    log.write_text(PYRUS_LIKE)
    r = await client.post("/case-bases", json={"name": "answers"}, headers=loaded)
    assert r.status_code == 201, r.text
    r = await upload(client, loaded, "answers", [log], pairing="answer")
    assert r.status_code == 200, r.text
    assert r.json()["files"][0]["cases"] == 3  # one a see, not one a command
    q = {"case_base": "answers", "team": "Pyrus", "side": "l", "k": 1, "reuse": "verbatim"}
    got = []
    for ball in (1, 2, 3):
        r = await client.post(
            "/retrieve", headers=loaded, json={**q, "see": f"(see 9 ((b) {ball} 0))"}
        )
        assert r.status_code == 200, r.text
        got.append((r.json()["action"]["kind"], r.json()["extras"]))
    assert got == [
        ("turn", ["(change_view wide)", "(turn_neck 0.0)", "(attentionto our 5.0)"]),
        ("dash", ['(say "x y")']),
        ("kick", []),
    ]
    settings = {"case_base": "answers", "k": 1, "reuse": "verbatim"}
    batch = {**settings, "queries": [{"see": "(see 9 ((b) 2 0))", "team": "Pyrus", "side": "l"}]}
    r = await client.post("/retrieve/batch", headers=loaded, json=batch)
    assert r.status_code == 200, r.text
    assert r.json()["results"][0]["extras"] == ['(say "x y")']
    # a case base of another pairing answers as before, with no extras
    see, team = _query_cases(small_logs)[0]
    r = await client.post(
        "/retrieve", headers=loaded, json={"case_base": "k", "see": see, "team": team}
    )
    assert r.status_code == 200 and r.json()["extras"] == []


async def test_a_turn_neck_is_reused_as_sent_or_aimed_where_the_case_looked(
    client: httpx.AsyncClient, loaded: Headers, tmp_path: Path
) -> None:
    log = tmp_path / "Pyrus_2.lsf"
    log.write_text(
        "(init Pyrus (version 18))\n(init l 2 before_kick_off)\n"
        "(sense_body 0 (view_mode high normal) (stamina 8000 1 0) (speed 0 0) (head_angle 30))\n"
        "(see 0 ((b) 1 0))\n(turn 10.0)(turn_neck 40.0)(change_view wide)\n"
    )
    r = await client.post("/case-bases", json={"name": "necks"}, headers=loaded)
    assert r.status_code == 201, r.text
    r = await upload(client, loaded, "necks", [log], pairing="answer")
    assert r.status_code == 200, r.text
    q = {"case_base": "necks", "see": "(see 9 ((b) 1 0))", "team": "Pyrus", "side": "l"}
    head = {"body": {"head_angle": -20.0}}

    async def extras(**more: object) -> list[str]:
        r = await client.post("/retrieve", headers=loaded, json={**q, **more})
        assert r.status_code == 200, r.text
        return list(r.json()["extras"])

    as_sent = ["(turn_neck 40.0)", "(change_view wide)"]
    # by default the turn as the case sent it
    assert await extras(context=head) == as_sent
    # aimed: the case's head at 30 turned 40, to 70; a head at -20 turns 90 to look there too
    assert await extras(context=head, neck="aimed") == ["(turn_neck 90.0)", "(change_view wide)"]
    # verbatim reuse, or no head angle known: the case's moment as it is
    assert await extras(context=head, neck="aimed", reuse="verbatim") == as_sent
    assert await extras(neck="aimed") == as_sent
    r = await client.post("/retrieve", headers=loaded, json={**q, "neck": "sideways"})
    assert r.status_code == 422 and "neck" in r.text
