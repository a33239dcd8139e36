"""Limits on input values, one place for each: what no real robot or building produces.

They bound the solver's memory and keep every number far from where floating
point loses the precision the guarantee needs.
"""

from __future__ import annotations

#: Largest coordinate of a map point or a pose (m): no building is 10,000 km wide.
MAX_COORD = 1e7
#: Largest range reading accepted (m).
MAX_RANGE = 1e6
#: Most beams in one scan: ten times a dense 3-D lidar ring, and a bound on the solver's memory.
MAX_BEAMS = 100_000
#: Largest sensor mount offset from the robot's centre (m).
MAX_MOUNT = 1e3
#: Largest angle accepted in a file (rad): beyond this an angle has no precision left worth the name.
MAX_ANGLE = 1e4
