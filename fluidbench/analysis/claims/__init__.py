"""The paper's claims, checked against a run: ``fluidbench claims DIR`` (docs/cli.md, "fluidbench claims").

:func:`claims_table` turns a run table (docs/results.md columns) — and, for the last claims, a scaling run
(:mod:`fluidbench.studies.scaling`) and a dynamic folder — into one row per (claim, subject preset) with the measured
evidence (medians with seeded bootstrap 95 % intervals, rates with Wilson 95 % intervals, the baseline it was judged
against), the rule applied and a verdict: ``holds``, ``holds with caveats``, ``does not hold``, ``not measured`` (a
needed input is missing) or ``inconclusive (n = K)`` (too few runs). :func:`render_claims` prints it.

Who is judged: every preset whose role is ``subject`` (:func:`preset_roles`; docs/planners.md, "Roles"), against the
strongest ``baseline`` of each kind (:func:`strongest_baseline`); a subject's resolution variants NAME@RES are its
configurations (:func:`strongest_fluid`).

The claims are data: :data:`CLAIM_REGISTRY` holds one :class:`Claim` per claim (key, words, the paper's words, rule
text); the comparison claims are generated from (metric, rival kind, setup share) by :func:`comparison_claim`, their
rule texts rendered from the same fields. The rules' texts — those and :data:`GENERAL_RULES` — are printed from that
one source by :func:`rules_markdown` (``fluidbench claims --rules``, ``--help``, docs/cli.md and the claims output);
why each rule is what it is: docs/design.md, "Verdicts".

The package, by job: :mod:`~fluidbench.analysis.claims.registry` (the claims as data, the rules' texts),
:mod:`~fluidbench.analysis.claims.baselines` (roles, kinds, the strongest configurations),
:mod:`~fluidbench.analysis.claims.judges` (one judge per claim; a package by kind of claim),
:mod:`~fluidbench.analysis.claims.table` (the table) and :mod:`~fluidbench.analysis.claims.render` (text and files).
Every name is imported from here.
"""

from __future__ import annotations

from fluidbench.analysis.claims.baselines import (
    Baseline,
    _less_valid,  # noqa: F401 - the tests' handle on the validity rule
    classify_presets,
    episode_kinds,
    fluid_families,
    preset_roles,
    strongest_baseline,
    strongest_fluid,
)
from fluidbench.analysis.claims.judges import compare, dynamic_verdict
from fluidbench.analysis.claims.registry import (
    CAVEATS,
    CLAIM_REGISTRY,
    CLAIMS,
    COLUMNS,
    COMPARISONS,
    DYNAMIC_REAL_TIME_FAILS,
    DYNAMIC_REAL_TIME_HOLDS,
    FAILS,
    GENERAL_RULES,
    HOLDS,
    LINEAR_SLOPE,
    MAX_DETAILS,
    MIN_RATIO,
    MIN_RUNS,
    NOT_MEASURED,
    REAL_TIME_S,
    RIVALS,
    RULES,
    SETUP_QUERIES,
    TIME_FLOOR_S,
    Claim,
    Comparison,
    comparison_claim,
    rules_markdown,
)
from fluidbench.analysis.claims.render import render_claims, write_claims
from fluidbench.analysis.claims.table import claims_table, compare_verdicts, dynamic_claims_table
from fluidbench.analysis.stats import EVIDENCE_RULE, MIN_EVIDENCE, Stat
from fluidbench.analysis.stats import number_text as _fmt  # noqa: F401 - the tests' number format
from fluidbench.bench.metrics import SMOOTHNESS_FLOOR

__all__ = [
    "Baseline",
    "CAVEATS",
    "CLAIMS",
    "CLAIM_REGISTRY",
    "COLUMNS",
    "COMPARISONS",
    "Claim",
    "Comparison",
    "DYNAMIC_REAL_TIME_FAILS",
    "DYNAMIC_REAL_TIME_HOLDS",
    "EVIDENCE_RULE",
    "FAILS",
    "GENERAL_RULES",
    "HOLDS",
    "LINEAR_SLOPE",
    "MAX_DETAILS",
    "MIN_EVIDENCE",
    "MIN_RATIO",
    "MIN_RUNS",
    "NOT_MEASURED",
    "REAL_TIME_S",
    "RIVALS",
    "RULES",
    "SETUP_QUERIES",
    "SMOOTHNESS_FLOOR",
    "Stat",
    "TIME_FLOOR_S",
    "claims_table",
    "classify_presets",
    "compare",
    "compare_verdicts",
    "comparison_claim",
    "dynamic_claims_table",
    "dynamic_verdict",
    "episode_kinds",
    "fluid_families",
    "preset_roles",
    "render_claims",
    "rules_markdown",
    "strongest_baseline",
    "strongest_fluid",
    "write_claims",
]
