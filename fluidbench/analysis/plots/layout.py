"""What every figure of a result folder shares: the file formats and names, saving, the stored columns read back
(paths, progress), the summary figures' groups and preset order, and panel grids."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

from fluidbench.analysis.style import RC

__all__ = ["FORMATS", "GROUPINGS", "save_figure"]

FORMATS = ("png", "pdf")
GROUPINGS = ("family", "problem", "query")
"""``--by``: summary figures per family, per problem, or per problem plus the per-query figures of every query."""


def _safe(name: object) -> str:
    """A file-name-safe form of a problem / query name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("_") or "unnamed"


def save_figure(fig: Figure, stem: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Save fig as stem.<fmt> for each format (PNG at RC's dpi; PDF without a creation date, so reruns are
    identical) and release it; the files written."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    with matplotlib.rc_context(RC):
        engine = fig.get_layout_engine()
        if isinstance(engine, ConstrainedLayoutEngine):  # laid out once, for every format
            engine.execute(fig)
            fig.set_layout_engine("none")
        for fmt in formats:
            path = stem.parent / f"{stem.name}.{fmt}"
            metadata = {"CreationDate": None} if fmt == "pdf" else None
            fig.savefig(path, bbox_inches="tight", metadata=metadata)
            out.append(path)
    if fig.canvas.manager is not None:  # a pyplot figure (made by a caller): pyplot holds it until closed
        import matplotlib.pyplot as plt

        plt.close(fig)
    return out


def _as_path(value: object) -> np.ndarray:
    """A stored path (list of waypoints, possibly numpy object arrays from parquet) as an (n, dof) float array."""
    return np.array([np.asarray(w, dtype=float) for w in value], dtype=float)


def _progress(text: object) -> np.ndarray:
    """The progress JSON ([[time_s, best_cost], ...]) as an (n, 2) array sorted by time; empty -> shape (0, 2)."""
    if text is None or (isinstance(text, float) and math.isnan(text)) or pd.isna(text) or not str(text).strip():
        return np.zeros((0, 2))
    try:
        samples = json.loads(str(text))
    except json.JSONDecodeError:
        return np.zeros((0, 2))
    rows = [(float(t), float(c) if c is not None else math.inf) for t, c in samples] if samples else []
    if not rows:
        return np.zeros((0, 2))
    a = np.array(rows, dtype=float)
    a[~np.isfinite(a[:, 1]), 1] = np.inf
    return a[np.argsort(a[:, 0], kind="stable")]


def _group_key(by: str) -> str:
    """The run column a summary figure is made per: family for ``family``, else problem."""
    if by not in GROUPINGS:
        raise ValueError(f"unknown grouping {by!r} (known: {', '.join(GROUPINGS)})")
    return "family" if by == "family" else "problem"


def _presets(frame: pd.DataFrame) -> list[str]:
    return sorted(frame["preset"].dropna().astype(str).unique())


def _panels(fig: Figure, count: int, rows: int, cols: int, sharex: bool = False, sharey: bool = False,
            xlabel: str | None = None) -> list[Axes]:
    """The first `count` axes of a rows x cols grid in reading order (the rest removed). Shared axes label their
    ticks on the outer panels only: x at the last panel of each column (with xlabel), y in the first column."""
    grid = fig.subplots(rows, cols, squeeze=False, sharex=sharex, sharey=sharey)
    for ax in grid.flat[count:]:
        ax.remove()
    used = list(grid.flat[:count])
    for k, ax in enumerate(used):
        bottom = k + cols >= count
        ax.tick_params(labelbottom=bottom or not sharex, labelleft=k % cols == 0 or not sharey)
        if xlabel and (bottom or not sharex):
            ax.set_xlabel(xlabel)
    return used
