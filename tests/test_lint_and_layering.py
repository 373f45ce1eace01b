"""Linters run as tests, and the layering rule: core modules never import ROS."""

import ast
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SRC = ROOT / "ros_ws" / "src"

# Modules allowed to import rclpy / *_msgs: nodes, the ROS helper package, the launcher side.
ROS_ALLOWED = ("_node.py",)
ROS_PACKAGES = ("top_ros", "top_bringup")


def test_ruff_is_clean():
    ruff = os.path.join(os.path.dirname(sys.executable), "ruff")
    r = subprocess.run([ruff, "check", "ros_ws/src", "tests"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def _imports(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_core_modules_never_import_ros():
    offenders = []
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        if rel.parts[0] in ROS_PACKAGES or path.name.endswith(ROS_ALLOWED) or path.name == "setup.py":
            continue
        bad = {m for m in _imports(path) if m == "rclpy" or m.endswith("_msgs") or m in ROS_PACKAGES}
        if bad:
            offenders.append(f"{rel}: {sorted(bad)}")
    assert not offenders, "pure modules import ROS:\n" + "\n".join(offenders)


def test_requirements_pin_versions_not_local_files():
    """A `pkg @ file:///...` line only installs on the machine that froze it (a fresh clone's
    `make setup` failed on two such lines): every requirement must be a plain version pin."""
    bad = []
    for path in sorted((ROOT / "requirements").glob("*.txt")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            text = line.split("#", 1)[0].strip()
            if text and ("://" in text or " @ " in text):
                bad.append(f"{path.name}:{n}: {text}")
    assert not bad, "requirements must pin versions (name==x.y), not URLs or files:\n" + "\n".join(bad)
