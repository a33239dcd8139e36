"""What a file is, from its name, its first bytes or its parsed document.

The tests each reader's module would make, kept apart so that recognising a
file does not load the readers of the formats it is not.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

#: File names that are ROS bags: ROS 1, ROS 2 SQLite, MCAP.
BAG_SUFFIXES = (".bag", ".db3", ".mcap")
#: How a ROS 1 bag and an MCAP file begin.
_MAGIC = (b"#ROSBAG V2.0\n", b"\x89MCAP0\r\n")
#: How a CARMEN log's record begins: its type in capitals, then a space.
_CARMEN_RECORD = re.compile(r"[A-Z][A-Z0-9_]*\s")


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` names a ROS bag: a ``.bag``, ``.db3`` or ``.mcap`` file, a ROS 2 bag folder,
    or a file that starts like a ROS 1 bag or an MCAP file.

    Examples
    --------
    >>> is_bag("run.bag"), is_bag("scan.csv"), is_bag("-")
    (True, False, False)
    """
    name = str(path)
    if name == "-":
        return False
    p = Path(name)
    if p.suffix.lower() in BAG_SUFFIXES:
        return True
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    try:
        with p.open("rb") as fh:
            head = fh.read(16)
    except OSError:
        return False
    return head.startswith(_MAGIC)


def is_ros_map_document(doc: Any) -> bool:
    """Whether a parsed YAML document is a map_server map (it has an ``image`` key).

    Examples
    --------
    >>> is_ros_map_document({"image": "m.pgm", "resolution": 0.05}), is_ros_map_document({"facets": []})
    (True, False)
    """
    return isinstance(doc, dict) and "image" in doc


def looks_like_carmen(text: str) -> bool:
    """Whether the first line (after ``#`` comments) starts with a CARMEN record type.

    Examples
    --------
    >>> looks_like_carmen("# log\\nPARAM robot_use_laser on nohost 0\\n")
    True
    >>> looks_like_carmen("range,angle_deg\\n1,0\\n"), looks_like_carmen('{"beams": []}')
    (False, False)
    """
    for line in text.splitlines():
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            return _CARMEN_RECORD.match(stripped) is not None
    return False
