"""`/ui`: the retrieval service's pages for people: case bases with their action mix, a case
drawn on the pitch with its nearest neighbours and the per-type parts of each distance, weight
sets as bars with their test metrics, trainer jobs with their fitness curves (live while
they run), and uploaded matches replayed (`static/replay.js`, one or two side by side).

Server-rendered: Jinja2 templates and the SVG of `understudy.report.drawing`, plus static
scripts that refresh a running job's curve and play a match, and a static style sheet (no
inline script or style: the pages keep to a strict Content-Security-Policy). A browser sends
no bearer header, so the team token travels in a cookie: `/ui/login` sets it from its form
(which carries a CSRF token, so that another site cannot sign a browser in as its own team),
and `?token=` on any page (the link the demo prints) sets it and redirects to the same page
without it.

What the store holds in a weight set's metrics is drawn only where it has the shape the trainer
writes (`_Evaluation`, `_Provenance`): a PUT may store any numbers under any name.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import random
import secrets
from pathlib import Path
from typing import Annotated, Any, TypeVar
from urllib.parse import quote, urlencode

from fastapi import APIRouter, Depends, Form, Query, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response
from fastapi.templating import Jinja2Templates
from markupsafe import Markup
from pydantic import BaseModel, Field, TypeAdapter, ValidationError

from services.retrieval.deps import Indexes, LookupsDep, StoreDep
from services.retrieval.routes import matches as match_routes
from services.retrieval.schemas import MatchId, Name
from understudy.cases.context import CaseContext
from understudy.protocol import ProtocolError, parse_command, parse_see
from understudy.report import drawing, replay
from understudy.retrieve.weights import Weights
from understudy.reuse.agreement import agree
from understudy.reuse.selection import select_action
from understudy.soccer.scene import OBJECT_TYPES
from understudy.store.jobs import FINISHED, JobInfo, Jobs
from understudy.store.matches import Matches
from understudy.store.records import NotFound, TeamInfo, WeightSetInfo
from understudy.store.repository import Store

__all__ = ["router"]

COOKIE = "understudy_token"
CSRF_COOKIE = "understudy_csrf"
STATIC = Path(__file__).with_name("static")
TEMPLATES = Jinja2Templates(directory=Path(__file__).with_name("templates"))
TEMPLATES.env.filters["svg"] = lambda s: Markup(s)  # our own drawing output, escaped inside


class Answered(Exception):
    """A page answered before its handler ran (the sign-in page, a redirect); the app turns it
    into its response (`answered`)."""

    def __init__(self, response: Response) -> None:
        self.response = response


async def answered(_: Request, e: Exception) -> Response:
    assert isinstance(e, Answered)
    return e.response


def _keep(response: Response, request: Request, name: str, value: str) -> None:
    """A cookie of these pages: no script reads it, no other site's request carries it, and
    over TLS (uvicorn takes the scheme from X-Forwarded-Proto of a trusted proxy) it never
    travels in the clear."""
    response.set_cookie(
        name,
        value,
        httponly=True,
        samesite="strict",
        path="/ui",
        secure=request.url.scheme == "https",
    )


async def _token_out_of_url(request: Request) -> None:
    """`?token=` goes into the cookie, and the browser to the same page without it: a token in
    a URL stays in the history, in logs and in what is shared. A link followed from another site
    signs nobody in (login CSRF): it only loses its token."""
    token = request.query_params.get("token")
    if token is None or request.method != "GET":
        return
    rest = urlencode([(k, v) for k, v in request.query_params.multi_items() if k != "token"])
    response = RedirectResponse(request.url.path + (f"?{rest}" if rest else ""), 303)
    if token and request.headers.get("sec-fetch-site", "none") in ("none", "same-origin"):
        _keep(response, request, COOKIE, token)
    raise Answered(response)


router = APIRouter(prefix="/ui", include_in_schema=False, dependencies=[Depends(_token_out_of_url)])


async def _team(request: Request, lookups: LookupsDep) -> TeamInfo:
    token = request.cookies.get(COOKIE)
    if not token:
        raise Answered(_login(request, "sign in with your team's token"))
    team = await lookups.team_for_token(token)
    if team is None:
        raise Answered(
            _login(
                request,
                "that token is not known here, or was revoked or has expired: ask for a new"
                " one (`understudy team token NAME`)",
            )
        )
    return team


UiTeam = Annotated[TeamInfo, Depends(_team)]


def _page(request: Request, template: str, status: int = 200, **context: Any) -> Response:
    return TEMPLATES.TemplateResponse(request, template, context, status_code=status)


def _login(request: Request, message: str, status: int = 401, next: str | None = None) -> Response:
    """The sign-in form; its CSRF field matches a cookie that only our own pages' requests
    carry (SameSite)."""
    csrf = request.cookies.get(CSRF_COOKIE) or secrets.token_urlsafe(24)
    response = _page(
        request,
        "login.html",
        status,
        message=message,
        next=next or request.url.path,
        csrf=csrf,
    )
    _keep(response, request, CSRF_COOKIE, csrf)
    return response


def _from_our_form(request: Request, csrf: str) -> bool:
    """Whether a sign-in came from our own form: another site's form lacks our cookie, and its
    browser names its origin (ours send `null` or nothing: Referrer-Policy no-referrer)."""
    expected = request.cookies.get(CSRF_COOKIE, "")
    origin = request.headers.get("origin", "null")
    own = f"{request.url.scheme}://{request.url.netloc}"
    return (
        origin in ("null", own)
        and bool(expected)
        and hmac.compare_digest(expected.encode(errors="replace"), csrf.encode(errors="replace"))
    )


def _missing(request: Request, team: TeamInfo, message: str) -> Response:
    return _page(request, "missing.html", 404, team=team, message=message)


@router.get("/login", response_class=HTMLResponse)
async def login_form(request: Request) -> Response:
    return _login(request, "", 200, "/ui/")


@router.post("/login")
async def login(
    request: Request,
    lookups: LookupsDep,
    token: str = Form(""),
    next: str = Form("/ui/"),
    csrf: str = Form(""),
) -> Response:
    if not _from_our_form(request, csrf):
        return _login(
            request,
            "that sign-in did not come from this page's own form: sign in here",
            403,
            next,
        )
    team = await lookups.team_for_token(token.strip()) if token.strip() else None
    if team is None:
        return _login(
            request,
            "that token is not known here, or was revoked or has expired: check it, or issue"
            " a new one with `understudy team token NAME`",
            401,
            next,
        )
    target = next if next.startswith("/ui") else "/ui/"
    response = RedirectResponse(target, status_code=303)
    _keep(response, request, COOKIE, token.strip())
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
async def overview(request: Request, store: StoreDep, team: UiTeam) -> Response:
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
    weight_sets = [weight_set_card(w) for w in await store.weight_sets(team.id)]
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
    name: Name,
    store: StoreDep,
    lookups: LookupsDep,
    indexes: Indexes,
    team: UiTeam,
    case: int | None = None,
    k: int = 5,
    weights: Name = "equal",
) -> Response:
    """One case drawn as its player saw it, and its k nearest other cases."""
    try:
        case_base_id, version = await lookups.case_base_version(team.id, name)
        w = (
            Weights.equal()
            if weights == "equal"
            else Weights.of((await lookups.weight_set(team.id, weights)).values)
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
        scene = parse_see(me.see, me.team, me.side)
        action = parse_command(me.action)
        # the case's own context, which the context features (where they weigh) compare
        context = None if me.context is None else CaseContext.from_json(json.loads(me.context))
    except (ProtocolError, ValueError) as e:
        return _missing(request, team, f"case {position} cannot be read back: {e}")
    index = loaded.index

    def neighbours() -> tuple[list[Any], Any]:
        found = [nb for nb in index.knn(scene, w, k + 1, context) if nb.index != position][:k]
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
            "picture": drawing.case_svg(parse_see(t.see, t.team, t.side), index.actions[nb.index],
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
        conflicts=loaded.conflicts,
        conflict_links=[
            (_case_link(name, e.position, k, weights), dict(e.actions))
            for e in loaded.conflicts.examples
        ],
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
async def weight_set_view(request: Request, name: Name, store: StoreDep, team: UiTeam) -> Response:
    try:
        ws = await store.weight_set(team.id, name)
    except NotFound as e:
        return _missing(request, team, str(e))
    return _page(request, "weight_set.html", team=team, **weight_set_page(ws))


_Share = Annotated[float, Field(ge=0, le=1)]
_Count = Annotated[int, Field(ge=0, lt=2**53)]


class _Scores(BaseModel):
    precision: _Share
    recall: _Share
    f1: _Share
    support: _Count


class _Evaluation(BaseModel):
    """Metrics on test cases as `understudy.evaluate` writes them (the trainer stores them)."""

    accuracy: _Share
    global_f: _Share
    per_action: dict[str, _Scores] = Field(default_factory=dict, max_length=64)
    confusion: dict[str, Annotated[dict[str, _Count], Field(max_length=64)]] = Field(
        default_factory=dict, max_length=64
    )


class _Provenance(BaseModel):
    """Which job trained a weight set, as the trainer's worker writes it."""

    job_id: str
    case_base: str
    test_case_base: str | None = None


