"""The tracker's defaults, one place each (light: the command line reads them without numpy).

A tracker carries its set from scan to scan on grid cells of four times the
precision, so it needs a coarser precision than one global localization, and
fewer readings: on the Radish logs, 0.2 m and 4° with at most 180 readings a
scan track 8–12 times faster than 0.1 m and 2° with every reading, with somewhat
larger sets (``benchmarks/track_radish.py``; README, "localize track"). Fewer
readings constrain less but never break the guarantee.
"""

from __future__ import annotations

import math

#: Precision of each correction in x and y (m).
TRACK_EPS = 0.2
#: Precision of each correction in heading (rad).
TRACK_EPS_THETA = math.radians(4.0)
#: Readings of a scan used per correction, evenly spaced (``None``: all).
TRACK_MAX_READINGS = 180
