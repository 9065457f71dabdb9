"""The planner contract under its first name: ``from fluidbench.planner import Planner, PlanResult, Status`` keeps
working for planners written against the first layout. New code: ``from fluidbench import Planner, PlanResult,
Status`` (the same objects, defined in :mod:`fluidbench.planning.contract`)."""

from fluidbench.planning.contract import Planner, PlanResult, Status

__all__ = ["PlanResult", "Planner", "Status"]
