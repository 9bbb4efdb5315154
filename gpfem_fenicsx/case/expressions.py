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
#: the number of arguments each function takes (``pi`` is a constant)
ARITY = {"sqrt": 1, "exp": 1, "log": 1, "sin": 1, "cos": 1, "tan": 1, "abs": 1,
         "arctan2": 2, "minimum": 2, "maximum": 2}  # fmt: skip
#: bounds on an expression: characters, syntax-tree nodes, nesting depth
MAX_LENGTH, MAX_NODES, MAX_DEPTH = 20000, 5000, 200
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
        names = {k: float(v) for k, v in names.items() if _is_number(v)}  # numbers only
        shown = self.text if len(self.text) <= 60 else self.text[:57] + "..."
        if len(self.text) > MAX_LENGTH:
            raise CaseError(key, f"expression longer than {MAX_LENGTH} characters")
        try:
            tree = ast.parse(self.text, mode="eval")
        except SyntaxError as err:
            raise CaseError(key, f"cannot parse expression {shown!r}: {err.msg}") from None
        except (RecursionError, MemoryError, ValueError):
            raise CaseError(key, f"expression {shown!r} is nested too deeply") from None
        if _depth(tree) > MAX_DEPTH or sum(1 for _ in ast.walk(tree)) > MAX_NODES:
            raise CaseError(key, f"expression {shown!r} is larger than {MAX_NODES} terms or "
                            f"{MAX_DEPTH} levels")  # fmt: skip
        called = {id(node.func) for node in ast.walk(tree) if isinstance(node, ast.Call)}
        for node in ast.walk(tree):
            if not isinstance(node, _ALLOWED_NODES):
                raise CaseError(key, f"{type(node).__name__} is not allowed in {shown!r}")
            if isinstance(node, ast.Call):
                name = node.func.id if isinstance(node.func, ast.Name) else None
                if name not in ARITY:
                    what = repr(name) if name else "an expression"
                    raise CaseError(key, f"{what} is not a function in {shown!r} (functions: "
                                    f"{', '.join(ARITY)})")  # fmt: skip
                if node.keywords or len(node.args) != ARITY[name]:
                    raise CaseError(key, f"{name}() takes {ARITY[name]} argument(s) in {shown!r}")
            elif isinstance(node, ast.Name) and id(node) not in called:
                if node.id in ARITY:
                    raise CaseError(key, f"{node.id} is a function: call it, {node.id}(...), "
                                    f"in {shown!r}")  # fmt: skip
                if node.id not in FUNCTIONS and node.id not in names and node.id not in variables:
                    known = ", ".join(sorted(set(variables) | set(names)))
                    raise CaseError(key, f"unknown name {node.id!r} (known: {known})")
            elif isinstance(node, ast.Constant) and not _is_number(node.value):
                raise CaseError(key, f"{node.value!r} is not a number in {shown!r}")
        # every number a float: an integer power such as 9**9**9 is then an overflow, not an
        # unbounded computation
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant):
                node.value = float(node.value)
        self._code = compile(tree, key, "eval")
        self._scope = {"__builtins__": {}, **FUNCTIONS, **names}

    def __call__(self, **variables) -> np.ndarray:
        """Evaluate with the given variables (scalars or arrays)."""
        return eval(self._code, self._scope, variables)


def _depth(node: ast.AST) -> int:
    """Nesting depth of a syntax tree (iterative: a deep tree must not recurse)."""
    deepest, stack = 0, [(node, 1)]
    while stack:
        current, level = stack.pop()
        deepest = max(deepest, level)
        stack.extend((child, level + 1) for child in ast.iter_child_nodes(current))
    return deepest


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def sample_points(case: Case) -> dict[str, np.ndarray]:
    """Where every expression is evaluated at validation.

    Four points inside the geometry's box (a third and two thirds across it, off the axes
    and edges) at t = 0.25, 0.5 and 1.
    """
    x0, x1 = case.geometry.x_range
    y0 = float(getattr(case.geometry, "y0", 0.0))
    length = case.geometry.characteristic_length
    fx, fy, ft = np.meshgrid([0.31, 0.67], [0.31, 0.67], [0.25, 0.5, 1.0], indexing="ij")
    x = x0 + fx.ravel() * (x1 - x0)
    y = y0 + fy.ravel() * length
    t = ft.ravel()
    return {"x": x, "y": y, "xc": x, "yc": y, "t": t, "time": t}


