"""Small simulated CARMEN logs (FLASER records) for batch tests."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from localizer.core.bounds import RangeErrorModel
from localizer.io.mapfile import map_from_dict
from localizer.simulate.ranges import SensorLayout, simulate_scan

#: An L-shaped room with a pillar: no symmetry, so each scan has few hypotheses.
ROOM = {
    "free_space": [
        {
            "exterior": [[0, 0], [7, 0], [7, 2.5], [5.5, 2.5], [5.5, 5], [0, 5]],
            "holes": [[[2, 3], [2.6, 3], [2.6, 3.4], [2, 3.4]]],
        }
    ]
}
#: Options that keep one scan's global localization well under a second.
FAST = ["--range-error", "0.02+1%", "--beam-width", "4deg", "--eps", "0.1", "--eps-theta", "4deg"]


def write_room(path: Path) -> Path:
    """The room's map file."""
    path.write_text(yaml.safe_dump(ROOM))
    return path


def write_log(path: Path, n: int = 5, beams: int = 16, seed: int = 3, bad: tuple[int, ...] = ()) -> Path:
    """A log of ``n`` FLASER records along a path in the room; records in ``bad`` are malformed.

    Beams span the front half-turn; the logged pose is the true one.
    """
    rng = np.random.default_rng(seed)
    m = map_from_dict(ROOM)
    layout = SensorLayout(
        np.zeros((beams, 2)),
        -math.pi / 2 + math.pi / beams * np.arange(beams),
        np.full(beams, math.radians(2)),
        tuple(f"b{i}" for i in range(beams)),
    )
    lines = ["PARAM robot_front_laser_max 6.0 nohost 0"]
    for s in range(n):
        k = s % 10  # along the room and back to the start: every pose sees walls
        pose = (1.0 + 0.4 * k, 1.0 + 0.1 * k, 0.2 + 0.1 * k)
        scan, _ = simulate_scan(m.facets, layout, pose, RangeErrorModel(0.02, 0.01), rng, max_range=6.0)
        r = np.where(np.isfinite(scan.ranges), np.round(scan.ranges, 6), 6.0)
        p = " ".join(f"{v:.9f}" for v in pose)
        readings = " ".join(f"{v:.6f}" for v in r)
        if s in bad:
            readings = readings.replace(" ", " oops ", 1)  # a field too many, one not a number
        lines.append(f"FLASER {beams} {readings} {p} {p} {s}.0 host {s}.0")
        lines.append(f"ODOM {p} 0 0 0 {s}.5 host {s}.5")
    path.write_text("\n".join(lines) + "\n")
    return path
