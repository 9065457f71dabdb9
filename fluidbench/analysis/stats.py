"""The statistics every table, verdict and figure shares (docs/results.md, "Statistics").

One definition each, used by ``report``, ``claims``, ``plot``, ``bench`` and the episode report:

- **Rates** with a Wilson 95 % interval (:func:`wilson_interval`).
- **Medians** with a seeded percentile-bootstrap 95 % interval and their n (:func:`bootstrap_median_ci`, :class:`Stat`).
- **Times of valid runs only** (:func:`valid_mask`): a time is the time of a path the harness accepted; a run that
  failed or returned a path the strict re-check rejects has no time. A configuration without a valid run has no
  time ("-"), never a number, so a planner that gives up at once cannot look fast.
- **Time to a valid path, failures censored at the budget** (:func:`censored_times`): every run counts, a failure
  as the budget (the solver-competition convention, PAR1). It reads speed and reliability together: when more than
  half the runs fail, its median is the budget itself (shown as ``>= budget``).
- **Minimum evidence** (:data:`MIN_EVIDENCE`, :func:`evidence_verdict`): a verdict needs at least MIN_EVIDENCE runs
  (or episodes) of every compared configuration on every query it is judged on; below that the verdict reads
  ``inconclusive (n = K)`` with K the smallest count. :data:`EVIDENCE_RULE` states it; docs, ``--help`` and the
  claims output print that one text.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "CENSORED_RULE",
    "EVIDENCE_RULE",
    "INCONCLUSIVE",
    "MIN_EVIDENCE",
    "VALID_TIME_RULE",
    "Stat",
    "as_float",
    "bootstrap_median_ci",
    "censored_times",
    "evidence_verdict",
    "flag",
    "inconclusive",
    "interval_text",
    "number_text",
    "solved_mask",
    "valid_mask",
    "wilson_interval",
]

MIN_EVIDENCE = 10
"""Runs (or episodes) needed per compared configuration and query before a verdict is given."""
INCONCLUSIVE = "inconclusive"
"""The verdict of a row judged on fewer than MIN_EVIDENCE runs or episodes (rendered with its n)."""

VALID_TIME_RULE = ("times (solve, first solution, setup, time to goal) are medians over valid runs only "
                   "(solved and passing the strict re-check; reached episodes), with a seeded bootstrap 95 % "
                   "interval and their n; without a valid run a time is '-', never a number")
CENSORED_RULE = ("time to a valid path counts every run, a failed or invalid run as the budget (the episode's "
                 "horizon for time to goal): the solver-competition convention; a median equal to the budget "
                 "(more than half the runs failed) reads '>= budget'")
EVIDENCE_RULE = (f"a verdict needs at least {MIN_EVIDENCE} runs (episodes) of every compared configuration on every "
                 "query it is judged on; with fewer the verdict reads 'inconclusive (n = K)', K the smallest count")


# ------------------------------------------------------------------------------------------------ values
def as_float(values: Any) -> np.ndarray:
    """values as floats, NaN where a value is missing or not a number (NA, None, text)."""
    if isinstance(values, np.ndarray) and values.dtype.kind == "f":
        return values.astype(float, copy=False)
    series = values if isinstance(values, pd.Series) else pd.Series(values, dtype=object)
    return np.asarray(pd.to_numeric(series, errors="coerce").to_numpy(dtype=float, na_value=np.nan), dtype=float)


def flag(series: pd.Series) -> np.ndarray:
    """A boolean column as a numpy array, NA as False."""
    return series.astype("boolean").fillna(False).to_numpy(dtype=bool)


def solved_mask(frame: pd.DataFrame) -> np.ndarray:
    """Per run: ``solved``, or where it is NA, status == EXACT_SOLUTION."""
    solved = frame["solved"].astype("boolean") if "solved" in frame else pd.Series(pd.NA, index=frame.index,
                                                                                    dtype="boolean")
    if "status" in frame:
        solved = solved.fillna(frame["status"].astype("string").eq("EXACT_SOLUTION").fillna(False).astype("boolean"))
    return solved.fillna(False).to_numpy(dtype=bool)


def valid_mask(frame: pd.DataFrame) -> np.ndarray:
    """Per run: solved (:func:`solved_mask`) AND passing the strict re-check (``valid``, NA as False)."""
    valid = flag(frame["valid"]) if "valid" in frame else np.zeros(len(frame), dtype=bool)
    return solved_mask(frame) & valid


def censored_times(times: Any, valid: Any, budget_s: Any) -> np.ndarray:
    """Time to a valid path per run, s: the run's time where it is valid, its budget (s) where it is not.

    ``budget_s`` is one number or one per run. A valid run without a finite time stays NaN (dropped by the
    statistics), a failed run without a finite budget too.
    """
    t = as_float(times)
    ok = np.asarray(valid, dtype=bool)
    budget = np.broadcast_to(as_float(np.atleast_1d(np.asarray(budget_s, dtype=object))), t.shape)
    return np.where(ok, t, budget)


# ------------------------------------------------------------------------------------------------ intervals
def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion successes / n; (nan, nan) when n == 0.

    z = 1.96 is the 95 % two-sided normal quantile (scipy's binomtest uses the exact 1.959964...).
    """
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError(f"successes={successes} outside [0, n={n}]")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def _finite(values: Any) -> np.ndarray:
    arr = as_float(values)
    return arr[np.isfinite(arr)]


