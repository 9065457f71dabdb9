"""The claims as data (docs/design.md, "Verdicts"): the verdict words, the rules' thresholds, one :class:`Claim` per
claim in :data:`CLAIM_REGISTRY` (the comparison claims generated from (metric, rival kind, setup share) by
:func:`comparison_claim`), the general rules, and :func:`rules_markdown`, the one source of every rule's text."""

from __future__ import annotations

from dataclasses import dataclass

from fluidbench.analysis.stats import CENSORED_RULE, EVIDENCE_RULE, VALID_TIME_RULE
from fluidbench.bench.metrics import SMOOTHNESS_FLOOR

HOLDS = "holds"
CAVEATS = "holds with caveats"
FAILS = "does not hold"
NOT_MEASURED = "not measured"

REAL_TIME_S = 0.010
"""Real-time threshold, s: one cycle of a 100 Hz loop (see the module docstring)."""
MIN_RUNS = 5
"""Values needed on each side of a comparison (fewer: the bootstrap interval of a median means little)."""
MIN_RATIO = 1.1
"""Effect size: a difference counts only when the larger median is at least this many times the smaller one."""
TIME_FLOOR_S = 1e-6
"""Times below 1 us are not told apart when a baseline is scored (perf_counter around a Python call)."""
SETUP_QUERIES = (10, 1)
"""Queries per scene over which setup_s is shared in the setup-counted efficiency claims."""
DYNAMIC_REAL_TIME_HOLDS = 0.95
"""Dynamic claim: "holds" needs the Wilson lower bound of the share of real-time episodes (compute p99 <= dt) here."""
DYNAMIC_REAL_TIME_FAILS = 0.5
"""Dynamic claim: with the share's Wilson upper bound below this the claim does not hold."""
LINEAR_SLOPE = 1.0
"""The log-log slope of 'proportional to the number of obstacles'."""
MAX_DETAILS = 6
"""Per-query evidence is listed for at most this many (problem, query) groups; beyond, counts only."""

@dataclass(frozen=True)
class Claim:
    """One claim of the paper as tested: ``key`` (the ``key`` column), ``claim`` (as tested), ``paper`` (the paper's
    words), ``rule`` (the rule applied, in words). A *comparison claim* also has ``metric`` (COMPARISONS: what is
    compared), ``rival`` (the baseline kind: "first" or "anytime") and ``setup_share`` (setup_s shared by that many
    queries per scene; None: planning time only); its texts are rendered from those fields (:func:`comparison_claim`)."""

    key: str
    claim: str
    paper: str
    rule: str
    metric: str | None = None
    rival: str | None = None
    setup_share: int | None = None


@dataclass(frozen=True)
class Comparison:
    """How a comparison claim of one metric reads and is judged: the key's stem ("smooth" -> smooth_first, ...), the
    claim's words and the paper's, the per-query outcome words, the floor below which medians tie (and the lowest
    value a baseline's score takes), and the evidence's display scale and unit."""

    stem: str
    claim: str
    paper: str
    words: dict[str, str]
    floor: float
    scale: float
    unit: str


_AGAINST = ("against the strongest baseline of its kind (best on the metric among the configurations, over "
            "checkers and resolutions, whose valid rate is not below the fluid preset's with separated Wilson 95 % "
            "intervals); per query a difference needs "
            "separated 95 % bootstrap intervals of the medians and a >= 10 % ratio of medians; holds if better on "
            "every query, does not hold if better on none or worse at least as often")