M = TypeVar("M")
_AS_EVALUATION = TypeAdapter(_Evaluation)
_AS_PROVENANCE = TypeAdapter(_Provenance)
_AS_SHARE = TypeAdapter(_Share)


def _shaped(adapter: TypeAdapter[M], value: Any) -> M | None:
    """`value` read by `adapter`, or None where it has another shape."""
    try:
        return adapter.validate_python(value)
    except ValidationError:
        return None


def _metrics(ws: WeightSetInfo) -> dict[str, Any]:
    return ws.metrics if isinstance(ws.metrics, dict) else {}


def _all_weights(ws: WeightSetInfo) -> dict[str, float]:
    w = Weights.of(ws.values)
    return {**w.to_mapping(), **w.feature_mapping()}


def weight_set_card(ws: WeightSetInfo) -> dict[str, Any]:
    """A weight set on the overview: its bars, and its test figures where it has them."""
    return {
        "info": ws,
        "test": _shaped(_AS_EVALUATION, _metrics(ws).get("test")),
        "bars": drawing.weights_svg(_all_weights(ws), width=300),
    }


def weight_set_page(ws: WeightSetInfo) -> dict[str, Any]:
    """What a weight set's page shows, of whatever its metrics hold."""
    metrics = _metrics(ws)
    test = _evaluation(f"{ws.name} on its job's test cases", metrics.get("test"))
    values = _all_weights(ws)
    return {
        "ws": ws,
        "values": values,
        "bars": drawing.weights_svg(values, width=420),
        "evaluations": [test] if test else [],
        "provenance": _shaped(_AS_PROVENANCE, metrics.get("provenance")),
        "validation": _shaped(_AS_SHARE, metrics.get("validation_fitness")),
    }


