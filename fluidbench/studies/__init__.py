"""Studies (floor 5): the paper reproduction, scaling, speed, resolution, problem families, harness overhead and
profiles: each a measurement built from the floors below, behind a CLI command or ``python -m``."""
