"""The one error the protocol layer raises for malformed input."""

from __future__ import annotations

__all__ = ["ProtocolError"]


class ProtocolError(ValueError):
    """A message that does not follow the protocol grammar.

    It names the position (0-based character offset) where parsing failed and, when the caller
    knows it, the source (a file name) and the line number.
    """

    def __init__(
        self,
        reason: str,
        text: str,
        position: int,
        *,
        source: str | None = None,
        line: int | None = None,
    ) -> None:
        self.reason = reason
        self.text = text
        self.position = position
        self.source = source
        self.line = line
        super().__init__(self._describe())

    def _describe(self) -> str:
        where = []
        if self.source is not None:
            where.append(self.source)
        if self.line is not None:
            where.append(f"line {self.line}")
        where.append(f"position {self.position}")
        snippet = self.text[max(0, self.position - 20) : self.position + 20]
        return f"{', '.join(where)}: {self.reason} (near {snippet!r})"

    def located(self, *, source: str | None = None, line: int | None = None) -> ProtocolError:
        """The same error with the file and line it came from."""
        return ProtocolError(
            self.reason,
            self.text,
            self.position,
            source=source if source is not None else self.source,
            line=line if line is not None else self.line,
        )
