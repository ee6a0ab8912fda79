"""A team's matches: upload a game log (with its command log and puppets' answers) to replay
it, list them, get one, its replay, delete it."""

from __future__ import annotations

import asyncio
import gzip
import hashlib
import tempfile
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, File, Form, HTTPException, Request, Response, UploadFile

from services.retrieval.deps import SettingsDep, StoreDep, TeamDep
from services.retrieval.schemas import MatchId, MatchOut, Problem
from services.retrieval.uploads import save_upload, upload_name
from understudy.cases.limits import LogTooLarge
from understudy.report.replay import Replay, ReplayError, build_replay, to_json
from understudy.store.matches import Matches, MatchInfo, MatchUpload

__all__ = ["build", "out", "router"]

router = APIRouter(prefix="/matches", tags=["matches"], responses={401: {"model": Problem}})

_RCG = (".rcg", ".rcg.gz")
_RCL = (".rcl", ".rcl.gz")
_LSF = (".lsf", ".lsf.gz")
# building a replay is a few seconds of one core for a whole match: one at a time per process,
# so that uploads cannot take every core from the queries
_BUILDING = asyncio.Semaphore(1)


def out(m: MatchInfo) -> MatchOut:
    """A stored match as the API shows it."""
    u = m.upload
    return MatchOut(
        id=m.id, file_name=u.file_name, label=u.label, left=u.left, right=u.right,
        score=[u.score_left, u.score_right], cycles=u.cycles, players=u.players,
        commands=u.commands, originals=u.originals, size=u.size, replay_bytes=u.replay_bytes,
        created_at=m.created_at,
    )  # fmt: skip


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def build(
    rcg: tuple[Path, str],
    rcl: tuple[Path, str] | None,
    originals: list[tuple[Path, str]],
    settings: SettingsDep,
) -> tuple[Replay, bytes, int]:
    """The replay of saved uploads, its gzipped JSON and the JSON's length; a 422 naming the
    file and the line where one cannot be read or passes a cap."""
    try:
        replay = build_replay(
            rcg[0],
            rcl[0] if rcl else None,
            originals,
            limits=settings.match_limits,
            max_frames=settings.max_match_cycles,
            source=rcg[1],
            rcl_source=rcl[1] if rcl else None,
        )
    except (ReplayError, LogTooLarge) as e:
        raise HTTPException(422, str(e)) from None
    text = to_json(replay).encode()
    return replay, gzip.compress(text, 6), len(text)


@router.post(
    "",
    status_code=201,
    response_model=MatchOut,
    responses={
        409: {"model": Problem, "description": "the team holds as many matches as it may"},
        413: {"model": Problem},
        422: {
            "model": Problem,
            "description": "a file could not be read (the detail names it and the line) or"
            " passes a cap (cycles, lines, bytes); nothing was stored",
        },
    },
)
async def upload_match(
    store: StoreDep,
    team: TeamDep,
    settings: SettingsDep,
    rcg: Annotated[UploadFile, File(description="the game log: .rcg or .rcg.gz, text ULG4-6")],
    rcl: Annotated[
        UploadFile | None,
        File(description="its command log (.rcl or .rcl.gz): each player's commands"),
    ] = None,
    originals: Annotated[
        list[UploadFile] | None,
        File(
            description="puppets' aggregate logs (.lsf, `proxy play --aggregate`): the"
            " original's command beside each imitator's"
        ),
    ] = None,
    label: Annotated[
        str, Form(max_length=128, description="what the match was, shown with it")
    ] = "",
) -> MatchOut:
    """Upload a match to replay: its game log, and optionally its command log and the puppets'
    answers; stored as its replay (the logs are not kept), this team's only."""
    if not label.isprintable():
        raise HTTPException(422, "label: printable characters only")
    with tempfile.TemporaryDirectory(prefix="understudy-match-") as tmp:
        folder = Path(tmp)
        limit = settings.max_file_bytes
        rcg_name = upload_name(rcg, 0, _RCG, "a .rcg or .rcg.gz game log")
        size = await save_upload(rcg, folder / "game.rcg", rcg_name, limit)
        rcl_saved = None
        if rcl is not None:
            rcl_name = upload_name(rcl, 1, _RCL, "a .rcl or .rcl.gz command log")
            size += await save_upload(rcl, folder / "game.rcl", rcl_name, limit)
            rcl_saved = (folder / "game.rcl", rcl_name)
        saved = []
        for i, upload in enumerate(originals or []):
            if i >= 2 * 11:
                raise HTTPException(422, "at most 22 aggregate logs (one per player)")
            name = upload_name(upload, i + 2, _LSF, "a .lsf or .lsf.gz aggregate log")
            size += await save_upload(upload, folder / f"{i}.lsf", name, limit)
            saved.append((folder / f"{i}.lsf", name))
        async with _BUILDING:
            replay, blob, length = await asyncio.to_thread(
                build, (folder / "game.rcg", rcg_name), rcl_saved, saved, settings
            )
        sha = await asyncio.to_thread(_sha256, folder / "game.rcg")
    score = replay.scores[-1]
    figures = MatchUpload(
        rcg_name, label, replay.left[:64], replay.right[:64], score[1], score[2],
        len(replay.times), len(replay.players), rcl_saved is not None,
        any(p.originals for p in replay.players), sha, size, length,
    )  # fmt: skip
    return out(await Matches(store.engine, settings.max_matches).add(team.id, figures, blob))


@router.get("", response_model=list[MatchOut])
async def list_matches(store: StoreDep, team: TeamDep) -> list[MatchOut]:
    """The team's matches, newest first."""
    return [out(m) for m in await Matches(store.engine).matches(team.id)]


@router.get("/{match_id}", response_model=MatchOut, responses={404: {"model": Problem}})
async def show_match(match_id: MatchId, store: StoreDep, team: TeamDep) -> MatchOut:
    return out(await Matches(store.engine).match(team.id, match_id))


@router.get(
    "/{match_id}/replay",
    responses={
        200: {
            "content": {"application/json": {}},
            "description": "the replay's compact JSON (understudy.report.replay), gzip-encoded"
            " where the client accepts it",
        },
        404: {"model": Problem},
    },
)
async def match_replay(
    match_id: MatchId, request: Request, store: StoreDep, team: TeamDep
) -> Response:
    return replay_response(await Matches(store.engine).replay(team.id, match_id), request)


def replay_response(blob: bytes, request: Request) -> Response:
    """A stored replay as JSON: as stored (gzip) where the client takes it, else inflated."""
    headers = {"Cache-Control": "private, max-age=3600", "Vary": "Accept-Encoding"}
    if "gzip" in request.headers.get("accept-encoding", ""):
        headers["Content-Encoding"] = "gzip"
        return Response(blob, media_type="application/json", headers=headers)
    return Response(gzip.decompress(blob), media_type="application/json", headers=headers)


@router.delete("/{match_id}", status_code=204, responses={404: {"model": Problem}})
async def delete_match(match_id: MatchId, store: StoreDep, team: TeamDep) -> Response:
    await Matches(store.engine).delete(team.id, match_id)
    return Response(status_code=204)
