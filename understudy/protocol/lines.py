"""Telling a logged line's direction from its form: a log holds both sides of the conversation.

Most kinds belong to one side. The few that both sides use differ in form: the client's
`(init Team (version V))` against the server's `(init l 1 mode)`, the client's bare
`(sense_body)` / `(score)` / `(reconnect Team unum)` against the server's forms with a time or side.

>>> parse_line('(sense_body)')
Command(kind='sense_body', args=())
>>> type(parse_line('(sense_body 0 (view_mode high normal))')).__name__
'SenseBody'
"""

from __future__ import annotations

from understudy.protocol.commands import COMMAND_KINDS, Command, parse_command
from understudy.protocol.messages import Message, message_kind, parse_message

__all__ = ["is_command", "parse_line"]

_SERVER_ONLY = frozenset(
    {
        "see",
        "hear",
        "server_param",
        "player_param",
        "player_type",
        "change_player_type",
        "ok",
        "error",
        "warning",
        "think",
        "fullstate",
    }
)


def is_command(text: str) -> bool:
    """True when a logged line is a client command, from its form alone."""
    kind = message_kind(text)
    if kind in _SERVER_ONLY or kind not in COMMAND_KINDS:
        return False
    rest = text.lstrip()[len(kind) + 1 :].strip()
    if kind == "init":
        words = rest.split()
        return not (len(words) == 3 and words[0] in ("l", "r"))
    if kind == "reconnect":
        words = rest.rstrip(")").split()
        return not (len(words) == 2 and words[0] in ("l", "r"))
    if kind in ("sense_body", "score"):
        return rest.startswith(")")
    return True


def parse_line(text: str, team: str | None = None, side: str | None = None) -> Message | Command:
    """Parse one logged line as a command or a server message, whichever its form says (a see
    for the viewer's `team` and `side`, as `parse_message` reads it)."""
    if is_command(text):
        return parse_command(text)
    return parse_message(text, team, side)