_COMMON = {"no_mine": "no fluid value", "no_theirs": "no value", "few": "too few runs"}
COMPARISONS: dict[str, Comparison] = {
    "smoothness": Comparison("smooth", "natural, smooth motion", "\"a natural and continuous trajectory in C-space\" "
                             "(Sec. 5)", {"better": "smoother", "worse": "rougher", "same": "indistinguishable",
                                          **_COMMON}, SMOOTHNESS_FLOOR, 1.0, ""),
    "time_s": Comparison("efficient", "computationally efficient", "\"preserves the high computational efficiency "
                         "of fluid motion planning\" (Sec. 5)", {"better": "faster", "worse": "slower",
                                                                 "same": "indistinguishable", **_COMMON},
                         TIME_FLOOR_S, 1e3, " ms"),
}
"""metric -> how its comparison claims read and are judged (smoothness: the ``smoothness`` column of valid runs;
time_s: time_s of valid runs, the anytime rival's first_solution_s)."""
RIVALS = ("first", "anytime")
"""The baseline kinds a comparison claim is judged against: first-solution planners, anytime planners."""


def _comparison_rule(metric: str, rival: str, share: int | None) -> str:
    """The rule text of a comparison claim, from its fields ("as above" after the claim it follows)."""
    if metric == "smoothness":
        return (f"smoothness (OMPL's formula on the path resampled every 0.05 rad, lower = smoother; valid runs; "
                f"differences <= {SMOOTHNESS_FLOOR:g} do not count) " + _AGAINST if rival == "first"
                else "as above, against planners that run to the budget")
    setup = "" if share is None else (" + setup_s" if share == 1 else f" + setup_s / {share}")
    if rival == "first":
        return ("median time_s of valid runs " + _AGAINST + "; caveat if it holds on time_s but not on "
                "time_s + recheck_s" if share is None else f"time_s{setup} of valid runs, on both sides, " + _AGAINST)
    return ("fluid time_s vs the anytime planner's first_solution_s (valid runs) " + _AGAINST if share is None
            else f"as above,{setup} on both sides")


def comparison_claim(metric: str, rival: str, share: int | None = None) -> Claim:
    """The comparison claim of ``metric`` (COMPARISONS) against the strongest ``rival`` (RIVALS) baseline, setup_s
    shared by ``share`` queries per scene (None: planning time only), its key and texts rendered from the fields."""
    c = COMPARISONS[metric]
    versus = f"vs {_kind_label(rival)} planners"
    if share is None:
        detail = "" if metric != "time_s" else (" (planning time)" if rival == "first"
                                                else " (their time to first solution)")
    else:
        detail = ", setup per query" if share == 1 else f", setup shared by {share} queries"
    key = f"{c.stem}_{rival}" + ("" if share is None else f"_setup{share}")
    return Claim(key, f"{c.claim}: {versus}{detail}", c.paper, _comparison_rule(metric, rival, share), metric,
                 rival, share)


def _kind_label(kind: str) -> str:
    return "first-solution" if kind == "first" else "anytime"


