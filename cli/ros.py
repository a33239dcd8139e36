"""ROS inputs and outputs of the commands: scans from bags, ``/initialpose`` and pose arrays out."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import typer

from localizer.errors import InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.core.scan import BeamDefaults, Scan
    from localizer.io.outputs import OutputBatch
    from localizer.io.rosbag import BagScan
    from localizer.ranges.pipeline import RangeLocalization

log = logging.getLogger("localizer")

Topic = typer.Option(
    None, "--topic", metavar="TOPIC", help="ROS bag: the LaserScan topic (default: the bag's only one)."
)
BaseFrame = typer.Option(
    "base_link",
    "--base-frame",
    metavar="FRAME",
    help="ROS bag: the robot's frame; the laser's mount comes from /tf_static.",
)
InitialPose = typer.Option(
    None,
    "--initialpose",
    metavar="PATH",
    help="Write the largest hypothesis as a geometry_msgs/PoseWithCovarianceStamped YAML (frame map).",
)
HypothesesPoses = typer.Option(
    None,
    "--hypotheses-poses",
    metavar="PATH",
    help="Write every hypothesis' pose as a geometry_msgs/PoseArray YAML.",
)


def read_scan_input(
    scan_file: str,
    defaults: BeamDefaults,
    index: int | None,
    time: float | None,
    topic: str | None,
    base_frame: str,
) -> tuple[Scan, BagScan | None]:
    """The scan of a file or a bag, and for a bag what it says about the scan (notes logged here)."""
    from localizer.io.kinds import is_bag
    from localizer.io.load import load_scan

    if not is_bag(scan_file):
        if topic is not None:
            raise InputError("selects a LaserScan topic of a ROS bag only", "--topic", scan_file)
        return load_scan(scan_file, defaults, index=index, time=time), None
    from localizer.io.rosbag import read_scan

    bag_scan = read_scan(scan_file, defaults, topic=topic, index=index, time=time, base_frame=base_frame)
    for note in bag_scan.notes:
        log.warning(note)
    assert bag_scan.scan is not None
    return bag_scan.scan, bag_scan


def bag_inputs(bag_scan: BagScan | None) -> dict[str, Any]:
    """What the summary's ``inputs`` echo of a scan read from a bag."""
    if bag_scan is None:
        return {}
    m = bag_scan.mount
    return {
        "scan_topic": bag_scan.topic,
        "scan_index": bag_scan.index,
        "scan_stamp_ns": bag_scan.stamp_ns,
        "laser_frame": bag_scan.frame_id,
        "laser_mount": {"x": m.x, "y": m.y, "yaw": m.yaw, "mirrored": m.mirrored},
    }


def add_pose_outputs(
    out: OutputBatch,
    result: RangeLocalization,
    bag_scan: BagScan | None,
    initialpose: str | None,
    hypotheses_poses: str | None,
) -> None:
    """Stage the ``--initialpose`` and ``--hypotheses-poses`` files; nothing when no pose is feasible."""
    if initialpose is None and hypotheses_poses is None:
        return
    from localizer.ranges.rospose import initialpose_message, message_yaml, pose_array_message

    if not result.hypotheses:
        log.warning("no hypothesis: --initialpose and --hypotheses-poses are not written")
        return
    stamp = 0 if bag_scan is None else bag_scan.stamp_ns
    if initialpose is not None:
        out.add(initialpose, message_yaml(initialpose_message(result.hypotheses[0], stamp)))
    if hypotheses_poses is not None:
        out.add(hypotheses_poses, message_yaml(pose_array_message(result.hypotheses, stamp)))
