"""The benchmark (floor 3): jobs, one graded run (harness, grading, metrics), executors, the result store, the suite
and the dynamic episodes. Imports planning and the world."""