CLAIM_REGISTRY: tuple[Claim, ...] = (
    Claim("collision_free",
          "collision-free paths",
          "\"generating collision free trajectories for rigid link manipulators\" (Sec. 5)",
          "does not hold if any solved path fails the strict FCL re-check; caveats if some runs are unsolved; holds"
          " if all runs solved and all paths pass"),
    *(comparison_claim("smoothness", rival) for rival in RIVALS),
    *(comparison_claim("time_s", rival, share) for rival in RIVALS for share in (None, *SETUP_QUERIES)),
    Claim("real_time",
          "suitable for real time",
          "\"designed to be computationally efficient for real-time implementation\" (Abstract)",
          "per query, on the 95 % bootstrap interval of the median vs 10 ms (100 Hz): holds if every query's upper "
          "bound of time_s + recheck_s, and of time_s + recheck_s + setup_s, is below; does not hold if no query's "
          "upper bound of time_s is below, or queries above (lower bound of time_s, or no valid path) are at least "
          "as many; caveats otherwise; medians only, never a single run"),
    Claim("dynamic",
          "dynamic environments",
          "\"designed to be computationally efficient for real-time implementation and dynamic environments\" "
          "(Abstract)",
          "closed-loop episodes (fluidbench dynamic): the fluid preset's success rate (reached / episodes, Wilson "
          "95 %) against the strongest OMPL (preset, policy) configuration of the same folder (the highest success "
          "rate; ties: fewer collisions, then name); a difference needs separated intervals; real time = share of "
          "the fluid episodes whose compute p99 <= the control period dt (Wilson 95 %); holds if not "
          "separated-worse and the share's lower bound is >= 95 %; does not hold if separated-worse or its upper "
          "bound is < 50 %; caveats otherwise; not measured without episodes or without an OMPL configuration"),
    Claim("scaling",
          "cost proportional to the number of obstacles",
          "\"the computational cost of the algorithm is proportional to the number of obstacles\" (Sec. 5)",
          "log-log slopes vs N (bootstrap 95 %) of time per query and per velocity evaluation, over all N and over "
          "N >= 8: any interval above 1 = super-linear (does not hold); the per-query interval over N >= 8 (else "
          "over all N) containing 1 = linear (holds); otherwise caveats"),
    Claim("dof",
          "extends to higher DoF",
          "\"future work will focus on ... the extension to different manipulator topologies, particularly those "
          "with higher degrees-of-freedoms\" (Sec. 6)",
          "fluidbench dof (the same kind of walls scene with n links, total reach fixed): per n, the fluid preset's "
          "valid share (Wilson 95 %) against the strongest baseline of the folder (the highest valid share pooled "
          "over every n; ties: lower median time of valid runs, then name); does not hold if at any n its share is "
          "separated-worse (its upper bound below the baseline's lower bound); caveats if never separated-worse but "
          "its growth rate (slope of log median time of valid runs against n, bootstrap 95 %) is separated above "
          "the baseline's or is not measured (valid runs at fewer than two n); holds otherwise; not measured "
          "without a DoF run, without the preset in it or without a baseline"),
)
"""Every claim, in table order: the absolute claims and the comparison claims generated from (metric, rival kind,
setup share)."""
CLAIMS: dict[str, tuple[str, str]] = {c.key: (c.claim, c.paper) for c in CLAIM_REGISTRY}
"""key -> (claim as tested, the paper's words), from CLAIM_REGISTRY."""
RULES: dict[str, str] = {c.key: c.rule for c in CLAIM_REGISTRY}
"""key -> the rule text, from CLAIM_REGISTRY."""

COLUMNS = ("claim", "preset", "verdict", "evidence", "compared", "problems", "rule", "paper", "key", "headline")
GENERAL_RULES: tuple[tuple[str, str], ...] = (
    ("evidence", EVIDENCE_RULE),
    ("times", VALID_TIME_RULE),
    ("time to valid", CENSORED_RULE),
    ("configurations", "a fluid preset's resolution variants NAME@RES in the run are its configurations, as a "
                       "baseline's checkers and resolutions are: each comparison claim and the real-time claim judge "
                       "its strongest one by the baseline's rule (best on the claim's metric among those whose valid "
                       "rate is not below the most valid one's, separated Wilson 95 % intervals), the collision-free "
                       "claim every one; the evidence names the configuration and the baseline"),
    ("differences", f"a difference needs separated 95 % intervals and a >= {round((MIN_RATIO - 1) * 100)} % ratio of "
                    f"medians, and at least {MIN_RUNS} valid values on each side of a query (fewer: that query is "
                    "not counted)"),
)
"""The rules every claim follows, (name, text): printed by ``claims`` output, ``claims --help`` and docs/cli.md."""


def rules_markdown() -> str:
    """Every rule as a markdown list: the general rules, then one item per claim (its RULES text). The one source of
    the rule texts in the claims output, ``fluidbench claims --help`` and docs/cli.md (tests/test_docs.py)."""
    lines = [f"- **{name}**: {text}." for name, text in GENERAL_RULES]
    lines += [f"- **{c.claim}**: {c.rule}." for c in CLAIM_REGISTRY]
    return "\n".join(lines)
