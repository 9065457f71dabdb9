"""InputError: a bad input file (problem or preset), reported as one line "FILE: FIELD: REASON" and exit status 2."""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """A bad input file: `file`, `field` (dotted path) and `reason`; str() is "FILE: FIELD: REASON" (one line)."""

    def __init__(self, file: str | Path, field: str, reason: str) -> None:
        self.file = str(file)
        self.field = field
        self.reason = " ".join(str(reason).split())
        super().__init__(f"{self.file}: {self.field}: {self.reason}")
