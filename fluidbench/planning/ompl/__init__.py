"""OMPL on the shared scene: the space information with either checker, path simplification, the og.* planners behind
the contract and the fluid planner as an ompl.base.Planner."""
