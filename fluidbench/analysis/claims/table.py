"""The claims table: one row per (claim, subject preset) of a run folder (:func:`claims_table`) or of a dynamic
folder alone (:func:`dynamic_claims_table`), and two tables' verdicts side by side (:func:`compare_verdicts`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from fluidbench.analysis.claims.baselines import (
    _Ctx,
    _folder_presets,
    _load,
    _valid,
    classify_presets,
    episode_kinds,
    fluid_families,
    preset_roles,
)
from fluidbench.analysis.claims.judges import (
    _as_configured,
    _collision_free,
    _dof,
    _dof_frame,
    _dynamic,
    _efficient,
    _real_time,
    _row,
    _scaling,
    _scaling_frame,
    _smooth,
    _with_setup,
    _worst_of,
)
from fluidbench.analysis.claims.registry import (
    CLAIM_REGISTRY,
    CLAIMS,
    COLUMNS,
    COMPARISONS,
    MIN_RUNS,
    NOT_MEASURED,
    REAL_TIME_S,
    TIME_FLOOR_S,
)
from fluidbench.analysis.stats import MIN_EVIDENCE


def dynamic_claims_table(dynamic: str | Path | pd.DataFrame, *, fluid_presets: Sequence[str] | None = None,
                         n_boot: int = 2000, seed: int = 0, min_evidence: int = MIN_EVIDENCE) -> pd.DataFrame:
    """The claims table of a dynamic folder alone: one "dynamic environments" row per fluid preset of its episodes
    (or per given preset), columns COLUMNS; the static claims need a run folder (``claims_table``)."""
    from fluidbench.analysis.episode_report import load_episodes

    episodes = load_episodes(dynamic)
    kinds = episode_kinds(episodes, preset_roles(episodes, _folder_presets(dynamic))) if len(episodes) else {}
    chosen = list(fluid_presets) if fluid_presets is not None else sorted(p for p, k in kinds.items() if k == "subject")
    rows = [_dynamic(episodes, preset, n_boot, seed, min_evidence, kinds) for preset in chosen] or [
        _row("dynamic", "-", NOT_MEASURED, "no fluid preset in the episodes")]
    return pd.DataFrame(rows, columns=list(COLUMNS))


# --------------------------------------------------------------------------------------------- the table
def claims_table(source: str | Path | pd.DataFrame, scaling: str | Path | pd.DataFrame | None = None, *,
                 dynamic: str | Path | pd.DataFrame | None = None, dof: str | Path | pd.DataFrame | None = None,
                 fluid_presets: Sequence[str] | None = None, n_boot: int = 2000, seed: int = 0,
                 real_time_s: float = REAL_TIME_S, min_runs: int = MIN_RUNS, min_evidence: int = MIN_EVIDENCE,
                 roles: dict[str, str] | None = None) -> pd.DataFrame:
    """The claims table of a run: one row per (claim, subject preset), columns COLUMNS.

    source: a result folder (DIR/runs.parquet), a runs.parquet/.csv file or the run DataFrame (docs/results.md columns).
    scaling: the scaling run (its folder, its run table, or the :func:`fluidbench.analysis.scaling_fit.scaling_table`), or None
    (the scaling claim is then "not measured"). dynamic: a dynamic folder (``fluidbench dynamic``), its episodes table
    or None (the "dynamic environments" claim is then "not measured"). dof: a DoF run (``fluidbench dof``: its folder,
    its run table or its :func:`fluidbench.analysis.dof_fit.dof_table`) or None ("extends to higher DoF" is then
    "not measured"). fluid_presets: the presets judged, each as
    it is (default: every subject of the run, role = "subject" (:func:`preset_roles`: the fluid presets and any
    other Python planner that does not say otherwise), with its resolution variants NAME@RES as configurations:
    each comparison claim and the real-time claim judge the strongest configuration on the claim's metric,
    :func:`strongest_fluid`, the collision-free claim every configuration). Every subject is judged against the
    strongest baseline (role = "baseline") of each kind. roles: preset -> role, over what the preset files say.
    Queries labelled unsolvable are left out. Bootstrap intervals are seeded (n_boot, seed), so the same input gives
    the same table.
    """
    runs = _load(source)
    if "solvable" in runs:
        runs = runs[runs["solvable"].astype("boolean").fillna(True).to_numpy(dtype=bool)]
    for col in ("problem", "query", "preset"):
        runs = runs.assign(**{col: runs[col].astype(str)})
    given = dict(roles or {})
    kinds = classify_presets(runs, {**preset_roles(runs, _folder_presets(source)), **given}) if len(runs) else {}
    families = ({p: [p] for p in fluid_presets} if fluid_presets is not None else fluid_families(kinds))
    chosen = list(families)
    ctx = _Ctx(runs, kinds, n_boot, seed, min_runs, min_evidence)
    table = _scaling_frame(scaling, n_boot, seed)
    scaling_roles = None if table is None else {**preset_roles(table, _folder_presets(scaling)), **given}
    dof_frame = _dof_frame(dof, n_boot, seed)
    dof_roles = None if dof_frame is None else {**preset_roles(dof_frame, _folder_presets(dof)), **given}
    episodes, episode_roles = None, None
    if dynamic is not None:
        from fluidbench.analysis.episode_report import load_episodes

        episodes = load_episodes(dynamic)
        episode_roles = episode_kinds(episodes, {**preset_roles(episodes, _folder_presets(dynamic)), **given}) \
            if len(episodes) else {}
    rows = []
    if not chosen:
        for key in CLAIMS:
            rows.append(_row(key, "-", NOT_MEASURED, "no fluid preset in the run"))
    smooth = lambda f: _valid(f)["smoothness"]  # noqa: E731 - the claims' metrics, to pick a fluid configuration
    for preset in chosen:
        configs = [c for c in families[preset] if c in kinds]
        if not configs:
            for key in CLAIMS:
                if key not in ("scaling", "dynamic", "dof"):
                    rows.append(_row(key, preset, NOT_MEASURED, f"{preset} is not in the run"))
            rows += [_dynamic(episodes, preset, n_boot, seed, min_evidence, episode_roles),
                 _scaling(table, preset, min_evidence, scaling_roles),
                 _dof(dof_frame, preset, min_evidence, dof_roles)]
            continue
        rows.append(_worst_of([_collision_free(ctx, c) for c in configs], preset))
        for claim in CLAIM_REGISTRY:  # the comparison claims, each on its strongest configuration
            if claim.metric == "smoothness":
                rows.append(_as_configured(ctx, preset, configs, smooth, COMPARISONS["smoothness"].floor,
                                           lambda c, cl=claim: _smooth(ctx, c, cl)))
            elif claim.metric == "time_s":
                rows.append(_as_configured(ctx, preset, configs,
                                           lambda f, q=claim.setup_share: _with_setup(f, "time_s", q),
                                           COMPARISONS["time_s"].floor, lambda c, cl=claim: _efficient(ctx, c, cl)))
        rows += [_as_configured(ctx, preset, configs, lambda f: _with_setup(f, "time_s", None), TIME_FLOOR_S,
                                lambda c: _real_time(ctx, c, real_time_s)),
                 _dynamic(episodes, preset, n_boot, seed, min_evidence, episode_roles),
                 _scaling(table, preset, min_evidence, scaling_roles),
                 _dof(dof_frame, preset, min_evidence, dof_roles)]
    order = {k: i for i, k in enumerate(CLAIMS)}
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    frame["_o"] = frame["key"].map(order)
    return frame.sort_values(["_o", "preset"], kind="stable").drop(columns="_o").reset_index(drop=True)


def compare_verdicts(first: pd.DataFrame, second: pd.DataFrame) -> pd.DataFrame:
    """Two claims tables side by side: claim, preset, verdict_first, verdict_second, same (bool), and the baselines
    each was judged against. A verdict that differs between two identical runs is not a verdict."""
    cols = ["key", "claim", "preset", "verdict", "compared"]
    both = first[cols].assign(_order=range(len(first))).merge(
        second[cols], on=["key", "claim", "preset"], how="outer", suffixes=("_first", "_second"))
    both = both.sort_values("_order", kind="stable", na_position="last").reset_index(drop=True)
    both["same"] = both["verdict_first"] == both["verdict_second"]
    return both[["claim", "preset", "verdict_first", "verdict_second", "same", "compared_first", "compared_second"]]
