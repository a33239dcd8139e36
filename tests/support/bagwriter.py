"""Bags for the tests, written with ``rosbags``' own writers, and ROS messages built from plain dicts.

:func:`build` makes a message of a ``rosbags`` typestore from nested dicts; in
strict mode every field must be given and no other, so that it also checks
that a YAML message (``--initialpose``) has exactly the fields of its type.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROS1 = get_typestore(Stores.ROS1_NOETIC)
# Noetic's store lacks tf2_msgs; its definition is one line.
ROS1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
ROS2 = get_typestore(Stores.ROS2_HUMBLE)
KINDS = ("ros1", "sqlite3", "mcap")


def _base(kind: str, value: Any, strict: bool, where: str) -> Any:
    if kind == "string":
        if strict and not isinstance(value, str):
            raise TypeError(f"{where}: {value!r} is not a string")
        return "" if value is None else str(value)
    if value is None:
        if strict:
            raise TypeError(f"{where}: missing")
        value = 0
    if kind.startswith(("float", "double")):
        if strict and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise TypeError(f"{where}: {value!r} is not a number")
        return float(value)
    if strict and (isinstance(value, bool) or not isinstance(value, int)):
        raise TypeError(f"{where}: {value!r} is not an integer")
    return int(value)


def build(ts: Any, msgtype: str, value: dict[str, Any] | None, strict: bool = False, where: str = "") -> Any:
    """A message of ``msgtype`` from nested dicts (missing fields zero unless ``strict``)."""
    value = {} if value is None else value
    if strict and not isinstance(value, dict):
        raise TypeError(f"{where}: {value!r} is not a mapping")
    _, fields = ts.fielddefs[msgtype]
    names = [name for name, _ in fields]
    if strict and set(value) != set(names):
        raise TypeError(f"{where}: fields {sorted(value)} are not those of {msgtype}: {sorted(names)}")
    kwargs = {}
    for name, (nodetype, detail) in fields:
        v, here = value.get(name), f"{where}.{name}"
        if nodetype == Nodetype.NAME:
            kwargs[name] = build(ts, detail, v, strict, here)
        elif nodetype == Nodetype.BASE:
            kwargs[name] = _base(detail[0], v, strict, here)
        else:
            (subtype, subdetail), length = detail
            items = [] if v is None else list(v)
            if strict and length and len(items) != length:
                raise TypeError(f"{here}: {len(items)} items, not {length}")
            if length and not items:
                items = [None] * length
            if subtype == Nodetype.BASE and subdetail[0] != "string":
                kwargs[name] = np.array(
                    [_base(subdetail[0], x, strict, here) for x in items], dtype=np.dtype(subdetail[0])
                )
            elif subtype == Nodetype.BASE:
                kwargs[name] = [_base("string", x, strict, here) for x in items]
            else:
                kwargs[name] = [build(ts, subdetail, x, strict, f"{here}[{k}]") for k, x in enumerate(items)]
    return ts.types[msgtype](**kwargs)


def header(stamp_ns: int, frame_id: str) -> dict[str, Any]:
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id}


def quaternion(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> dict[str, float]:
    """The quaternion of ``Rz(yaw) · Ry(pitch) · Rx(roll)``."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return {
        "x": sr * cp * cy - cr * sp * sy,
        "y": cr * sp * cy + sr * cp * sy,
        "z": cr * cp * sy - sr * sp * cy,
        "w": cr * cp * cy + sr * sp * sy,
    }


def laserscan(
    stamp_ns: int,
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    frame_id: str = "laser",
    range_min: float = 0.05,
    range_max: float = 50.0,
) -> dict[str, Any]:
    n = len(ranges)
    return {
        "header": header(stamp_ns, frame_id),
        "angle_min": angle_min,
        "angle_max": angle_min + (n - 1) * angle_increment,
        "angle_increment": angle_increment,
        "time_increment": 1e-4,
        "scan_time": 0.025,
        "range_min": range_min,
        "range_max": range_max,
        "ranges": [float(r) for r in ranges],
        "intensities": [],
    }


def static_tf(parent: str, child: str, xyz: tuple[float, float, float], **rpy: float) -> dict[str, Any]:
    return {
        "header": header(0, parent),
        "child_frame_id": child,
        "transform": {
            "translation": dict(zip("xyz", xyz, strict=True)),
            "rotation": quaternion(**rpy),
        },
    }


def odometry(stamp_ns: int, x: float, y: float, yaw: float) -> dict[str, Any]:
    return {
        "header": header(stamp_ns, "odom"),
        "child_frame_id": "base_link",
        "pose": {"pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": quaternion(yaw=yaw)}},
    }


def occupancy_grid(
    cells: np.ndarray, resolution: float, origin: tuple[float, float, float]
) -> dict[str, Any]:
    """``cells`` with row 0 the grid's first row (lowest y)."""
    h, w = cells.shape
    return {
        "header": header(1, "map"),
        "info": {
            "resolution": resolution,
            "width": w,
            "height": h,
            "origin": {
                "position": {"x": origin[0], "y": origin[1], "z": 0.0},
                "orientation": quaternion(yaw=origin[2]),
            },
        },
        "data": [int(v) for v in cells.reshape(-1)],
    }


def write_bag(
    folder: Path, name: str, kind: str, topics: dict[str, tuple[str, list[tuple[int, dict[str, Any]]]]]
) -> Path:
    """Write ``topics`` (``name → (msgtype, [(logged ns, message dict), ...])``) as a bag of ``kind``.

    Returns the ``.bag`` file for ``ros1``, the bag folder otherwise.
    """
    messages = sorted(
        ((t, topic, msgtype, msg) for topic, (msgtype, items) in topics.items() for t, msg in items),
        key=lambda m: m[0],
    )
    if kind == "ros1":
        from rosbags.rosbag1 import Writer

        path = folder / f"{name}.bag"
        with Writer(path) as writer:
            conns = {t: writer.add_connection(t, mt, typestore=ROS1) for t, (mt, _) in topics.items()}
            for t, topic, msgtype, msg in messages:
                data = ROS1.serialize_ros1(build(ROS1, msgtype, msg), msgtype)
                writer.write(conns[topic], t, data)
        return path
    from rosbags.rosbag2 import StoragePlugin, Writer

    plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
    path = folder / name
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {t: writer.add_connection(t, mt, typestore=ROS2) for t, (mt, _) in topics.items()}
        for t, topic, msgtype, msg in messages:
            data = ROS2.serialize_cdr(build(ROS2, msgtype, msg), msgtype)
            writer.write(conns[topic], t, data)
    return path


def storage_file(bag: Path) -> Path:
    """The one storage file (``.db3`` or ``.mcap``) of a ROS 2 bag folder."""
    (found,) = [p for p in bag.iterdir() if p.suffix in (".db3", ".mcap")]
    return found
