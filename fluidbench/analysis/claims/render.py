"""The claims table as text (md, summary, latex, csv: :func:`render_claims`) and written into a result folder
(:func:`write_claims`: claims.md and claims.csv)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from fluidbench.analysis.claims.registry import GENERAL_RULES
from fluidbench.analysis.claims.table import claims_table, dynamic_claims_table
from fluidbench.analysis.render import render_table


# --------------------------------------------------------------------------------------------- rendering
FORMATS: tuple[str, ...] = ("md", "summary", "latex", "csv")
"""The formats of :func:`render_claims`."""
_COLUMNS = ["claim", "preset", "verdict", "evidence"]
_LATEX_COLUMNS = "p{3.2cm}p{1.8cm}p{2.2cm}p{8.5cm}"


def render_claims(table: pd.DataFrame, fmt: str = "md") -> str:
    """The claims table as text. md: a pipe table (claim, preset, verdict, evidence) followed by the rules and the
    paper's words per claim; summary: one row per claim, a column per preset with its verdict and headline;
    latex: a booktabs longtable-free tabular with wrapped columns (needs booktabs); csv: every column."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; use md, summary, latex or csv")
    if fmt == "csv":
        return render_table(table, "csv")
    if fmt == "summary":
        return _render_summary(table)
    if fmt == "latex":
        return render_table(table[_COLUMNS].astype(str), "latex", latex_columns=_LATEX_COLUMNS)
    shown = table[_COLUMNS].astype(str).assign(verdict=[f"**{v}**" for v in table["verdict"]])
    lines = [render_table(shown, "md"), "", "Rules (each comparison is against the strongest baseline named in the "
             "evidence):", ""]
    lines += [f"- **{name}**: {text}." for name, text in GENERAL_RULES if name in ("evidence", "times")
              or not set(table["key"]) <= {"dynamic"}]
    seen = set()
    for _, r in table.iterrows():
        if r["key"] in seen:
            continue
        seen.add(r["key"])
        lines.append(f"- **{r['claim']}** — the paper: {r['paper']}. Rule: {r['rule']}.")
    return "\n".join(lines)


def _render_summary(table: pd.DataFrame) -> str:
    """One markdown row per claim, one column per judged preset (``**verdict**: headline``) and the baselines
    the first preset was judged against: the claims at a glance (the README's table)."""
    presets = list(dict.fromkeys(table["preset"].astype(str)))
    rows = []
    for key in dict.fromkeys(table["key"]):
        judged = table[table["key"] == key].set_index("preset")
        cells = []
        for p in presets:
            if p not in judged.index:
                cells.append("-")
                continue
            r = judged.loc[p]
            cells.append(f"**{r['verdict']}**" + (f": {r['headline']}" if r["headline"] else ""))
        against = next((judged.loc[p, "compared"] for p in presets if p in judged.index and judged.loc[p, "compared"]),
                       "")
        rows.append([judged["claim"].iloc[0], *cells, against or "-"])
    columns = ["claim of the paper", *(f"`{p}`" for p in presets), "judged against"]
    return render_table(pd.DataFrame(rows, columns=columns), "md")


def write_claims(result_dir: str | Path, scaling: str | Path | pd.DataFrame | None = None, fmt: str = "md",
                 dynamic: str | Path | pd.DataFrame | None = None, **options: Any) -> str:
    """claims_table of DIR rendered in fmt; md is also written to DIR/claims.md (csv to DIR/claims.csv).

    DIR may be a dynamic folder (episodes.parquet, no runs.parquet): its table is :func:`dynamic_claims_table`
    (the dynamic claim only; scaling and dynamic must then be None)."""
    result_dir = Path(result_dir)
    alone = (result_dir / "episodes.parquet").is_file() and not (result_dir / "runs.parquet").is_file()
    if alone:
        if scaling is not None or dynamic is not None:
            raise ValueError(f"{result_dir} is a dynamic folder: give a run folder as DIR to add a scaling or "
                             "dynamic run")
        table = dynamic_claims_table(result_dir, **{k: v for k, v in options.items()
                                                    if k in ("fluid_presets", "n_boot", "seed", "min_evidence")})
    else:
        table = claims_table(result_dir, scaling, dynamic=dynamic, **options)
    text = render_claims(table, fmt)
    if fmt == "md":
        header = ("# The paper's claims, measured\n\nFrom the " + ("episodes" if alone else "run") + " in this folder"
                  + (f" and the scaling run {scaling}" if isinstance(scaling, (str, Path)) else "")
                  + (f" and the dynamic run {dynamic}" if isinstance(dynamic, (str, Path)) else "")
                  + (f" and the DoF run {options['dof']}" if isinstance(options.get("dof"), (str, Path)) else "")
                  + ". Verdicts: holds / holds with caveats / does not hold / not measured.\n\n")
        (result_dir / "claims.md").write_text(header + text + "\n", encoding="utf-8")
        table.to_csv(result_dir / "claims.csv", index=False)
    return text
