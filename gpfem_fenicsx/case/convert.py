"""Case <-> plain dict, strict rebuilding with typed coercion, and ``--set`` overrides.

A case is turned into nested dicts and lists (:func:`to_dict`), overrides are applied to
that tree (:func:`apply_overrides`), and the tree is rebuilt into frozen dataclasses
(:func:`from_dict`) with every key checked against the schema: an unknown key, a wrong type
or a bad value raises :class:`CaseError` naming the dotted key.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import typing
from functools import cache
from typing import Any

from . import schema
from .errors import CaseError

#: Sections whose concrete class is chosen by a discriminator key.
_DISCRIMINATED = {
    "geometry": ("family", schema.GEOMETRIES),
    "material": ("model", schema.MATERIALS),
}


def to_dict(obj: Any) -> Any:
    """Plain-data tree of a case (discriminators included, tuples as lists)."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for key in ("family", "model"):
            if hasattr(type(obj), key) and isinstance(getattr(type(obj), key), str):
                out[key] = getattr(type(obj), key)
        for f in dataclasses.fields(obj):
            out[f.name] = to_dict(getattr(obj, f.name))
        return out
    if isinstance(obj, (tuple, list)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


@cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(key: str, value: Any, tp: Any) -> Any:
    """Convert ``value`` (possibly a string from ``--set``) to type ``tp``."""
    origin = typing.get_origin(tp)
    if tp is float:
        if isinstance(value, bool):
            raise CaseError(key, f"expected a number, got {value!r}")
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise CaseError(key, f"expected a number, got {value!r}") from None
        if not isinstance(value, (int, float)):
            raise CaseError(key, f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise CaseError(key, f"must be finite, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, str):
            try:
                value = int(value)
            except ValueError:
                raise CaseError(key, f"expected an integer, got {value!r}") from None
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(key, f"expected an integer, got {value!r}")
        return value
    if tp is bool:
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no"):
            return value.lower() in ("true", "1", "yes")
        if not isinstance(value, bool):
            raise CaseError(key, f"expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise CaseError(key, f"expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",") if v.strip()]
        if not isinstance(value, (list, tuple)):
            raise CaseError(key, f"expected a list, got {value!r}")
        item_tp = args[0] if args else Any
        return tuple(_coerce(f"{key}.{i}", v, item_tp) for i, v in enumerate(value))
    if origin is dict:
        _, val_tp = typing.get_args(tp)
        if not isinstance(value, dict):
            raise CaseError(key, f"expected a table, got {value!r}")
        return {str(k): _coerce(f"{key}.{k}", v, val_tp) for k, v in value.items()}
    if tp is Any or tp is tuple:
        return tuple(value) if isinstance(value, list) else value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return _build(key, tp, value)
    raise CaseError(key, f"unsupported schema type {tp!r}")


def _build(prefix: str, cls: type, data: Any) -> Any:
    if not isinstance(data, dict):
        raise CaseError(prefix, f"expected a table, got {data!r}")
    data = dict(data)
    for disc in ("family", "model"):
        if isinstance(getattr(cls, disc, None), str):
            given = data.pop(disc, getattr(cls, disc))
            if given != getattr(cls, disc):
                raise CaseError(f"{prefix}.{disc}", f"{given!r} does not match {cls.__name__}")
    hints = _hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in data if k not in names]
    if unknown:
        key = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise CaseError(key, f"unknown key (valid: {', '.join(names)})")
    kwargs = {}
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if f.name in data:
            if f.name in _DISCRIMINATED and not prefix:
                kwargs[f.name] = _build_discriminated(f.name, data[f.name])
            else:
                kwargs[f.name] = _coerce(key, data[f.name], hints[f.name])
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise CaseError(key, "is required")
    return cls(**kwargs)


def _build_discriminated(section: str, data: Any) -> Any:
    disc, registry = _DISCRIMINATED[section]
    if not isinstance(data, dict):
        raise CaseError(section, f"expected a table, got {data!r}")
    name = data.get(disc)
    if name not in registry:
        raise CaseError(f"{section}.{disc}", f"must be one of {', '.join(registry)}; got {name!r}")
    return _build(section, registry[name], data)


def from_dict(data: dict) -> schema.Case:
    """Strictly rebuild (and validate) a :class:`~schema.Case` from its plain-data tree."""
    return _build("", schema.Case, data).validate()


def parse_override(text: str) -> tuple[str, str]:
    """Split ``key=value``."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise CaseError(text, "an override must look like key=value")
    return key, value.strip()


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Return a copy of the case tree with dotted ``key=value`` overrides applied.

    Values stay strings here; :func:`from_dict` converts them with the schema's types.
    Changing ``material.model`` keeps only the parameters the new model knows, except
    those set explicitly.  ``parameters.<name>`` must name an existing case parameter.
    A list index one past the end appends an entry (``loading.dirichlet.4.boundary=left``,
    then ``loading.dirichlet.4.value=...`` fills it); ``none`` for a section or a list drops
    it, so that its defaults apply (``hydraulics=none``, ``contact.bodies=none``).
    """
    out = copy.deepcopy(data)
    explicit_material = set()
    appended: set[int] = set()  # list entries the overrides add (any of their keys)
    for text in overrides:
        key, value = parse_override(text)
        parts = key.split(".")
        if (
            parts[0] == "parameters"
            and len(parts) == 2
            and parts[1] not in out.get("parameters", {})
        ):
            known = ", ".join(out.get("parameters", {})) or "none"
            raise CaseError(key, f"unknown case parameter (this case has: {known})")
        node = out
        for depth, part in enumerate(parts[:-1]):
            key_path = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                index = _index(node, part, key_path, append=True)
                if index == len(node):  # a new entry, filled by this and later overrides
                    node.append({})
                    appended.add(id(node[-1]))
                node = node[index]
            elif isinstance(node, dict) and part in node:
                node = node[part]
            else:
                raise CaseError(key_path, "unknown key")
        last = parts[-1]
        if isinstance(node, list):
            index = _index(node, last, key, append=True)
            if index == len(node):
                node.append(value)
            else:
                node[index] = value
        elif isinstance(node, dict):
            if (last not in node and id(node) not in appended
                    and not (parts[0] == "material" and len(parts) == 2)):  # fmt: skip
                raise CaseError(key, "unknown key")
            if value == "none" and isinstance(node.get(last), dict | list):
                if isinstance(node[last], list):
                    node[last] = []
                else:
                    del node[last]  # the section's defaults
                continue
            node[last] = value
        else:
            raise CaseError(key, "unknown key")
        if parts[0] == "material" and len(parts) == 2:
            explicit_material.add(last)
    material = out.get("material", {})
    model = material.get("model")
    if model in schema.MATERIALS and model != data.get("material", {}).get("model"):
        valid = {f.name for f in dataclasses.fields(schema.MATERIALS[model])} | {"model"}
        out["material"] = {
            k: v for k, v in material.items() if k in valid or k in explicit_material
        }
    return out


def _index(node: list, part: str, key: str, append: bool = False) -> int:
    """The list index ``part`` names; with ``append``, one past the end is allowed too."""
    try:
        index = int(part)
    except ValueError:
        raise CaseError(key, "expected a list index") from None
    if not 0 <= index < len(node) + (1 if append else 0):
        extra = f"; {len(node)} appends one" if append else ""
        raise CaseError(key, f"index {index} out of range (the list has {len(node)} entries"
                        f"{extra})")  # fmt: skip
    return index


def material_from_overrides(model: str, overrides: list[str]):
    """A validated material spec of ``model`` with ``material.<key>=value`` overrides."""
    data = apply_overrides({"material": {"model": model}}, list(overrides))
    extra = [k for k in data if k != "material"]
    if extra:
        raise CaseError(extra[0], "only material.<key> overrides apply to a material test")
    spec = _build_discriminated("material", data["material"])
    spec.validate()
    return spec