def check_expressions(case: Case) -> None:
    """Compile every expression of a case and evaluate it at the sample points.

    An error there (a division by zero, a non-finite value, a wrong shape) is a CaseError.
    """
    names = namespace(case)
    at = sample_points(case)
    for i, bc in enumerate(case.loading.dirichlet):
        expr = CompiledExpression(f"loading.dirichlet.{i}.value", bc.value, names,
                                  ("x", "y", "t", "time"))  # fmt: skip
        _try(expr, at, ("x", "y", "t", "time"))
        if bc.region:
            _try(dirichlet_region(i, bc, names), at, ("xc", "yc", "t", "time"))
    for i, load in enumerate(case.loading.pressure):
        expr = CompiledExpression(f"loading.pressure.{i}.value", load.value, names,
                                  ("t", "time"))  # fmt: skip
        _try(expr, at, ("t", "time"))
    from .schema import HYDRO_FORMULATIONS

    if case.formulation in HYDRO_FORMULATIONS:
        hyd = case.hydraulics
        for i, bc in enumerate(hyd.drained):
            expr = CompiledExpression(f"hydraulics.drained.{i}.value", bc.value, names,
                                      ("x", "y", "t", "time"))  # fmt: skip
            _try(expr, at, ("x", "y", "t", "time"))
        expr = CompiledExpression("hydraulics.initial_pore_pressure", hyd.initial_pore_pressure,
                                  names, ("x", "y"))  # fmt: skip
        _try(expr, at, ("x", "y"))


def dirichlet_region(index: int, bc, names: dict[str, float]) -> CompiledExpression:
    """The compiled ``region`` of the ``index``-th Dirichlet condition (current ``xc``, ``yc``)."""
    return CompiledExpression(f"loading.dirichlet.{index}.region", bc.region, names,
                              ("xc", "yc", "t", "time"))  # fmt: skip


def _try(expr: CompiledExpression, at: dict[str, np.ndarray], variables: tuple[str, ...]) -> None:
    """Evaluate at the sample points; any failure or non-finite value is a CaseError."""
    values = {name: at[name] for name in variables}
    shown = expr.text if len(expr.text) <= 60 else expr.text[:57] + "..."
    try:
        with np.errstate(divide="raise", over="raise", invalid="raise", under="ignore"):
            result = np.asarray(expr(**values), dtype=float)
    except FloatingPointError as err:
        where = f"({', '.join(variables)}) = {_where(values)}"
        raise CaseError(expr.key, f"{shown!r} fails at the sample points {where}: {err}") from None
    except (ZeroDivisionError, OverflowError, ArithmeticError) as err:
        raise CaseError(expr.key, f"{shown!r}: {type(err).__name__} ({err})") from None
    except Exception as err:
        raise CaseError(expr.key, f"cannot evaluate {shown!r}: {err}") from None
    size = next(iter(values.values())).size
    if result.ndim > 1 or result.size not in (1, size):
        raise CaseError(expr.key, f"{shown!r} does not give one number per point")
    if not np.all(np.isfinite(result)):
        raise CaseError(expr.key, f"{shown!r} is not finite at the sample points "
                        f"({', '.join(variables)}) = {_where(values)}")  # fmt: skip


def _where(values: dict[str, np.ndarray]) -> str:
    """The sample points in words (the first few)."""
    rows = np.stack([np.broadcast_to(v, next(iter(values.values())).shape)
                     for v in values.values()], 1)[:3]  # fmt: skip
    return "; ".join("(" + ", ".join(f"{v:.3g}" for v in row) + ")" for row in rows) + "; ..."
