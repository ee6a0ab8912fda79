"""Uploaded files: their names checked at the edge, their bytes saved under a size limit."""

from __future__ import annotations

from pathlib import Path, PurePath

from fastapi import HTTPException, UploadFile

__all__ = ["save_upload", "upload_name"]

_CHUNK = 1 << 20
_NAME_MAX = 255  # a file system's limit for one name (the columns hold 512)


def upload_name(upload: UploadFile, i: int, suffixes: tuple[str, ...], what: str) -> str:
    """The uploaded file's own name (folders dropped), as it will be recorded and shown; a 422
    unless it is printable, short enough and ends with one of `suffixes`."""
    name = PurePath(upload.filename or f"upload-{i + 1}{suffixes[0]}").name
    if len(name) > _NAME_MAX or not name.isprintable():
        raise HTTPException(
            422,
            f"file {i + 1}: a file name must be printable and at most {_NAME_MAX} characters,"
            f" not {name[:40]!r}{'...' if len(name) > 40 else ''}",
        )
    if not name.endswith(suffixes):
        raise HTTPException(422, f"{name}: expected {what}")
    return name


async def save_upload(upload: UploadFile, path: Path, file_name: str, limit: int) -> int:
    """Write the upload to `path`, a 413 past `limit` bytes; the bytes written."""
    size = 0
    with open(path, "wb") as f:
        while chunk := await upload.read(_CHUNK):
            size += len(chunk)
            if size > limit:
                raise HTTPException(
                    413, f"{file_name}: larger than the {limit}-byte limit for one file"
                )
            f.write(chunk)
    return size
