"""The progress display every long command shares: a rich bar (or a spinner while the total is
unknown) on stderr, gone when the job ends and silent with `--json`."""

from __future__ import annotations

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    SpinnerColumn,
    TextColumn,
    TimeElapsedColumn,
)

__all__ = ["progress"]


def progress(quiet: bool = False) -> Progress:
    """`with progress(as_json) as bar: task = bar.add_task("reading", total=None)`."""
    return Progress(
        SpinnerColumn(),
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=True,
        disable=quiet,
    )
