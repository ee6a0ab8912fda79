"""S-expressions, the syntax of every rcssserver message.

>>> parse_sexpr('(init l 1 before_kick_off)')
['init', 'l', '1', 'before_kick_off']
>>> parse_sexpr('(say "hi there")')
['say', '"hi there"']
"""

from __future__ import annotations

import re

from understudy.protocol.errors import ProtocolError

__all__ = ["SExpr", "clean", "format_sexpr", "parse_sexpr", "split_commands"]

SExpr = str | list["SExpr"]

# Atoms: a quoted string (escapes allowed) or a run of anything but space and parentheses.
_TOKEN = re.compile(r'\s*(?:(\()|(\))|("(?:[^"\\]|\\.)*")|([^\s()"]+))')


def clean(raw: str | bytes) -> str:
    """A datagram as text: NUL padding and surrounding white space removed.

    >>> clean(b'(see 0)\\x00\\x00')
    '(see 0)'
    """
    if isinstance(raw, bytes):
        raw = raw.decode("utf-8", errors="replace")
    return raw.replace("\x00", "").strip()


# The fast path tokenises in one C-level call; a lone quote is the only character no other
# alternative takes, and it sends the text to the precise scanner, which locates the error.
_FAST = re.compile(r'\(|\)|"(?:[^"\\]|\\.)*"|[^\s()"]+|"')


def parse_sexpr(text: str) -> SExpr:
    """Parse one complete s-expression; anything after it but white space is an error."""
    stack: list[list[SExpr]] = []
    result: SExpr | None = None
    for tok in _FAST.findall(text):
        if tok == "(":
            if result is not None:
                return _parse_located(text)
            stack.append([])
        elif tok == ")":
            if not stack:
                return _parse_located(text)
            done = stack.pop()
            if stack:
                stack[-1].append(done)
            else:
                result = done
        elif tok == '"' or not stack:
            return _parse_located(text)
        else:
            stack[-1].append(tok)
    if stack or result is None:
        return _parse_located(text)
    return result


def _parse_located(text: str) -> SExpr:
    """The precise scanner: the same grammar, token by token, so an error names its position."""
    stack: list[list[SExpr]] = []
    result: SExpr | None = None
    pos = 0
    n = len(text)
    while pos < n:
        m = _TOKEN.match(text, pos)
        if m is None:
            if text[pos:].strip() == "":
                break
            raise ProtocolError("unexpected character", text, pos)
        if m.end() == pos:
            break
        start = m.start(m.lastindex) if m.lastindex else pos
        pos = m.end()
        if result is not None:
            raise ProtocolError("text after the closing parenthesis", text, start)
        if m.group(1):
            stack.append([])
        elif m.group(2):
            if not stack:
                raise ProtocolError("unbalanced ')'", text, start)
            done = stack.pop()
            if stack:
                stack[-1].append(done)
            else:
                result = done
        else:
            atom = m.group(3) or m.group(4)
            if not stack:
                raise ProtocolError("atom outside parentheses", text, start)
            stack[-1].append(atom)
    if stack:
        raise ProtocolError("missing ')'", text, n)
    if result is None:
        raise ProtocolError("empty message", text, 0)
    return result


def format_sexpr(expr: SExpr) -> str:
    """The text of an s-expression; the inverse of `parse_sexpr` up to white space."""
    if isinstance(expr, str):
        return expr
    return "(" + " ".join(format_sexpr(e) for e in expr) + ")"


def split_commands(text: str) -> list[str]:
    """The top-level s-expressions of a datagram (a client may send several at once), and any
    text between them as parts of its own.

    >>> split_commands('(dash 100)(turn_neck 10) junk')
    ['(dash 100)', '(turn_neck 10)', 'junk']
    """
    out: list[str] = []
    depth = 0
    start = 0
    in_str = False
    escaped = False  # inside a string, after a backslash: as `parse_sexpr` reads escapes
    for i, ch in enumerate(text):
        if in_str:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_str = False
            continue
        if ch == '"':
            in_str = True
        elif ch == "(":
            if depth == 0:
                rest = text[start:i].strip()
                if rest:
                    out.append(rest)
                start = i
            depth += 1
        elif ch == ")" and depth > 0:
            depth -= 1
            if depth == 0:
                out.append(text[start : i + 1])
                start = i + 1
    rest = text[start:].strip()
    if rest:
        out.append(rest)
    return out
