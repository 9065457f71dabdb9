"""Analysis (floor 4): result tables, figures, claims, exports (OMPL log, Planner Arena) and animations, read from
result folders. Imports the floors below."""
