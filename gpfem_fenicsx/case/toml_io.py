"""Write the resolved case as TOML (the standard library only reads TOML)."""

from __future__ import annotations

import json
import math
from typing import Any


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if math.isnan(value):
            return "nan"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a valid TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_scalar(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def _is_table_list(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def dumps(data: dict, _prefix: str = "") -> str:
    """Serialise nested dicts/lists of scalars; lists of dicts become arrays of tables."""
    lines = []
    for key, value in data.items():
        if not isinstance(value, dict) and not _is_table_list(value):
            lines.append(f"{key} = {_scalar(value)}")
    for key, value in data.items():
        name = f"{_prefix}{key}"
        if isinstance(value, dict):
            body = dumps(value, f"{name}.")
            lines.append(f"\n[{name}]")
            if body:
                lines.append(body)
        elif _is_table_list(value):
            for item in value:
                lines.append(f"\n[[{name}]]")
                lines.append(dumps(item, f"{name}."))
    return "\n".join(line for line in lines if line != "")
