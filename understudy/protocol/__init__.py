"""The rcssserver protocol (versions 5 to 19): server messages, client commands, see messages.

Parsed into typed values and formatted back to the text the server sends or accepts.
Malformed input raises `ProtocolError` (`errors`); an unknown message kind is kept as raw text.

- `sexpr`: S-expressions, the syntax of every message, and a datagram split into several;
- `commands`: client commands, parsed and formatted back;
- `messages`: server messages as typed values, every kind told apart;
- `see`: the `see` message, the hot path, parsed straight into a `Scene`;
- `see_reference`: a second see parser written for clarity, the fast one's oracle;
- `lines`: a logged line's direction told from its form.

Layer 1 of the core: imports `understudy.soccer` only.
"""

from understudy.protocol.commands import (
    ACTION_KINDS,
    BODY_KINDS,
    COMMAND_KINDS,
    Command,
    format_command,
    parse_command,
)
from understudy.protocol.errors import ProtocolError
from understudy.protocol.lines import is_command, parse_line
from understudy.protocol.messages import (
    ChangePlayerType,
    ErrorMessage,
    Hear,
    Init,
    Message,
    Ok,
    PlayerParam,
    PlayerType,
    Reconnect,
    See,
    SenseBody,
    ServerParam,
    Skimmed,
    Think,
    Unknown,
    WarningMessage,
    message_kind,
    parse_message,
    skim,
)
from understudy.protocol.see import parse_see
from understudy.protocol.sexpr import clean, format_sexpr, parse_sexpr, split_commands

__all__ = [
    "ACTION_KINDS",
    "BODY_KINDS",
    "COMMAND_KINDS",
    "ChangePlayerType",
    "Command",
    "ErrorMessage",
    "Hear",
    "Init",
    "Message",
    "Ok",
    "PlayerParam",
    "PlayerType",
    "ProtocolError",
    "Reconnect",
    "See",
    "SenseBody",
    "ServerParam",
    "Skimmed",
    "Think",
    "Unknown",
    "WarningMessage",
    "clean",
    "format_command",
    "format_sexpr",
    "is_command",
    "message_kind",
    "parse_command",
    "parse_line",
    "parse_message",
    "parse_see",
    "parse_sexpr",
    "skim",
    "split_commands",
]
