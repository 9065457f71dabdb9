"""fluidbench.analysis.scaling_fit: the log-log slope fit (against known power laws)."""

import math

import numpy as np
import pytest

from fluidbench.analysis import scaling_fit as F


@pytest.mark.parametrize("slope", [0.5, 1.0, 1.7])
def test_fit_recovers_a_known_slope(slope):
    rng = np.random.default_rng(7)
    counts = [1, 2, 4, 8, 16, 32, 64]
    samples = [2e-4 * n**slope * rng.lognormal(0.0, 0.1, size=15) for n in counts]
    s, lo, hi = F.fit_loglog_slope(counts, samples, n_boot=500, seed=1)
    assert s == pytest.approx(slope, abs=0.05)
    assert lo <= slope <= hi and hi - lo < 0.2
    assert F.fit_loglog_slope(counts, samples, n_boot=500, seed=1) == (s, lo, hi)  # seeded


def test_fit_drops_empty_counts_and_needs_two():
    s, lo, hi = F.fit_loglog_slope([1, 2, 4], [[1.0, 1.0], [], [4.0, 4.0]], n_boot=100)
    assert s == pytest.approx(1.0) and lo == pytest.approx(1.0) and hi == pytest.approx(1.0)
    assert all(math.isnan(v) for v in F.fit_loglog_slope([1, 2], [[1.0], [np.nan, -1.0]]))
