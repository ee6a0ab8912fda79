"""`/ui`: the retrieval service's pages for people: case bases with their action mix, a case
drawn on the pitch with its nearest neighbours and the per-type parts of each distance, weight
sets as bars with their test metrics, and trainer jobs with their fitness curves (live while
they run).

Server-rendered: Jinja2 templates and the SVG of `understudy.report.drawing`, plus a few lines of
JavaScript that refresh a running job's curve. A browser sends no bearer header, so the team
token travels in a cookie: `/ui/login` sets it (from its form, or from `?token=` on any page,
which is what the demo prints).
"""

from __future__ import annotations

import asyncio
import random
from pathlib import Path
from typing import Any
from urllib.parse import quote

from fastapi import APIRouter, Form, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from fastapi.templating import Jinja2Templates
from markupsafe import Markup

from services.retrieval.deps import Indexes, LookupsDep, StoreDep
from understudy.protocol import ProtocolError, parse_command, parse_see
from understudy.report import drawing
from understudy.retrieve.weights import Weights
from understudy.reuse.agreement import agree
from understudy.reuse.selection import select_action
from understudy.soccer.scene import OBJECT_TYPES
from understudy.store.jobs import FINISHED, JobInfo, Jobs
from understudy.store.records import NotFound, TeamInfo
from understudy.store.repository import Store

__all__ = ["router"]

COOKIE = "understudy_token"
TEMPLATES = Jinja2Templates(directory=Path(__file__).with_name("templates"))
TEMPLATES.env.filters["svg"] = lambda s: Markup(s)  # our own drawing output, escaped inside

router = APIRouter(prefix="/ui", include_in_schema=False)


class _Login(Exception):
    """The page needs a team token (none, or a wrong one)."""

    def __init__(self, message: str) -> None:
        self.message = message


async def _team(request: Request, lookups: LookupsDep) -> TeamInfo:
    token = request.query_params.get("token") or request.cookies.get(COOKIE)
    if not token:
        raise _Login("sign in with your team's token")
    team = await lookups.team_for_token(token)
    if team is None:
        raise _Login(
            "that token is not known here: ask for a new one (`understudy team token NAME`)"
        )
    return team


def _page(request: Request, template: str, status: int = 200, **context: Any) -> Response:
    response = TEMPLATES.TemplateResponse(request, template, context, status_code=status)
    token = request.query_params.get("token")
    if token:  # came from a printed link: keep the token in a cookie from now on
        response.set_cookie(COOKIE, token, httponly=True, samesite="strict", path="/ui")
    return response


def _login(request: Request, message: str) -> Response:
    return _page(request, "login.html", 401, message=message, next=request.url.path)


def _missing(request: Request, team: TeamInfo, message: str) -> Response:
    return _page(request, "missing.html", 404, team=team, message=message)


@router.get("/login", response_class=HTMLResponse)
async def login_form(request: Request) -> Response:
    return _page(request, "login.html", message="", next="/ui/")


@router.post("/login")
async def login(
    request: Request, lookups: LookupsDep, token: str = Form(""), next: str = Form("/ui/")
) -> Response:
    team = await lookups.team_for_token(token.strip()) if token.strip() else None
    if team is None:
        return _page(
            request,
            "login.html",
            401,
            next=next,
            message="that token is not known here: check it, or issue a new one "
            "with `understudy team token NAME`",
        )
    target = next if next.startswith("/ui") else "/ui/"
    response = RedirectResponse(target, status_code=303)
    response.set_cookie(COOKIE, token.strip(), httponly=True, samesite="strict", path="/ui")
    return response


@router.get("/logout")
async def logout() -> Response:
    response = RedirectResponse("/ui/login", status_code=303)
    response.delete_cookie(COOKIE, path="/ui")
    return response


def _job_row(j: JobInfo, names: dict[int, str]) -> dict[str, Any]:
    result = j.result or {}
    best = list(result.get("best_per_generation") or j.history)
    mean = list(result.get("mean_per_generation") or [])
    return {
        "id": j.id, "status": j.status, "case_base": names.get(j.case_base_id, "?"),
        "weight_set": j.weight_set, "generations": j.generations,
        # a finished job's own figures: the last heartbeat may predate the last generations
        "generation": int(result.get("generations", j.generation)),
        "best": result.get("validation_fitness", j.best_fitness), "eta_s": j.eta_s,
        "error": j.error,
        "finished": j.status in FINISHED, "request": j.request, "result": result,
        "curve": drawing.fitness_svg(best, mean or None, generations=j.generations),
        "small_curve": drawing.fitness_svg(best, generations=j.generations, width=260,
                                           height=120),
        "created_at": j.created_at, "finished_at": j.finished_at,
    }  # fmt: skip