def _evaluation(title: str, m: Any) -> dict[str, Any] | None:
    """Test metrics (accuracy, global_f, per_action, confusion) with their pictures; None for
    a value of another shape."""
    e = _shaped(_AS_EVALUATION, m)
    if e is None:
        return None
    per_action = {k: s.model_dump() for k, s in e.per_action.items()}
    return {
        "title": title,
        "accuracy": e.accuracy,
        "global_f": e.global_f,
        "per_action": per_action,
        "prf": drawing.prf_svg(per_action) if per_action else "",
        "confusion": drawing.confusion_svg(e.confusion) if e.confusion else "",
    }


async def _job(
    request: Request, job_id: str, store: Store, team: TeamInfo
) -> dict[str, Any] | Response:
    try:
        job = await Jobs(store.engine).job(team.id, job_id)
    except NotFound as e:
        return _missing(request, team, str(e))
    return _job_row(job, await _names(store, team))


@router.get("/jobs/{job_id}", response_class=HTMLResponse)
async def job_view(request: Request, job_id: Name, store: StoreDep, team: UiTeam) -> Response:
    job = await _job(request, job_id, store, team)
    if isinstance(job, Response):
        return job
    tested = job["result"].get("test_metrics")
    evaluations = [
        e
        for ws, m in (tested.items() if isinstance(tested, dict) else ())
        if (e := _evaluation(f"{ws} weights on the test cases", m)) is not None
    ]
    return _page(request, "job.html", team=team, job=job, evaluations=evaluations)


@router.get("/jobs/{job_id}/live", response_class=HTMLResponse)
async def job_live(request: Request, job_id: Name, store: StoreDep, team: UiTeam) -> Response:
    """The part of a job's page that changes while it runs (the page polls it)."""
    job = await _job(request, job_id, store, team)
    if isinstance(job, Response):
        return job
    response = _page(request, "job_live.html", job=job)
    response.headers["X-Job-Finished"] = "1" if job["finished"] else "0"
    return response


@router.get("/static/replay.js", include_in_schema=False)
async def replay_script() -> Response:
    """The match player, which lives in the core (`understudy.report`: the report inlines it)."""
    return FileResponse(replay.SCRIPT, media_type="text/javascript")


@router.get("/static/replay.css", include_in_schema=False)
async def replay_style() -> Response:
    return FileResponse(replay.STYLE, media_type="text/css")


@router.get("/matches", response_class=HTMLResponse)
async def matches_view(request: Request, store: StoreDep, team: UiTeam) -> Response:
    """The team's uploaded matches, each a link to its replay, and a side-by-side form."""
    found = [match_routes.out(m) for m in await Matches(store.engine).matches(team.id)]
    return _page(request, "matches.html", team=team, matches=found)


@router.get("/matches/compare")
async def matches_compare(a: MatchId, b: MatchId) -> Response:
    """The side-by-side form's answer: two matches' player."""
    return RedirectResponse(f"/ui/matches/{a}?{urlencode({'with': b})}", status_code=303)


@router.get("/matches/{match_id}", response_class=HTMLResponse)
async def match_view(
    request: Request,
    match_id: MatchId,
    store: StoreDep,
    team: UiTeam,
    with_: Annotated[MatchId | None, Query(alias="with")] = None,
) -> Response:
    """A match's player (`replay.js`); with `?with=ID`, a second match beside it."""
    matches = Matches(store.engine)
    try:
        shown = [match_routes.out(await matches.match(team.id, match_id))]
        if with_ is not None:
            shown.append(match_routes.out(await matches.match(team.id, with_)))
    except NotFound as e:
        return _missing(request, team, str(e))
    return _page(request, "match.html", team=team, shown=shown)


@router.get("/matches/{match_id}/replay.json")
async def match_replay(
    request: Request, match_id: MatchId, store: StoreDep, team: UiTeam
) -> Response:
    """The replay the page's script draws (the cookie signs it in: a browser sends no bearer)."""
    try:
        blob = await Matches(store.engine).replay(team.id, match_id)
    except NotFound as e:
        return Response(str(e), status_code=404, media_type="text/plain")
    return match_routes.replay_response(blob, request)
