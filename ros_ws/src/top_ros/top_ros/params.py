"""Node parameters as one frozen dataclass per node, declared through ParameterDescriptors.

    @dataclass(frozen=True)
    class Params:
        rate: float = param(50.0, "control rate (Hz)", 1.0, 1000.0)

    params = declare(node, Params)   # declared, range-checked, validated by __post_init__

Parameters are read at start-up; a later set is rejected with a reason (restart the node),
so that a running controller never changes gains under its own feet. ``markdown_table``
generates the README tables from the same schema.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult

from top_core.config import from_dict


def param(default: Any, description: str, lo: float | None = None, hi: float | None = None, choices: tuple = ()):
    meta = {"description": description, "range": (lo, hi) if lo is not None else None, "choices": choices}
    if isinstance(default, (list, tuple)):
        return dataclasses.field(default_factory=lambda: tuple(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _descriptor(f: dataclasses.Field, tp: Any) -> ParameterDescriptor:
    meta = f.metadata
    desc = meta.get("description", "")
    if meta.get("choices"):
        desc += f" (one of {list(meta['choices'])})"
    d = ParameterDescriptor(description=desc, read_only=False)
    rng = meta.get("range")
    if rng is not None:
        lo, hi = rng
        if tp is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        elif tp is int:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
    return d


def declare(node, cls):
    """Declare every field of ``cls`` on ``node`` and return the validated instance."""
    hints = typing.get_type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        default = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
        if isinstance(default, tuple):
            default = list(default)
            if not default:
                # rclpy cannot infer the type of an empty list: declare it as a string array.
                from rclpy.exceptions import ParameterUninitializedException
                from rclpy.parameter import Parameter

                node.declare_parameter(f.name, Parameter.Type.STRING_ARRAY, _descriptor(f, tp))
                try:
                    p = node.get_parameter(f.name).value
                except ParameterUninitializedException:  # declared by type, never given a value
                    p = None
                values[f.name] = list(p) if p is not None else []
                continue
        node.declare_parameter(f.name, default, _descriptor(f, tp))
        v = node.get_parameter(f.name).value
        values[f.name] = list(v) if isinstance(v, (list, tuple)) or type(v).__name__ == "array" else v
    for f in dataclasses.fields(cls):
        choices = f.metadata.get("choices")
        if choices and values[f.name] not in choices:
            from top_core.errors import ConfigError

            raise ConfigError(f"parameter {f.name}={values[f.name]!r} is not one of {list(choices)}")
    instance = from_dict(cls, values, where=f"{node.get_name()} parameters")

    def _on_set(params):
        names = [p.name for p in params if p.name in values]
        if names:
            return SetParametersResult(successful=False, reason=f"{names} are read at start-up; restart the node")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(_on_set)
    return instance


def markdown_table(cls) -> str:
    """README table of a parameter dataclass."""
    rows = ["| parameter | default | range | description |", "|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        default = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
        rng = f.metadata.get("range")
        choices = f.metadata.get("choices")
        r = f"[{rng[0]}, {rng[1]}]" if rng else (" / ".join(map(str, choices)) if choices else "")
        rows.append(f"| `{f.name}` | `{default!r}` | {r} | {f.metadata.get('description', '')} |")
    return "\n".join(rows)
