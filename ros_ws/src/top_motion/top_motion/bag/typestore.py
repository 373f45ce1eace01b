"""Message definitions for motion bags: the ``.msg`` files found on disk, registered in a rosbags
typestore, so that the definitions travel in the bag (MCAP schema records) and any rosbag2 tool
can read it (no rclpy)."""

from __future__ import annotations

import importlib.util
import os
from functools import lru_cache
from pathlib import Path

from top_core.errors import BagError
from top_motion.bag.layout import MOTION_TYPE


def msg_search_dirs(package: str) -> list[Path]:
    """Folders that may hold ``<package>``'s ``.msg`` files, most authoritative first."""
    dirs = []
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        dirs.append(Path(prefix) / "share" / package / "msg")
    try:
        spec = importlib.util.find_spec(package)  # finds, does not import
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py -> <prefix>/share/<package>/msg
        dirs.append(Path(spec.origin).resolve().parents[4] / "share" / package / "msg")
    # source tree: ros_ws/src/top_motion/top_motion/bag/typestore.py -> ros_ws/src/<package>/msg
    dirs.append(Path(__file__).resolve().parents[3] / package / "msg")
    return dirs


def find_msg_file(typename: str) -> Path:
    """The ``.msg`` file of ``pkg/msg/Name``; BagError listing the folders searched when missing."""
    parts = typename.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise BagError(f"message type {typename!r} is not of the form package/msg/Name")
    pkg, _, name = parts
    searched = msg_search_dirs(pkg)
    for d in searched:
        f = d / f"{name}.msg"
        if f.is_file():
            return f
    raise BagError(f"message type {typename!r}: no {name}.msg in {[str(d) for d in searched]}")


def ensure_type(store, typename: str) -> None:
    """Register ``typename`` (and, recursively, the types it uses) from its ``.msg`` file."""
    from rosbags.typesys import get_types_from_msg

    if typename in store.fielddefs:
        return
    types = get_types_from_msg(find_msg_file(typename).read_text(), typename)
    for fields in types.values():
        for dep in _field_types(fields):
            if dep not in store.fielddefs and dep not in types:
                ensure_type(store, dep)
    store.register(types)


def _field_types(fielddef) -> set[str]:
    """Names of the message types referenced by one parsed definition (consts, fields)."""
    out: set[str] = set()

    def walk(node):
        if isinstance(node, tuple):
            if len(node) == 2 and isinstance(node[1], str) and "/msg/" in node[1]:
                out.add(node[1])
            for x in node:
                walk(x)
        elif isinstance(node, list):
            for x in node:
                walk(x)

    walk(fielddef)
    return out


@lru_cache(maxsize=1)
def typestore():
    """A ROS 2 Jazzy typestore with ``top_msgs/msg/MotionFrame`` registered from its .msg file."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    ensure_type(store, MOTION_TYPE)
    return store


def bag_typestore(connections):
    """A fresh ROS 2 Jazzy typestore with each connection's type registered from the definition
    the bag recorded (an older bag keeps the fields it was written with), or from its .msg file
    when the bag holds none."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    for c in connections:
        if c.msgtype in store.fielddefs:
            continue
        msgdef = getattr(c, "msgdef", None)
        if msgdef is not None and msgdef.format == MessageDefinitionFormat.MSG and msgdef.data.strip():
            types = get_types_from_msg(msgdef.data, c.msgtype)
            store.register({k: v for k, v in types.items() if k not in store.fielddefs})
        else:
            ensure_type(store, c.msgtype)
    return store
