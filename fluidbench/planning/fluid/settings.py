"""The streamline kernels' settings: one float64 array with a slot per option (FluidPlanner builds it from its
FluidOptions; integrate.py and streamline.py read it), so a kernel takes one argument for all of them.

Slots (radians unless said): OFFSET Delta_d of eq. 1; Q_SOURCE, Q_SINK the strengths; MOVING the moving source's
offset (0: fixed at the start); BAND the guard band; STEP the floor step; MAX_STEP the longest step; GAIN the
midpoint scheme's step gain (h = GAIN * d_min); ERROR_TOL bs23's local error bound; SAG bs23's chord sag bound as a
fraction of the smaller clearance at a step's ends; TOL the goal tolerance; MAX_LENGTH the path-length limit; WINDOW
the stall window (steps); MAX_PROJECTIONS; BS23 1 (Bogacki-Shampine) or 0 (midpoint); ESCAPE the escape hop's
clearance (0: none); RESOLUTION the certification's longest valid segment; LOWER, UPPER three slots each: the joint
bounds (zero past the arm's joints).
"""

(OFFSET, Q_SOURCE, Q_SINK, MOVING, BAND, STEP, MAX_STEP, GAIN, ERROR_TOL, SAG, TOL, MAX_LENGTH, WINDOW,
 MAX_PROJECTIONS, BS23, ESCAPE, RESOLUTION) = range(17)
LOWER = 17
UPPER = 20
SIZE = 23
