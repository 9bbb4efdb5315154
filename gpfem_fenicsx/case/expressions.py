"""Small arithmetic expressions of coordinates, load factor, time and case parameters.

Boundary values in a case are strings such as ``"-0.5 * height * t"`` so that the resolved
case stays a plain TOML file.  Only arithmetic, a fixed set of numpy functions and known
names are allowed; anything else is a :class:`CaseError`.
"""

from __future__ import annotations

import ast
from dataclasses import fields
from typing import TYPE_CHECKING

import numpy as np

from .errors import CaseError

if TYPE_CHECKING:
    from .schema import Case

FUNCTIONS = {
    "sqrt": np.sqrt,
    "exp": np.exp,
    "log": np.log,
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "arctan2": np.arctan2,
    "abs": np.abs,
    "minimum": np.minimum,
    "maximum": np.maximum,
    "pi": np.pi,
}
_ALLOWED_NODES = (
    ast.Expression, ast.BinOp, ast.UnaryOp, ast.Call, ast.Name, ast.Load, ast.Constant,
    ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd, ast.Mod,
)  # fmt: skip


def namespace(case: Case) -> dict[str, float]:
    """Names an expression may use besides x, y, t: geometry fields and case parameters."""
    names = {f.name: getattr(case.geometry, f.name) for f in fields(case.geometry)}
    names.update(case.parameters)
    return names


class CompiledExpression:
    """An expression compiled once and evaluated on numpy arrays."""

    def __init__(self, key: str, text: str, names: dict[str, float], variables: tuple[str, ...]):
        self.key = key
        self.text = str(text)
        try:
            tree = ast.parse(self.text, mode="eval")
        except SyntaxError as err:
            raise CaseError(key, f"cannot parse expression {self.text!r}: {err.msg}") from None
        for node in ast.walk(tree):
            if not isinstance(node, _ALLOWED_NODES):
                raise CaseError(key, f"{type(node).__name__} is not allowed in {self.text!r}")
            if isinstance(node, ast.Name) and node.id not in FUNCTIONS:
                if node.id not in names and node.id not in variables:
                    known = ", ".join(sorted(set(variables) | set(names)))
                    raise CaseError(key, f"unknown name {node.id!r} (known: {known})")
        self._code = compile(tree, key, "eval")
        self._scope = {"__builtins__": {}, **FUNCTIONS, **names}

    def __call__(self, **variables) -> np.ndarray:
        """Evaluate with the given variables (scalars or arrays)."""
        return eval(self._code, self._scope, variables)


def check_expressions(case: Case) -> None:
    """Compile and evaluate every expression of a case once, at t = 0 and t = 1."""
    names = namespace(case)
    for i, bc in enumerate(case.loading.dirichlet):
        expr = CompiledExpression(f"loading.dirichlet.{i}.value", bc.value, names,
                                  ("x", "y", "t", "time"))  # fmt: skip
        _try(expr, x=np.zeros(2), y=np.ones(2), t=1.0, time=1.0)
        if bc.region:
            _try(dirichlet_region(i, bc, names), xc=np.zeros(2), yc=np.ones(2), t=1.0, time=1.0)
    for i, load in enumerate(case.loading.pressure):
        expr = CompiledExpression(f"loading.pressure.{i}.value", load.value, names,
                                  ("t", "time"))  # fmt: skip
        _try(expr, t=1.0, time=1.0)
    from .schema import HYDRO_FORMULATIONS

    if case.formulation in HYDRO_FORMULATIONS:
        hyd = case.hydraulics
        for i, bc in enumerate(hyd.drained):
            expr = CompiledExpression(f"hydraulics.drained.{i}.value", bc.value, names,
                                      ("x", "y", "t", "time"))  # fmt: skip
            _try(expr, x=np.zeros(2), y=np.ones(2), t=1.0, time=1.0)
        expr = CompiledExpression("hydraulics.initial_pore_pressure", hyd.initial_pore_pressure,
                                  names, ("x", "y"))  # fmt: skip
        _try(expr, x=np.zeros(2), y=np.ones(2))


def dirichlet_region(index: int, bc, names: dict[str, float]) -> CompiledExpression:
    """The compiled ``region`` of the ``index``-th Dirichlet condition (current ``xc``, ``yc``)."""
    return CompiledExpression(f"loading.dirichlet.{index}.region", bc.region, names,
                              ("xc", "yc", "t", "time"))  # fmt: skip


def _try(expr: CompiledExpression, **variables) -> None:
    try:
        with np.errstate(all="ignore"):
            expr(**variables)
    except Exception as err:
        raise CaseError(expr.key, f"cannot evaluate {expr.text!r}: {err}") from None