async def _names(store: Store, team: TeamInfo) -> dict[int, str]:
    return {c.id: c.name for c in await store.case_bases(team.id)}


@router.get("", response_class=HTMLResponse)
@router.get("/", response_class=HTMLResponse)
async def overview(request: Request, store: StoreDep, lookups: LookupsDep) -> Response:
    try:
        team = await _team(request, lookups)
    except _Login as e:
        return _login(request, e.message)
    infos = await store.case_bases(team.id)
    case_bases = []
    for c in infos:
        detail = await store.case_base_detail(team.id, c.name)
        case_bases.append(
            {
                "info": c,
                "imports": len(detail.imports),
                "mix": drawing.action_mix_svg(detail.kinds, width=320),
            }
        )
    weight_sets = [
        {
            "info": w,
            "test": (w.metrics or {}).get("test"),
            "bars": drawing.weights_svg(Weights(w.values).to_mapping(), width=300),
        }
        for w in await store.weight_sets(team.id)
    ]
    names = {c.id: c.name for c in infos}
    jobs = [_job_row(j, names) for j in await Jobs(store.engine).jobs(team.id, limit=20)]
    return _page(
        request,
        "overview.html",
        team=team,
        case_bases=case_bases,
        weight_sets=weight_sets,
        jobs=jobs,
    )


@router.get("/case-bases/{name}", response_class=HTMLResponse)
async def case_view(
    request: Request,
    name: str,
    store: StoreDep,
    lookups: LookupsDep,
    indexes: Indexes,
    case: int | None = None,
    k: int = 5,
    weights: str = "equal",
) -> Response:
    """One case drawn as its player saw it, and its k nearest other cases."""
    try:
        team = await _team(request, lookups)
    except _Login as e:
        return _login(request, e.message)
    try:
        case_base_id, version = await lookups.case_base_version(team.id, name)
        w = (
            Weights.equal()
            if weights == "equal"
            else Weights((await lookups.weight_set(team.id, weights)).values)
        )
    except NotFound as e:
        return _missing(request, team, str(e))
    loaded = await indexes.get(case_base_id, version)
    n = len(loaded.index)
    if n == 0:
        return _missing(
            request,
            team,
            f"case base {name!r} holds no cases yet: import logs "
            f"into it (`understudy import LOG... --case-base {name}`)",
        )
    k = max(1, min(k, 20, n - 1 if n > 1 else 1))
    position = random.randrange(n) if case is None else max(0, min(case, n - 1))
    stored = await store.stored_cases(case_base_id, [int(loaded.ids[position])])
    me = stored[int(loaded.ids[position])]
    try:
        scene = parse_see(me.see, me.team)
        action = parse_command(me.action)
    except ProtocolError as e:
        return _missing(request, team, f"case {position} cannot be read back: {e}")
    index = loaded.index

    def neighbours() -> tuple[list[Any], Any]:
        found = [nb for nb in index.knn(scene, w, k + 1) if nb.index != position][:k]
        return found, index.type_distances(scene)

    found, terms = await asyncio.to_thread(neighbours)
    verbatim = select_action(found, index.actions)
    chosen = select_action(found, index.actions, adapt=loaded.adapted.adapter(scene))
    texts = await store.stored_cases(case_base_id, [int(loaded.ids[nb.index]) for nb in found])
    scale = max([nb.distance for nb in found] + [1e-9])
    rows = []
    for rank, nb in enumerate(found, 1):
        t = texts[int(loaded.ids[nb.index])]
        parts = [float(terms[i, nb.index]) for i in range(len(OBJECT_TYPES))]
        rows.append({
            "rank": rank, "position": nb.index, "distance": nb.distance, "case": t,
            "action": index.actions[nb.index].text(),
            "picture": drawing.case_svg(parse_see(t.see, t.team), index.actions[nb.index],
                                        width=300, height=250, legend=False,
                                        title=f"#{rank} · case {nb.index}"),
            "breakdown": drawing.breakdown_svg(parts, w.values, scale=scale, width=220),
            "parts": [{"type": ty.label, "weight": w.values[i], "term": parts[i],
                       "part": w.values[i] * parts[i],
                       "colour": drawing.TYPE_COLOURS[ty]} for i, ty in enumerate(OBJECT_TYPES)],
        })  # fmt: skip
    return _page(
        request,
        "case.html",
        team=team,
        name=name,
        n=n,
        position=position,
        k=k,
        weights=weights,
        weight_names=["equal", *(x.name for x in await store.weight_sets(team.id))],
        case=me,
        action=action.text(),
        chosen=chosen.text(),
        chosen_verbatim=verbatim.text(),
        agrees=chosen.kind == action.kind,
        same_effect=agree(chosen, action),
        rules=[r.to_json() for r in loaded.adapted.adaptation.rules],
        rows=rows,
        objects=len(scene.objects),
        picture=drawing.case_svg(scene, action, title=f"case {position} of {name}"),
        all_same=bool(rows) and all(r["distance"] == 0 for r in rows),
        prev_link=_case_link(name, (position - 1) % n, k, weights),
        next_link=_case_link(name, (position + 1) % n, k, weights),
        random_link=_case_link(name, None, k, weights),
    )


