"""A team's case bases: create, list, show, delete, and upload logs into them."""

from __future__ import annotations

import tempfile
from pathlib import Path as FsPath
from typing import Annotated

from fastapi import APIRouter, File, Query, Response, UploadFile
from fastapi.responses import JSONResponse

from services.retrieval.deps import Indexes, LookupsDep, SettingsDep, StoreDep, TeamDep
from services.retrieval.schemas import (
    AdaptationOut,
    CaseBaseCreate,
    CaseBaseDetailOut,
    CaseBaseOut,
    FileReportOut,
    ImportOut,
    Name,
    PaceOut,
    Problem,
    RuleOut,
    UploadOut,
)
from services.retrieval.uploads import save_upload, upload_name
from understudy.cases.pairing import Pairing
from understudy.store.records import CaseBaseInfo, ImportFailed
from understudy.store.repository import LogFile

router = APIRouter(prefix="/case-bases", tags=["case bases"], responses={401: {"model": Problem}})

_SUFFIXES = (".lsf", ".lsf.gz")


def _out(c: CaseBaseInfo) -> CaseBaseOut:
    return CaseBaseOut(
        name=c.name,
        version=c.version,
        cases=c.cases,
        created_at=c.created_at,
        updated_at=c.updated_at,
    )


@router.post("", status_code=201, response_model=CaseBaseOut, responses={409: {"model": Problem}})
async def create_case_base(body: CaseBaseCreate, store: StoreDep, team: TeamDep) -> CaseBaseOut:
    return _out(await store.create_case_base(team.id, body.name))


@router.get("", response_model=list[CaseBaseOut])
async def list_case_bases(store: StoreDep, team: TeamDep) -> list[CaseBaseOut]:
    return [_out(c) for c in await store.case_bases(team.id)]


@router.get("/{name}", response_model=CaseBaseDetailOut, responses={404: {"model": Problem}})
async def show_case_base(name: Name, store: StoreDep, team: TeamDep) -> CaseBaseDetailOut:
    d = await store.case_base_detail(team.id, name)
    imports = [
        ImportOut(
            id=i.id,
            file_name=i.file_name,
            sha256=i.sha256,
            size=i.size,
            player=i.player,
            cases=i.cases,
            sees=i.sees,
            commands=i.commands,
            malformed=i.malformed,
            errors=list(i.errors),
            created_at=i.created_at,
        )
        for i in d.imports
    ]
    adaptation = None
    if d.adaptation is not None and d.adaptation_version == d.case_base.version:
        adaptation = AdaptationOut(
            version=d.adaptation_version,
            rules=[RuleOut(**r) for r in d.adaptation.get("rules", [])],
        )
    pace = PaceOut.model_validate(d.pace.to_json())
    return CaseBaseDetailOut(
        **_out(d.case_base).model_dump(),
        kinds=d.kinds,
        imports=imports,
        adaptation=adaptation,
        pace=pace,
    )


@router.delete("/{name}", status_code=204, responses={404: {"model": Problem}})
async def delete_case_base(
    name: Name, store: StoreDep, team: TeamDep, indexes: Indexes, lookups: LookupsDep
) -> Response:
    info = await store.case_base(team.id, name)
    await store.delete_case_base(team.id, name)
    lookups.forget(team.id, name)
    indexes.drop(info.id)
    return Response(status_code=204)


@router.post(
    "/{name}/logs",
    response_model=UploadOut,
    responses={
        404: {"model": Problem},
        413: {"model": Problem},
        422: {
            "model": Problem,
            "description": "a file could not be imported; nothing"
            " was written (`files` says what each file did)",
        },
    },
)
async def upload_logs(
    name: Name,
    store: StoreDep,
    team: TeamDep,
    indexes: Indexes,
    lookups: LookupsDep,
    settings: SettingsDep,
    files: Annotated[
        list[UploadFile], File(min_length=1, description=".lsf or .lsf.gz player logs")
    ],
    force: Annotated[bool, Query(description="import files already imported")] = False,
    pairing: Annotated[
        Pairing,
        Query(
            description="how commands pair with sees (`understudy.cases.pairing`): each-command"
            " (every action command a case), first-command, or answer (a see's first datagram:"
            " its body command the action, the neck, view, attention and say beside it the"
            " case's extras, which `POST /retrieve` returns)"
        ),
    ] = Pairing.EACH_COMMAND,
) -> UploadOut | JSONResponse:
    """Import logs in one transaction: all of them, or (when one cannot be read) none."""
    info = await store.case_base(team.id, name)
    with tempfile.TemporaryDirectory(prefix="understudy-upload-") as tmp:
        logs = []
        for i, upload in enumerate(files):
            file_name = upload_name(upload, i, _SUFFIXES, "a .lsf or .lsf.gz log")
            # named by its place, not by the client: the name is recorded and shown instead
            path = FsPath(tmp) / f"{i}.log"
            await save_upload(upload, path, file_name, settings.max_file_bytes)
            logs.append(LogFile(path, file_name))
        try:
            reports = await store.import_logs(
                info.id, logs, force=force, limits=settings.log_limits, pairing=pairing
            )
        except ImportFailed as e:
            return JSONResponse(
                status_code=422,
                content={"detail": e.message, "files": [r.to_json() for r in e.files]},
            )
    after = await store.case_base(team.id, name)
    lookups.forget(team.id, name)
    indexes.refresh(after.id, after.version)
    return UploadOut(case_base=_out(after), files=[FileReportOut(**r.to_json()) for r in reports])
