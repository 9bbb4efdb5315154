"""UFL forms and expressions JIT-compiled once per run and bound to each mesh epoch's data.

A remesh builds a new mesh, new spaces and new Functions, but the UFL structure of every
form is the same: it is built by the same code from the same case.  FFCx's JIT (the
signature hash and the load of the cached module) therefore runs for the first epoch only.
A later epoch binds the compiled kernels to its own coefficients, constants and
integration entities, which is what ``dolfinx.fem.form`` and ``dolfinx.fem.Expression`` do
after their JIT call.

A kernel is reused only for a form (or expression) of the same name and the same layout:
the same arguments, the coefficients' elements in order, the constants' shapes, the
integrals' types, subdomains and metadata (and an expression's points).  A different
layout compiles again.  With ``GPFEM_VERIFY_FORMS=1`` every reuse also compares the
integrands' structure (``structural_digest``) and raises on a difference (the test suite
sets it).  FFCx's own signature cannot serve: UFL orders the operands of a sum or product of
two Constants by their repr, which holds their creation count, so the same form built later
can order them the other way and get another signature.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field

from gpfem_fenicsx.compat import MPI

import numpy as np
import ufl
import ufl.algorithms
from dolfinx import cpp as _cpp
from dolfinx import default_scalar_type, fem, jit
from dolfinx.fem import IntegralType
from dolfinx.fem.forms import form_cpp_class, get_integration_domains
from ufl.argument import Argument
from ufl.classes import Product, Sum
from ufl.coefficient import Coefficient
from ufl.constant import Constant
from ufl.constantvalue import ScalarValue
from ufl.core.multiindex import FixedIndex, MultiIndex
from ufl.corealg.traversal import unique_post_traversal
from ufl.variable import Label

VERIFY_VARIABLE = "GPFEM_VERIFY_FORMS"


class LayoutChangedError(RuntimeError):
    """A form's UFL differs from the one compiled under its name and layout."""


@dataclass(frozen=True)
class _Kernel:
    """A compiled ufcx form or expression, its CFFI module, code and structural digest."""

    ufcx: object
    module: object
    code: object
    signature: str | None


_COMMUTATIVE = (Sum._ufl_typecode_, Product._ufl_typecode_)


def _terminal_data(node, numbers: dict) -> tuple:
    """A terminal's role: form arguments by their number in the form, values by value."""
    if isinstance(node, (Coefficient, Constant)):
        return (type(node).__name__, numbers[node], node.ufl_shape, _element(node)
                if isinstance(node, Coefficient) else None)  # fmt: skip
    if isinstance(node, Argument):
        return ("Argument", node.number(), node.part(), _element(node))
    if isinstance(node, MultiIndex):  # free indices by position only (see structural_digest)
        return ("MultiIndex", tuple(int(i) if isinstance(i, FixedIndex) else "i"
                                    for i in node.indices()))  # fmt: skip
    if isinstance(node, ScalarValue):
        return ("Value", repr(node.value()))
    if isinstance(node, Label):
        return ("Label",)
    return (type(node).__name__, node.ufl_shape)


def _expression_digest(expr, numbers: dict, memo: dict) -> str:
    """Digest of an expression DAG: terminals by role, sums and products as unordered."""
    for node in unique_post_traversal(expr):
        if node in memo:
            continue
        if node._ufl_is_terminal_:
            key = ("T", _terminal_data(node, numbers))
        else:
            children = [memo[o] for o in node.ufl_operands]
            if node._ufl_typecode_ in _COMMUTATIVE:
                children.sort()
            key = (node._ufl_typecode_, tuple(children))
        memo[node] = hashlib.sha1(repr(key).encode()).hexdigest()
    return memo[expr]


def structural_digest(ufl_object) -> str:
    """A digest of a form or (expression, points) that two builds of it share.

    Coefficients and constants count by their position in the form (creation order: the
    positions the bound kernel reads them at), arguments by number; the operands of a sum or
    product are unordered; free indices count by position only (an index permutation inside
    one integrand, which no epoch-dependent code makes, is not told apart).
    """
    if isinstance(ufl_object, ufl.Form):
        coefficients, constants = ufl_object.coefficients(), ufl_object.constants()
        numbers = {c: k for k, c in enumerate(coefficients)}
        numbers.update({c: k for k, c in enumerate(constants)})
        memo: dict = {}
        data = [(_expression_digest(i.integrand(), numbers, memo), i.integral_type(),
                 i.subdomain_id(), repr(sorted(i.metadata().items())))
                for i in ufl_object.integrals()]  # fmt: skip
    else:
        expr, points = ufl_object
        numbers = {c: k for k, c in enumerate(ufl.algorithms.extract_coefficients(expr))}
        numbers.update({c: k for k, c in
                        enumerate(ufl.algorithms.analysis.extract_constants(expr))})  # fmt: skip
        data = [_expression_digest(expr, numbers, {}), points.tobytes().hex()]
    return hashlib.sha256(repr(data).encode()).hexdigest()


def _element(terminal) -> str:
    return repr(terminal.ufl_element())


def _coordinates(domain) -> str:
    return repr(domain.ufl_coordinate_element())


def form_layout(form: ufl.Form) -> tuple:
    """Coordinate, argument, coefficient and constant elements and the integrals of a form."""
    return (
        tuple(_coordinates(d) for d in form.ufl_domains()),
        tuple((a.number(), a.part(), _element(a)) for a in form.arguments()),
        tuple(_element(c) for c in form.coefficients()),
        tuple(c.ufl_shape for c in form.constants()),
        tuple(
            (i.integral_type(), i.subdomain_id(), tuple(sorted(i.metadata().items())))
            for i in form.integrals()
        ),
    )


