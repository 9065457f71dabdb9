"""Progress of long commands on stderr: a tqdm bar with ETA on a terminal, a plain line now and then otherwise.

A log file or a pipe (CI, ``make bench | tee``) gets one line every ``every_s`` seconds and one at the end
("fluidbench: 120/760 runs, 1m20s elapsed, ~7m05s left"), so a long suite is never silent and never fills a log
with carriage returns.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

from tqdm import tqdm

__all__ = ["LineProgress", "progress_bar"]


def _duration(seconds: float) -> str:
    """'1h02m', '7m05s' or '42s'."""
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    return f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


class LineProgress:
    """A progress counter that prints a line (done/total, elapsed, remaining) at most every ``every_s`` seconds."""

    def __init__(self, total: int, initial: int = 0, unit: str = "run", file: IO[str] | None = None,
                 every_s: float = 30.0) -> None:
        self.total, self.n, self.unit = int(total), int(initial), unit
        self._start_n = self.n
        self._file = file if file is not None else sys.stderr
        self._every = float(every_s)
        self._began = self._last = time.monotonic()
        self._postfix = ""

    def set_postfix_str(self, text: str) -> None:
        """What is being worked on, shown in the next line."""
        self._postfix = text

    def update(self, n: int = 1) -> None:
        """n more done; a line when every_s seconds have passed since the last one."""
        self.n += n
        now = time.monotonic()
        if now - self._last >= self._every:
            self._last = now
            self._line(now)

    def close(self) -> None:
        """The last line (only if anything was done)."""
        if self.n > self._start_n:
            self._line(time.monotonic())
            self._start_n = self.n

    def line(self, now: float) -> str:
        """The progress line at monotonic time ``now``."""
        elapsed = now - self._began
        done = self.n - self._start_n
        left = (self.total - self.n) * elapsed / done if done > 0 else float("nan")
        text = f"fluidbench: {self.n}/{self.total} {self.unit}s, {_duration(elapsed)} elapsed"
        if done > 0 and self.n < self.total:
            text += f", ~{_duration(left)} left"
        return text + (f" ({self._postfix})" if self._postfix and self.n < self.total else "")

    def _line(self, now: float) -> None:
        print(self.line(now), file=self._file, flush=True)


def progress_bar(total: int, initial: int = 0, unit: str = "run", file: IO[str] | None = None) -> Any:
    """A tqdm bar with ETA when ``file`` (default stderr) is a terminal, else a :class:`LineProgress`."""
    file = file if file is not None else sys.stderr
    if file.isatty():
        return tqdm(total=total, initial=initial, unit=unit, file=file, dynamic_ncols=True)
    return LineProgress(total, initial, unit, file)
