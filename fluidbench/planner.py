"""The planner contract every planner (OMPL's and the fluid one) is used through by the harness."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from fluidbench.problem import Problem, Query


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


class Planner(Protocol):
    """The contract: per-problem setup (timed as setup_s), then one solve per query and run."""

    name: str

    def setup(self, problem: Problem) -> None: ...

    def solve(self, query: Query, budget_s: float, seed: int) -> PlanResult: ...
