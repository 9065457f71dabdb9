"""The fluid S-space planner of the ACRA 2012 paper: flow (S-space velocities), maps (C <-> S), obstacles (models of
a scene), superposition (eq. 5 blend), integrate (the kernel loop) and planner (FluidPlanner)."""

from fluidbench.planning.fluid import kernel_cache

kernel_cache.configure()  # before any kernel module is imported (numba fixes the cache path at decoration)

from fluidbench.planning.fluid.planner import FluidOptions, FluidPlanner  # noqa: E402

__all__ = ["FluidOptions", "FluidPlanner"]
