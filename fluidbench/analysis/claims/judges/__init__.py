"""The per-claim judges: each turns the runs (episodes, a scaling fit) of one subject configuration into one claims
row (:func:`_row`: claim, preset, verdict, evidence, ...) by its rule (registry.RULES).

The package, by job: :mod:`~fluidbench.analysis.claims.judges.rows` (the comparison of two medians, one claims row
with the minimum-evidence rule, a fluid preset's configurations as one row), :mod:`~.comparisons` (the comparison
claims: smoothness and time against the strongest baseline), :mod:`~.absolute` (collision-free, real time),
:mod:`~.growth` (proportional to the number of obstacles, extends to higher DoF) and :mod:`~.dynamic` (dynamic
environments). The claims table (:mod:`fluidbench.analysis.claims.table`) imports every judge from here.
"""

from __future__ import annotations

from fluidbench.analysis.claims.judges.absolute import _collision_free, _real_time
from fluidbench.analysis.claims.judges.comparisons import _efficient, _smooth, _with_setup
from fluidbench.analysis.claims.judges.dynamic import _dynamic, dynamic_verdict
from fluidbench.analysis.claims.judges.growth import _dof, _dof_frame, _scaling, _scaling_frame
from fluidbench.analysis.claims.judges.rows import _as_configured, _row, _worst_of, compare

__all__ = [
    "_as_configured",
    "_collision_free",
    "_dof",
    "_dof_frame",
    "_dynamic",
    "_efficient",
    "_real_time",
    "_row",
    "_scaling",
    "_scaling_frame",
    "_smooth",
    "_with_setup",
    "_worst_of",
    "compare",
    "dynamic_verdict",
]
