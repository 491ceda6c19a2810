"""What the safe parser says when it refuses a text: the message and the span to highlight.

>>> exc = ParseError("unknown name 'I'", 3, "q1, pi", end=4)
>>> str(exc), exc.span
("unknown name 'I' at column 3; allowed: q1, pi", {'start': 2, 'end': 4})
"""

from __future__ import annotations

__all__ = ["ParseError"]


class ParseError(ValueError):
    """A malformed expression; the message names the problem and its column (1-based).

    ``start`` and ``end`` are the offending text's span as offsets into the text the
    student typed (0-based, ``end`` exclusive, in characters: ``text[start:end]``), or
    ``None`` when no part of the text is to blame (an empty answer). The parser fills them
    in from the tokens, in the coordinates of the original text even where it rewrote
    characters (``ẋ`` is read as ``x`` and a combining dot).
    """

    def __init__(
        self,
        message: str,
        column: int | None = None,
        allowed: str | None = None,
        *,
        end: int | None = None,
    ):
        self.message, self.allowed = message, allowed
        self.column = column
        self.start = None if column is None else column - 1
        if self.start is None:
            self.end = None
        else:  # one character when no end is given (the column's own)
            self.end = self.start + 1 if end is None else max(end, self.start)
        super().__init__(self._text())

    def _text(self) -> str:
        text = self.message
        if self.column is not None:
            text += f" at column {self.column}"
        if self.allowed:
            text += f"; allowed: {self.allowed}"
        return text

    def __str__(self) -> str:
        return self._text()

    def relocate(self, offsets: list[int]) -> ParseError:
        """Map the span from the normalized text to the original (``offsets[i]`` is where
        character ``i`` of the normalized text came from)."""
        if self.start is None or self.end is None:
            return self
        last = offsets[-1] if offsets else 0

        def at(i: int) -> int:
            return offsets[i] if i < len(offsets) else last + (i - len(offsets)) + 1

        start = at(self.start)
        end = at(self.end - 1) + 1 if self.end > self.start else start
        self.column, self.start, self.end = start + 1, start, end
        self.args = (self._text(),)
        return self

    @property
    def span(self) -> dict[str, int] | None:
        """``{"start": …, "end": …}`` for the API, or None."""
        if self.start is None or self.end is None:
            return None
        return {"start": self.start, "end": self.end}
