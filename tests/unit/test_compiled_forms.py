"""Forms compiled once per run and bound to a later mesh's data assemble as a fresh compile.

The reference is dolfinx's own ``fem.form`` / ``fem.Expression`` on the second mesh; the
tolerance is round-off of the assembled values (1e-12 relative).
"""

from gpfem_fenicsx.compat import MPI

import basix.ufl
import numpy as np
import pytest
import ufl
from dolfinx import fem, la, mesh

from gpfem_fenicsx.compiled_forms import FormCompiler, LayoutChangedError

COORDINATES = basix.ufl.element("Lagrange", "triangle", 1, shape=(2,))


def _mesh(n: int, shift: float):
    """A distorted n x n square with its right side (x = 1) tagged 1."""
    msh = mesh.create_unit_square(MPI.COMM_WORLD, n, n)
    x = msh.geometry.x
    x[:, 0] += shift * np.sin(np.pi * x[:, 0]) * x[:, 1]
    facets = mesh.locate_entities_boundary(msh, 1, lambda p: np.isclose(p[0], 1.0))
    tags = mesh.meshtags(msh, 1, facets, np.ones(facets.size, dtype=np.int32))
    return msh, tags


def _problem(msh, tags, factor: float = 2.0):
    """A residual-like form on msh: P1 vector u, a cell field, a Constant and a boundary term."""
    V = fem.functionspace(msh, ("Lagrange", 1, (2,)))
    Q = fem.functionspace(msh, ("DG", 0))
    u, k = fem.Function(V), fem.Function(Q)
    u.interpolate(lambda p: np.vstack([p[0] ** 2 + p[1], np.sin(p[0]) * p[1]]))
    k.interpolate(lambda p: 1.0 + p[0] * p[1])
    load = fem.Constant(msh, np.array([0.5, -1.5]))
    v = ufl.TestFunction(V)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)
    residual = (k * ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx
                + factor * ufl.dot(load, v) * ds(1))  # fmt: skip
    return residual, u


def _assemble(form) -> np.ndarray:
    vector = fem.assemble_vector(form)
    vector.scatter_reverse(la.InsertMode.add)
    return vector.array[: vector.index_map.size_local * vector.block_size].copy()


def test_a_form_bound_on_a_new_mesh_assembles_as_a_fresh_compile():
    compiler = FormCompiler(MPI.COMM_WORLD, verify=True)
    first, _ = _problem(*_mesh(4, 0.0))
    compiler.form("residual", first)
    second, _ = _problem(*_mesh(7, 0.1))
    bound = _assemble(compiler.form("residual", second))
    fresh = _assemble(fem.form(second))
    assert (compiler.compiled, compiler.rebound) == (1, 1)
    assert np.abs(bound - fresh).max() <= 1e-12 * np.abs(fresh).max()
    assert np.abs(fresh).max() > 0.1  # the boundary term and the cell term both act


def test_an_expression_bound_on_a_new_mesh_evaluates_as_a_fresh_compile():
    compiler = FormCompiler(MPI.COMM_WORLD, verify=True)
    points = np.array([[1 / 3, 1 / 3], [0.2, 0.6]])
    _, u = _problem(*_mesh(3, 0.0))
    compiler.expression("gradient", ufl.grad(u), points)
    msh, tags = _mesh(5, 0.2)
    _, u2 = _problem(msh, tags)
    cells = np.arange(msh.topology.index_map(2).size_local, dtype=np.int32)
    bound = compiler.expression("gradient", ufl.grad(u2), points).eval(msh, cells)
    fresh = fem.Expression(ufl.grad(u2), points).eval(msh, cells)
    assert (compiler.compiled, compiler.rebound) == (1, 1)
    assert np.abs(bound - fresh).max() <= 1e-12 * np.abs(fresh).max()


def test_a_changed_integrand_of_the_same_layout_is_refused_when_verifying():
    compiler = FormCompiler(MPI.COMM_WORLD, verify=True)
    msh, tags = _mesh(3, 0.0)
    compiler.form("residual", _problem(msh, tags, factor=2.0)[0])
    with pytest.raises(LayoutChangedError, match="residual"):
        compiler.form("residual", _problem(msh, tags, factor=3.0)[0])


