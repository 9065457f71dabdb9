"""A user planner module that fails while it is imported (for the bad-preset corpus)."""

raise RuntimeError("this module is broken on purpose")
