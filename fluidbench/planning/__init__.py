"""Planning (floor 2): the planner contract (Planner, PlanResult, Status), the presets (registry), OMPL's planners on the
shared scene (planning.ompl) and the paper's fluid planner (planning.fluid). Imports only the world."""
