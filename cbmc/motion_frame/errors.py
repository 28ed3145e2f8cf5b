"""Located problems of a motion-frame file: ``FILE:LINE:COL: what is wrong; what is allowed``."""

from __future__ import annotations

from dataclasses import dataclass

from cbmc.errors import CbmcError


@dataclass(frozen=True)
class Problem:
    file: str
    line: int  # 1-based
    column: int  # 1-based
    what: str
    allowed: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}: {self.what}; {self.allowed}"


class MotionFrameError(CbmcError, ValueError):
    """A motion-frame file could not be loaded; ``problems`` lists every problem found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))