def bootstrap_median_ci(values: Any, n_boot: int = 2000, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile-bootstrap interval for the median of ``values`` (NaN/NA dropped); (nan, nan) when empty.

    Resamples with a seeded ``numpy.random.default_rng(seed)``, so the same input gives the same interval.
    Vectorised in chunks of at most ~4M drawn values.
    """
    x = _finite(values)
    n = x.size
    if n == 0:
        return (math.nan, math.nan)
    if n == 1:
        return (float(x[0]), float(x[0]))
    rng = np.random.default_rng(seed)
    medians = np.empty(n_boot)
    chunk = max(1, 4_000_000 // n)
    for start in range(0, n_boot, chunk):
        stop = min(n_boot, start + chunk)
        idx = rng.integers(0, n, size=(stop - start, n))
        medians[start:stop] = np.median(x[idx], axis=1)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.percentile(medians, [100 * alpha, 100 * (1 - alpha)])
    return (float(lo), float(hi))


@dataclass(frozen=True)
class Stat:
    """A median with its bootstrap 95 % interval over n finite values (NaN when n == 0)."""

    median: float
    lo: float
    hi: float
    n: int

    @classmethod
    def of(cls, values: Any, n_boot: int = 2000, seed: int = 0) -> Stat:
        x = _finite(values)
        if len(x) == 0:
            return cls(math.nan, math.nan, math.nan, 0)
        lo, hi = bootstrap_median_ci(x, n_boot=n_boot, seed=seed)
        return cls(float(np.median(x)), lo, hi, len(x))

    def text(self, scale: float = 1.0, unit: str = "") -> str:
        """'median [lo, hi]' (times scale, with unit), '-' without a value."""
        if self.n == 0:
            return "-"
        return interval_text(self.median, self.lo, self.hi, scale) + unit


def number_text(v: float) -> str:
    """3 significant digits, no exponent from 1e-3 up; '-' for NaN."""
    if not np.isfinite(v):
        return "-"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 100:
        return f"{v:.0f}"
    if a >= 1e-3:
        return f"{v:.3g}"
    return f"{v:.2e}"


def interval_text(median: float, lo: float, hi: float, scale: float = 1.0) -> str:
    """'median [lo, hi]' times scale (:func:`number_text`); the median alone without a finite interval; '-' without
    a finite median."""
    if median is None or not np.isfinite(median):
        return "-"
    if lo is None or hi is None or not (np.isfinite(lo) and np.isfinite(hi)):
        return number_text(median * scale)
    return f"{number_text(median * scale)} [{number_text(lo * scale)}, {number_text(hi * scale)}]"


# ------------------------------------------------------------------------------------------------ evidence
def inconclusive(n: int) -> str:
    """The verdict text of a row judged on n < MIN_EVIDENCE runs or episodes."""
    return f"{INCONCLUSIVE} (n = {int(n)})"


def evidence_verdict(counts: Iterable[int], verdict: str, minimum: int = MIN_EVIDENCE) -> str:
    """``verdict`` when every count (runs or episodes of a compared configuration on a query) is at least
    ``minimum``, else ``inconclusive (n = K)`` with K the smallest count. No count at all leaves the verdict as it is
    (there was nothing to judge: the verdict already says so)."""
    counts = [int(c) for c in counts]
    if counts and min(counts) < minimum:
        return inconclusive(min(counts))
    return verdict