def expression_layout(expr, points: np.ndarray) -> tuple:
    """Coordinates, arguments, coefficients, constants, shape and points of an expression."""
    return (
        tuple(_coordinates(d) for d in ufl.domain.extract_domains(expr)),
        tuple(_element(a) for a in ufl.algorithms.extract_arguments(expr)),
        tuple(_element(c) for c in ufl.algorithms.extract_coefficients(expr)),
        tuple(c.ufl_shape for c in ufl.algorithms.analysis.extract_constants(expr)),
        expr.ufl_shape,
        points.shape,
        points.tobytes(),
    )


@dataclass
class FormCompiler:
    """The run's compiled kernels, by name and layout (module docstring).

    ``compiled`` counts JIT calls, ``rebound`` the forms and expressions bound to a kernel
    compiled for an earlier epoch.
    """

    comm: MPI.Comm
    verify: bool = field(default_factory=lambda: os.environ.get(VERIFY_VARIABLE) == "1")
    compiled: int = 0
    rebound: int = 0
    _kernels: dict = field(default_factory=dict, repr=False)

    def form(self, name: str, form: ufl.Form) -> fem.Form:
        """The dolfinx Form of ``form``, compiled at its first use."""
        kernel = self._kernel(("form", name, form_layout(form)), form, name)
        return _bind_form(form, kernel)

    def expression(self, name: str, expr, points: np.ndarray) -> fem.Expression:
        """The dolfinx Expression of ``expr`` at reference ``points``, compiled at first use."""
        points = np.ascontiguousarray(points, dtype=np.float64)
        kernel = self._kernel(("expression", name, expression_layout(expr, points)),
                              (expr, points), name)  # fmt: skip
        return BoundExpression(expr, kernel)

    def _kernel(self, key: tuple, ufl_object, name: str) -> _Kernel:
        kernel = self._kernels.get(key)
        if kernel is not None:
            if self.verify and structural_digest(ufl_object) != kernel.signature:
                raise LayoutChangedError(
                    f"{name}: its UFL differs from the form compiled for an earlier mesh "
                    "epoch with the same layout; the compiled kernel cannot be reused"
                )  # fmt: skip
            self.rebound += 1
            return kernel
        ufcx, module, code = jit.ffcx_jit(
            self.comm, ufl_object, form_compiler_options={"scalar_type": default_scalar_type}
        )  # fmt: skip
        signature = structural_digest(ufl_object) if self.verify else None
        kernel = _Kernel(ufcx, module, code, signature)
        self._kernels[key] = kernel
        self.compiled += 1
        return kernel


def _address(kernel: _Kernel):
    ffi = kernel.module.ffi
    return ffi.cast("uintptr_t", ffi.addressof(kernel.ufcx))


def _bind_form(form: ufl.Form, kernel: _Kernel) -> fem.Form:
    """A dolfinx Form of a compiled kernel with this form's spaces, data and entities."""
    ufcx = kernel.ufcx
    subdomain_data = form.subdomain_data()
    (domain,) = subdomain_data.keys()
    mesh = domain.ufl_cargo()
    spaces = [a.ufl_function_space()._cpp_object for a in form.arguments()]
    coefficients = form.coefficients()
    packed = [coefficients[ufcx.original_coefficient_positions[i]]._cpp_object
              for i in range(ufcx.num_coefficients)]  # fmt: skip
    constants = [c._cpp_object for c in form.constants()]
    offsets = [ufcx.form_integral_offsets[i] for i in range(len(IntegralType) + 1)]
    ids = {IntegralType(i).name: [ufcx.form_integral_ids[j]
                                  for j in range(offsets[i], offsets[i + 1])]
           for i in range(len(IntegralType))}  # fmt: skip
    entities = {IntegralType[kind]: get_integration_domains(IntegralType[kind], data[0], ids[kind])
                for kind, data in subdomain_data[domain].items()}  # fmt: skip
    cpp_form = form_cpp_class(default_scalar_type)(
        [_address(kernel)], spaces, packed, constants, entities, [], mesh
    )  # fmt: skip
    return fem.Form(cpp_form, ufcx, kernel.code, kernel.module)


class BoundExpression(fem.Expression):
    """A dolfinx Expression bound to a compiled kernel.

    It sets the attributes that ``fem.Expression`` sets after its JIT call.
    """

    def __init__(self, expr, kernel: _Kernel):
        ufcx = kernel.ufcx
        self._ufcx_expression = ufcx
        self._code = kernel.code
        self._ufl_expression = expr
        coefficients = ufl.algorithms.extract_coefficients(expr)
        packed = [coefficients[ufcx.original_coefficient_positions[i]]._cpp_object
                  for i in range(ufcx.num_coefficients)]  # fmt: skip
        constants = [c._cpp_object for c in ufl.algorithms.analysis.extract_constants(expr)]
        arguments = ufl.algorithms.extract_arguments(expr)
        if len(arguments) > 1:
            raise ValueError("an expression takes at most one argument")
        self._argument_space = arguments[0].ufl_function_space()._cpp_object if arguments else None
        if np.dtype(default_scalar_type) != np.float64:
            raise TypeError("compiled expressions are bound for float64 only")
        self._cpp_object = _cpp.fem.create_expression_float64(
            _address(kernel), packed, constants, [], self._argument_space
        )  # fmt: skip