def test_a_different_layout_compiles_again():
    compiler = FormCompiler(MPI.COMM_WORLD)
    msh, tags = _mesh(3, 0.0)
    residual, _ = _problem(msh, tags)
    compiler.form("residual", residual)
    V2 = fem.functionspace(msh, ("Lagrange", 2, (2,)))
    w, v = fem.Function(V2), ufl.TestFunction(V2)
    compiler.form("residual", ufl.inner(ufl.grad(w), ufl.grad(v)) * ufl.dx)
    assert (compiler.compiled, compiler.rebound) == (2, 0)


def test_a_mesh_of_another_coordinate_variant_compiles_again():
    """gmsh's P1 coordinates are 'equispaced', dolfinx's default 'gll_warped': the kernel of
    one does not bind on the other, so the layout tells them apart (the remesher keeps the
    variant of the mesh it replaces)."""
    compiler = FormCompiler(MPI.COMM_WORLD)
    msh, tags = _mesh(3, 0.0)
    compiler.form("residual", _problem(msh, tags)[0])
    cells = msh.geometry.dofmaps[0]
    variant = basix.ufl.element("Lagrange", "triangle", 1, shape=(2,),
                                lagrange_variant=basix.LagrangeVariant.equispaced)  # fmt: skip
    other = mesh.create_mesh(MPI.COMM_SELF, np.asarray(cells, dtype=np.int64), variant,
                             msh.geometry.x[:, :2].copy())  # fmt: skip
    facets = mesh.locate_entities_boundary(other, 1, lambda p: np.isclose(p[0], 1.0))
    other_tags = mesh.meshtags(other, 1, facets, np.ones(facets.size, dtype=np.int32))
    form = compiler.form("residual", _problem(other, other_tags)[0])
    assert (compiler.compiled, compiler.rebound) == (2, 0)
    assert np.abs(_assemble(form)).max() > 0.1


def test_a_form_rebuilt_with_constants_across_a_power_of_ten_is_reused():
    """UFL orders two Constants in a product by their repr, which holds the creation count:
    counts 999 and 1000 sort the other way round from 1 and 6, and FFCx's signature changes
    although the form is the same.  The structural digest does not; the bound kernel reads
    the constants by position and assembles what a fresh compile does."""
    from ffcx.naming import compute_signature

    from gpfem_fenicsx.compiled_forms import structural_digest

    def build(msh, tags):
        V = fem.functionspace(msh, ("Lagrange", 1, (2,)))
        a, b = fem.Constant(msh, 2.0), fem.Constant(msh, 3.0)
        v = ufl.TestFunction(V)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)
        return a * b * v[0] * ds(1), (a, b)

    compiler = FormCompiler(MPI.COMM_WORLD, verify=True)
    msh, tags = _mesh(3, 0.0)
    probe = fem.Constant(msh, 0.0)._count  # the first pair gets probe + 1 and probe + 2
    if len(str(probe + 1)) != len(str(probe + 2)):
        fem.Constant(msh, 0.0)  # past the power of ten: the first pair sorts by count
    first, (a, _) = build(msh, tags)
    compiler.form("load", first)
    power = 10 ** (len(str(a._count)) + 1)
    msh2, tags2 = _mesh(4, 0.1)
    while fem.Constant(msh2, 0.0)._count < power - 2:
        pass
    second, (a2, b2) = build(msh2, tags2)
    assert (a2._count, b2._count) == (power - 1, power)
    assert compute_signature([first], "") != compute_signature([second], "")
    assert structural_digest(first) == structural_digest(second)
    bound = _assemble(compiler.form("load", second))
    assert (compiler.compiled, compiler.rebound) == (1, 1)
    fresh = _assemble(fem.form(second))
    assert np.abs(bound - fresh).max() <= 1e-12 * np.abs(fresh).max()
