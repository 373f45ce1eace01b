"""Linters run as tests, and the layering rule: core modules never import ROS."""

import ast
import os
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SRC = ROOT / "ros_ws" / "src"

# Modules allowed to import rclpy / *_msgs: nodes, the ROS helper package, the launcher side.
ROS_ALLOWED = ("_node.py",)
ROS_PACKAGES = ("top_ros", "top_bringup")


def _tool(name: str, *args: str) -> subprocess.CompletedProcess:
    exe = os.path.join(os.path.dirname(sys.executable), name)
    return subprocess.run([exe, *args], cwd=ROOT, capture_output=True, text=True)


def test_ruff_is_clean():
    r = _tool("ruff", "check", "ros_ws/src", "tests")
    assert r.returncode == 0, r.stdout + r.stderr


def test_ruff_format_is_applied():
    r = _tool("ruff", "format", "--check", "ros_ws/src", "tests")
    assert r.returncode == 0, "run `ruff format ros_ws/src tests`:\n" + r.stdout + r.stderr


def test_mypy_type_checks_the_core_and_the_ros_adapters():
    r = _tool("mypy")  # files and options: [tool.mypy] in pyproject.toml
    assert r.returncode == 0, r.stdout + r.stderr


def test_codespell_is_clean():
    r = _tool("codespell")  # skips and identifiers: [tool.codespell] in pyproject.toml
    assert r.returncode == 0, r.stdout + r.stderr


def test_make_help_lists_every_target():
    text = (ROOT / "Makefile").read_text()
    targets = set(re.findall(r"^([A-Za-z][\w-]*):(?!=)", text, flags=re.M))  # rules, not `X := ...`
    r = subprocess.run(["make", "-s", "help"], cwd=ROOT, capture_output=True, text=True)
    listed = {line.split()[1] for line in r.stdout.splitlines() if line.startswith("make ")}
    assert targets - {"help"} <= listed, f"make help does not list {sorted(targets - {'help'} - listed)}"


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
    assert not offenders, (
        "pure modules import ROS (the rule: only files named *_node.py and the packages "
        f"{ROS_PACKAGES} may import rclpy, *_msgs or those packages; put the ROS side in a "
        "*_node.py and keep the algorithm importable without ROS):\n" + "\n".join(offenders)
    )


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


def _is_ros_dependency(module: str, workspace: set[str]) -> bool:
    """Imports a package.xml must declare: workspace packages and ROS packages (rclpy, rosidl
    interfaces); PyPI libraries come from requirements/."""
    return (
        module in workspace
        or module in ("rclpy", "rosgraph_msgs", "builtin_interfaces")
        or module.endswith(("_msgs", "_srvs", "_interfaces"))
    )


def test_every_cross_package_import_is_declared_in_package_xml():
    import xml.etree.ElementTree as ET

    packages = {p.parent.name: p for p in SRC.glob("*/package.xml")}
    missing = []
    for name, xml in sorted(packages.items()):
        root = ET.parse(xml).getroot()
        declared = {e.text.strip() for tag in ("depend", "exec_depend", "build_depend") for e in root.iter(tag)}
        used = set()
        for path in (xml.parent / name).rglob("*.py") if (xml.parent / name).is_dir() else ():
            used |= {m for m in _imports(path) if _is_ros_dependency(m, set(packages))}
        for m in sorted(used - declared - {name}):
            missing.append(f"{name}/package.xml: <exec_depend>{m}</exec_depend>")
    assert not missing, "imports not declared in package.xml:\n" + "\n".join(missing)
