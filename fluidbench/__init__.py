"""fluidbench: the ACRA 2012 fluid S-space planner against OMPL's sampling planners on planar arms."""

__version__ = "0.1.0"
