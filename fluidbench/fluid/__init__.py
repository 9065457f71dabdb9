"""The fluid S-space planner of the ACRA 2012 paper (flow, maps, obstacle models, planner)."""
