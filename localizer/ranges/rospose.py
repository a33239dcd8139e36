"""Hypotheses as ROS messages: ``/initialpose`` for a localizer to start from, and a pose array.

The messages are plain dictionaries shaped as ROS 2 messages and written as
YAML, as ``ros2 topic pub`` reads them::

    ros2 topic pub --once /initialpose geometry_msgs/msg/PoseWithCovarianceStamped "$(cat pose.yaml)"

- ``geometry_msgs/msg/PoseWithCovarianceStamped``: the hypothesis' representative
  pose, heading as a quaternion about ``z``; its covariance (6×6, row-major over
  ``x, y, z, roll, pitch, yaw``) is that of a uniform distribution over the
  hypothesis' bounding box, ``width² / 12`` for ``x``, ``y`` and the heading arc,
  zero elsewhere (a planar pose: AMCL and its kind read only the ``x``, ``y``
  and yaw terms).
- ``geometry_msgs/msg/PoseArray``: every hypothesis' representative pose, largest first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import yaml

from localizer.ranges.hypotheses import Hypothesis


def _header(stamp_ns: int, frame_id: str) -> dict[str, Any]:
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id}


def _pose(x: float, y: float, theta: float) -> dict[str, Any]:
    return {
        "position": {"x": float(x), "y": float(y), "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)},
    }


def extent_covariance(h: Hypothesis) -> list[float]:
    """The 6×6 row-major covariance of a uniform distribution over ``h``'s bounding box.

    Examples
    --------
    >>> import numpy as np
    >>> h = Hypothesis(np.zeros(3), (0.0, 0.6), (1.0, 1.3), 0.0, 0.12, 0.0, 0.0, 0, 1,
    ...                np.zeros(0), np.zeros(0), True, np.zeros(3))
    >>> c = extent_covariance(h)
    >>> [round(c[i], 6) for i in (0, 7, 35)], sum(c) == c[0] + c[7] + c[35]
    ([0.03, 0.0075, 0.0012], True)
    """
    cov = [0.0] * 36
    cov[0] = (h.x[1] - h.x[0]) ** 2 / 12
    cov[7] = (h.y[1] - h.y[0]) ** 2 / 12
    cov[35] = h.theta_width**2 / 12
    return [float(v) for v in cov]


def initialpose_message(h: Hypothesis, stamp_ns: int = 0, frame_id: str = "map") -> dict[str, Any]:
    """A ``geometry_msgs/msg/PoseWithCovarianceStamped`` of one hypothesis.

    Parameters
    ----------
    h
        The hypothesis (its representative pose and bounding box).
    stamp_ns
        Header stamp (ns): the scan's; 0 means "the latest" to a ROS node.
    frame_id
        The map frame.
    """
    x, y, theta = (float(v) for v in h.pose)
    return {
        "header": _header(stamp_ns, frame_id),
        "pose": {"pose": _pose(x, y, theta), "covariance": extent_covariance(h)},
    }


def pose_array_message(
    hypotheses: Sequence[Hypothesis], stamp_ns: int = 0, frame_id: str = "map"
) -> dict[str, Any]:
    """A ``geometry_msgs/msg/PoseArray`` of every hypothesis' representative pose, in their order."""
    return {
        "header": _header(stamp_ns, frame_id),
        "poses": [_pose(*(float(v) for v in h.pose)) for h in hypotheses],
    }


def message_yaml(message: dict[str, Any]) -> str:
    """The YAML text of a message (block style, numbers and vectors inline), as ``ros2 topic pub`` reads it.

    Examples
    --------
    >>> print(message_yaml({"header": {"stamp": {"sec": 1, "nanosec": 5}, "frame_id": "map"}}), end="")
    header:
      stamp: {sec: 1, nanosec: 5}
      frame_id: map
    """
    return yaml.safe_dump(message, sort_keys=False, default_flow_style=None, width=1000)
