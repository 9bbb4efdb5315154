"""The reference of every case key, generated from the schema (``docs/keys.md``).

Each dataclass of ``schema`` is a section; each field a key with its type, its default, the
values ``validate`` allows (read from the class's ``_one_of`` checks) and its meaning (the
class docstring's ``Attributes`` entry, which states the unit).  ``gpfem docs`` writes the
file; a test checks that it is current.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
import types
import typing

from . import schema

#: the union sections: the key that selects the member, and the members by that key
UNIONS = {"geometry": ("family", schema.GEOMETRIES), "material": ("model", schema.MATERIALS)}
#: list sections, addressed with an index (``loading.dirichlet.0.value``)
LISTS = {
    ("loading", "dirichlet"): schema.Dirichlet, ("loading", "pressure"): schema.Pressure,
    ("loading", "traction"): schema.Traction, ("loading", "schedule"): schema.TimeSegment,
    ("mesh", "refine_boxes"): schema.RefineBox, ("output", "point_probes"): schema.PointProbe,
    ("output", "tool_probes"): schema.ToolProbe, ("contact", "bodies"): schema.RigidBodySpec,
    ("hydraulics", "drained"): schema.DrainedBoundary,
}  # fmt: skip


def attribute_docs(cls) -> dict[str, str]:
    """The ``Attributes:`` entries of a class's docstring and its bases', by field name."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        doc = inspect.getdoc(klass) or ""
        if "Attributes:" not in doc or klass is object:
            continue
        names, text = [], []
        for line in doc.split("Attributes:", 1)[1].splitlines():
            match = re.match(r"^    (\w+(?:, \w+)*): (.*)$", line)
            if match:
                out.update(dict.fromkeys(names, " ".join(text)))
                names, text = match.group(1).split(", "), [match.group(2).strip()]
            elif names and line.startswith("        "):
                text.append(line.strip())
            elif line.strip() and not line.startswith(" "):
                break
        out.update(dict.fromkeys(names, " ".join(text)))
    return out


def allowed_values(cls, also=()) -> dict[str, tuple]:
    """The values each field may take, from the ``_one_of(prefix.name, ...)`` checks.

    Those of the class, its bases and the classes ``also`` (a list's parent section checks
    its entries).
    """
    out = {}
    source = ""
    for klass in (*cls.__mro__, *also):
        if klass is not object:
            try:
                source += inspect.getsource(klass)
            except (OSError, TypeError):
                continue
    for helper in re.findall(r"(_\w+)\(self, prefix\)", source):  # module-level checks
        if inspect.isfunction(getattr(schema, helper, None)):
            source += inspect.getsource(getattr(schema, helper))
    pattern = r'_one_of\(f?"(?:\{(?:prefix|key)\}\.)?(\w+)", [\w.]+, (\(.*?\)|[A-Z_]+)\)'
    for name, allowed in re.findall(pattern, source):
        value = getattr(schema, allowed, None) if allowed.isupper() else ast.literal_eval(allowed)
        if isinstance(value, tuple):
            out[name] = value
    return out


def _type_name(tp) -> str:
    if isinstance(tp, str):
        return tp
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is not None:
        args = ", ".join(_type_name(a) for a in typing.get_args(tp))
        return f"{origin.__name__}[{args}]"
    return getattr(tp, "__name__", str(tp))


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        if dataclasses.is_dataclass(value):
            return "(section)"
    else:
        return "required"
    if isinstance(value, str):
        return f'"{value}"' if value else '""'
    if isinstance(value, tuple | list | dict) and not value:
        return "empty"
    return repr(value)


def _section_of(f: dataclasses.Field):
    """The dataclass a field holds as a section, or None."""
    if f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        if dataclasses.is_dataclass(value):
            return type(value)
    return None


def _rows(cls, prefix: str, parent=None) -> list[str]:
    docs, allowed = attribute_docs(cls), allowed_values(cls, () if parent is None else (parent,))
    hints = typing.get_type_hints(cls)
    rows = []
    for f in dataclasses.fields(cls):
        if _section_of(f) is not None or f.name in ("geometry", "material", "loading"):
            continue
        if any((prefix.rstrip("."), f.name) == key for key in LISTS):
            continue
        values = ", ".join(f"`{v}`" for v in allowed.get(f.name, ()))
        meaning = docs.get(f.name, "").replace("|", "\\|")
        rows.append(f"| `{prefix}{f.name}` | {_type_name(hints[f.name])} | {_default(f)} | "
                    f"{values} | {meaning} |")  # fmt: skip
    return rows


HEADER = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]


def _table(title: str, cls, prefix: str, note: str = "", parent=None) -> list[str]:
    lines = [f"## {title}", ""]
    summary = (inspect.getdoc(cls) or "").split("\n\n")[0].replace("\n", " ")
    if summary:
        lines += [summary, ""]
    if note:
        lines += [note, ""]
    return [*lines, *HEADER, *_rows(cls, prefix, parent), ""]


def key_reference() -> str:
    """``docs/keys.md``: every key of a case, section by section."""
    lines = ["# Case keys", "",
             "Generated from `gpfem_fenicsx/case/schema.py` by `gpfem docs` (a test checks it "
             "is current). Set any key with `--set key=value`; list entries by index "
             "(`loading.dirichlet.0.value`); the index one past the end appends an entry "
             "(`--set loading.dirichlet.4.boundary=left --set loading.dirichlet.4.component=0`); "
             "`none` drops a section or a list to its defaults (`--set hydraulics=none` before "
             "a swap from a pore-pressure formulation to a total-stress one).", ""]  # fmt: skip
    lines += _table("Case", schema.Case, "")
    for section, (selector, members) in UNIONS.items():
        names = ", ".join(f"`{name}`" for name in members)
        lines += [f"`{section}.{selector}` selects the {section}: one of {names} (the tables "
                  "below); its other keys are those of that kind.", ""]  # fmt: skip
        for kind, cls in members.items():
            lines += _table(f"{section} ({section}.{selector} = {kind})", cls, f"{section}.")
    lines += _table("loading", schema.Loading, "loading.")
    for f in dataclasses.fields(schema.Case):
        cls = _section_of(f)
        if cls is not None:
            lines += _table(f.name, cls, f"{f.name}.")
    sections = {f.name: _section_of(f) for f in dataclasses.fields(schema.Case)}
    sections["loading"] = schema.Loading
    for (section, name), cls in LISTS.items():
        lines += _table(f"{section}.{name}.<i>", cls, f"{section}.{name}.<i>.",
                        parent=sections[section])  # fmt: skip
    return "\n".join(lines).rstrip() + "\n"
