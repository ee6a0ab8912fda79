"""Waiting for a condition in a test: polled, bounded by a timeout, never a fixed sleep."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable
from typing import TypeVar

T = TypeVar("T")


async def until(
    condition: Callable[[], bool], timeout: float = 20.0, message: str = "condition not met in time"
) -> None:
    """Poll a condition until it holds, bounded by `timeout`."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, message
        await asyncio.sleep(0.01)


async def until_awaited(
    condition: Callable[[], Awaitable[T | None]],
    timeout: float = 20.0,
    message: str = "condition not met in time",
) -> T:
    """`until` for a condition that must be awaited (a database read): its first answer that
    is not None or false."""
    deadline = time.monotonic() + timeout
    while not (got := await condition()):
        assert time.monotonic() < deadline, message
        await asyncio.sleep(0.05)
    return got


def until_sync(
    condition: Callable[[], bool], timeout: float = 20.0, message: str = "condition not met in time"
) -> None:
    """`until` for code outside an event loop."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, message
        time.sleep(0.01)
