"""fluidbench.analysis.dof_fit: the growth fit against known exponentials, the per-(preset, n) table against
counts and intervals computed independently (binomial Wilson formula, numpy medians)."""

import math

import numpy as np
import pandas as pd
import pytest

from fluidbench.analysis import dof_fit as D
from fluidbench.analysis import scaling_fit as F


def synthetic_runs(rate: float, valid: dict[int, int], runs: int = 20, preset: str = "p", seed: int = 3,
                   t0: float = 1e-3) -> pd.DataFrame:
    """runs per n of an n-link family; the first valid[n] of them valid with time t0 exp(rate n) x lognormal noise,
    the rest unsolved."""
    rng = np.random.default_rng(seed)
    rows = []
    for n, k in valid.items():
        family = "walls" if n == 3 else f"walls-dof{n}"
        for i in range(runs):
            ok = i < k
            rows.append({"preset": preset, "planner": "og.X", "family": family, "solvable": True, "solved": ok,
                         "valid": ok if ok else pd.NA, "status": "EXACT_SOLUTION" if ok else "TIMEOUT",
                         "time_s": t0 * math.exp(rate * n) * rng.lognormal(0.0, 0.1) if ok else math.nan})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("rate", [-0.2, 0.0, 0.7])
def test_growth_rate_recovers_a_known_exponential(rate):
    table = D.dof_table(D.dof_runs(synthetic_runs(rate, {n: 20 for n in range(2, 8)})), n_boot=500)
    r, lo, hi = (table[c].iloc[0] for c in ("growth_rate", "growth_lo", "growth_hi"))
    assert r == pytest.approx(rate, abs=0.03) and lo <= rate <= hi and hi - lo < 0.1
    assert (table["growth_rate"] == r).all() and table["growth_dofs"].iloc[0] == "2,3,4,5,6,7"


def test_fit_log_slope_against_x_and_log_x():
    xs = [2, 3, 4, 5]
    samples = [[math.exp(0.5 * x)] * 3 for x in xs]  # exactly exponential: rate 0.5 per unit, no spread
    assert F.fit_log_slope(xs, samples, n_boot=50, log_x=False) == pytest.approx((0.5, 0.5, 0.5))
    power = [[x**2.0] * 3 for x in xs]  # exactly a power law: exponent 2
    assert F.fit_log_slope(xs, power, n_boot=50) == pytest.approx((2.0, 2.0, 2.0))
    assert F.fit_loglog_slope(xs, power, n_boot=50) == F.fit_log_slope(xs, power, n_boot=50)
    assert all(math.isnan(v) for v in F.fit_log_slope([2, 3], [[1.0], []], log_x=False))


def test_table_counts_wilson_and_medians_and_unfitted_growth():
    labelled = synthetic_runs(0.3, {2: 20, 4: 15, 6: 0}).assign(solvable=lambda f: f["family"] != "walls-dof4")
    other = pd.DataFrame([{"preset": "p", "family": "mixed-box-disk", "solved": True, "valid": True, "time_s": 1.0}])
    runs = D.dof_runs(pd.concat([labelled, other], ignore_index=True))
    assert sorted(runs["dof"].unique()) == [2, 6]  # queries labelled unsolvable and other families left out
    table = D.dof_table(D.dof_runs(synthetic_runs(0.3, {2: 20, 4: 15, 6: 0})), n_boot=200)
    row = table[table["dof"] == 4].iloc[0]
    p, n, z = 15 / 20, 20, 1.96  # the Wilson score interval, by its formula
    centre, half = (p + z * z / (2 * n)) / (1 + z * z / n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (
        1 + z * z / n)
    assert (row["valid"], row["runs"], row["valid_share"]) == (15, 20, 0.75)
    assert row["valid_lo"] == pytest.approx(centre - half) and row["valid_hi"] == pytest.approx(centre + half)
    times = synthetic_runs(0.3, {2: 20, 4: 15, 6: 0})
    assert row["time_s_median"] == pytest.approx(np.median(times.loc[(times["family"] == "walls-dof4")
                                                                     & times["solved"], "time_s"]))
    assert row["time_s_lo"] <= row["time_s_median"] <= row["time_s_hi"]
    none = table[table["dof"] == 6].iloc[0]
    assert none["valid"] == 0 and math.isnan(none["time_s_median"]) and table["growth_dofs"].iloc[0] == "2,4"
    one = D.dof_table(D.dof_runs(synthetic_runs(0.3, {2: 20, 4: 0})), n_boot=50)
    assert one["growth_rate"].isna().all() and one["growth_dofs"].iloc[0] == "2"  # one n: no fit
    assert "| p | 4 | 15/20 | 0.75" in D.render_dof(table)


def test_dof_of_family():
    assert [D.dof_of_family(f) for f in ("walls", "walls-dof2", "boxes-dof7", "mixed-box-disk", "x y")] == \
        [3, 2, 7, None, None]
