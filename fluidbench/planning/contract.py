"""The planner contract every planner (OMPL's and the fluid one) is used through by the harness."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem, Query


class Status(enum.IntEnum):
    """Outcome of one solve; the same values as ompl.base.PlannerStatus."""

    UNKNOWN = 0
    INVALID_START = 1
    INVALID_GOAL = 2
    UNRECOGNIZED_GOAL_TYPE = 3
    TIMEOUT = 4
    APPROXIMATE_SOLUTION = 5
    EXACT_SOLUTION = 6
    CRASH = 7
    ABORT = 8
    INFEASIBLE = 9

    def __str__(self) -> str:
        """The name (``EXACT_SOLUTION``), as in the ``status`` column, not the number."""
        return self.name

    def __format__(self, spec: str) -> str:
        """f"{status}" is the name too; a numeric format spec (f"{status:d}") formats the number."""
        return self.name if not spec else format(self.value, spec)


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns from one solve.

    path: (n, dof) waypoints in radians, start first, goal last (a partial path on failure), or None.
    first_solution_s: planner-reported time of the first solution, seconds (anytime planners), or None.
    progress: (time_s, best_cost) samples recorded during solve, may be empty.
    info: planner-specific counters (iterations, graph states, integration steps).
    message: why it failed, in words.
    """

    status: Status
    path: np.ndarray | None = None
    first_solution_s: float | None = None
    progress: list[tuple[float, float]] = field(default_factory=list)
    info: dict[str, float] = field(default_factory=dict)
    message: str = ""

    @property
    def solved(self) -> bool:
        """True only for an exact solution."""
        return self.status == Status.EXACT_SOLUTION

    def __repr__(self) -> str:
        """One readable line: the status by name, the path's shape instead of its numbers."""
        path = "None" if self.path is None else "x".join(str(n) for n in np.shape(self.path)) + " waypoints"
        parts = [f"status={self.status.name}", f"path={path}"]
        if self.first_solution_s is not None:
            parts.append(f"first_solution_s={self.first_solution_s:.4g}")
        if self.progress:
            parts.append(f"progress={len(self.progress)} samples")
        if self.info:
            parts.append("info={" + ", ".join(f"{k}: {v:g}" if isinstance(v, (int, float)) else f"{k}: {v!r}"
                                              for k, v in self.info.items()) + "}")
        if self.message:
            parts.append(f"message={self.message!r}")
        return f"PlanResult({', '.join(parts)})"


class Planner(Protocol):
    """The contract: per-problem setup (timed as setup_s), then one solve per query and run."""

    name: str

    def setup(self, problem: Problem) -> None: ...

    def solve(self, query: Query, budget_s: float, seed: int) -> PlanResult: ...