def _case_link(name: str, position: int | None, k: int, weights: str) -> str:
    at = "" if position is None else f"case={position}&"
    return f"/ui/case-bases/{quote(name)}?{at}k={k}&weights={quote(weights)}"


@router.get("/weight-sets/{name}", response_class=HTMLResponse)
async def weight_set_view(
    request: Request, name: str, store: StoreDep, lookups: LookupsDep
) -> Response:
    try:
        team = await _team(request, lookups)
    except _Login as e:
        return _login(request, e.message)
    try:
        ws = await store.weight_set(team.id, name)
    except NotFound as e:
        return _missing(request, team, str(e))
    metrics = ws.metrics or {}
    evaluations = []
    if metrics.get("test"):
        evaluations.append(_evaluation(f"{name} on its job's test cases", metrics["test"]))
    return _page(
        request,
        "weight_set.html",
        team=team,
        ws=ws,
        values=Weights(ws.values).to_mapping(),
        bars=drawing.weights_svg(Weights(ws.values).to_mapping(), width=420),
        evaluations=evaluations,
        provenance=metrics.get("provenance"),
        validation=metrics.get("validation_fitness"),
    )


def _evaluation(title: str, m: dict[str, Any]) -> dict[str, Any]:
    """A metrics JSON object (accuracy, global_f, per_action, confusion) with its pictures."""
    return {
        "title": title,
        "accuracy": m.get("accuracy"),
        "global_f": m.get("global_f"),
        "per_action": m.get("per_action") or {},
        "prf": drawing.prf_svg(m["per_action"]) if m.get("per_action") else "",
        "confusion": drawing.confusion_svg(m["confusion"]) if m.get("confusion") else "",
    }


async def _job(
    request: Request, job_id: str, store: Store, lookups: LookupsDep
) -> tuple[TeamInfo, dict[str, Any]] | Response:
    try:
        team = await _team(request, lookups)
    except _Login as e:
        return _login(request, e.message)
    try:
        job = await Jobs(store.engine).job(team.id, job_id)
    except NotFound as e:
        return _missing(request, team, str(e))
    return team, _job_row(job, await _names(store, team))


@router.get("/jobs/{job_id}", response_class=HTMLResponse)
async def job_view(request: Request, job_id: str, store: StoreDep, lookups: LookupsDep) -> Response:
    found = await _job(request, job_id, store, lookups)
    if isinstance(found, Response):
        return found
    team, job = found
    evaluations = [
        _evaluation(f"{ws} weights on the test cases", m)
        for ws, m in (job["result"].get("test_metrics") or {}).items()
    ]
    return _page(request, "job.html", team=team, job=job, evaluations=evaluations)


@router.get("/jobs/{job_id}/live", response_class=HTMLResponse)
async def job_live(request: Request, job_id: str, store: StoreDep, lookups: LookupsDep) -> Response:
    """The part of a job's page that changes while it runs (the page polls it)."""
    found = await _job(request, job_id, store, lookups)
    if isinstance(found, Response):
        return found
    _, job = found
    response = _page(request, "job_live.html", job=job)
    response.headers["X-Job-Finished"] = "1" if job["finished"] else "0"
    return response
