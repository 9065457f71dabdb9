"""The world (floor 1): the arm, obstacles and their motions, the FCL scene, the exact planar geometry and its
compiled checker, problem files. Imports nothing else of fluidbench."""
