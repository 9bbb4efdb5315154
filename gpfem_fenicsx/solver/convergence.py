"""Scale-free, round-off aware Newton convergence test per field block.

Each field b (displacement, the mixed scalar, the pore pressure) has its residual norm
|R_b| and a force (or flux) scale of the current iterate,

    S_b = | T_b |_2,   T_b,i = sum_e |r_e,i| + |f_contact,i| + |f_offset,i|,

the norm of the magnitudes of everything assembled into its rows: every cell's and facet's
contribution r_e,i separately (internal forces, pressure work, loads, fluxes), before they
cancel in the sum, plus the nodal contact and relaxation forces.  A sum of terms of size
|r_e,i| carries a round-off error of a few eps |r_e,i|, so S_b sets both the accuracy that can
be asked of the block and the level at which its residual is round-off (the componentwise
backward error of Oettli & Prager 1964, as in Higham, Accuracy and Stability of Numerical
Algorithms, section 7.1; Abaqus's field-wise "time-averaged flux" criterion compares each
field's residual with its own average flux in the same way).

Tests, on every block at once:

* iteration 0 (no Newton update yet): converged only if |R_b| <= F_b;
* iteration k >= 1: converged if |R_b| <= max(rtol |R_b^0|, atol S_b, F_b);
* a Newton update below stol |x| with the test not met is a stagnation above the round-off
  floor: the solve fails (the step is cut).

The round-off floor F_b = ``ROUND_OFF`` eps (S_b + | |K| w |_b) adds to the summation error
the error of evaluating the terms from a state known to a relative eps: w is the absolute
precision of each unknown (eps h for a displacement, whose strain near f = 1 is known to eps
absolutely, so that a Hencky stress carries an error eps E; |x_j| for a scalar field) and |K|
the entrywise absolute Jacobian at the first Jacobian of each solve (the test before it, at
iteration 0, uses the previous solve's).
"""

from __future__ import annotations

from dataclasses import dataclass

from gpfem_fenicsx.compat import MPI, PETSc

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem, la

EPS = float(np.finfo(np.float64).eps)


def broken_space(W: fem.FunctionSpace) -> fem.FunctionSpace:
    """The discontinuous twin of a (mixed) Lagrange space: same cells, same local dofs."""
    element = W.ufl_element()
    cell = W.mesh.basix_cell()

    def broken(sub):
        shape = sub.reference_value_shape or None
        return basix.ufl.element("Lagrange", cell, sub.embedded_superdegree,
                                 discontinuous=True, shape=shape)  # fmt: skip

    if type(element).__name__ == "_MixedElement":
        return fem.functionspace(
            W.mesh, basix.ufl.mixed_element([broken(s) for s in element.sub_elements])
        )
    return fem.functionspace(W.mesh, broken(element))


class TermMagnitudes:
    """T_i = sum over cells and facets of |their contribution to residual row i| (owned rows).

    The residual form is assembled once more with the test function replaced by the broken
    space's: each cell's element vector lands in its own dofs, whose magnitudes are then
    summed onto the continuous rows (ghost contributions go to their owners).
    """

    def __init__(self, residual: ufl.Form, W: fem.FunctionSpace, compiler):
        """``compiler``: the run's ``compiled_forms.FormCompiler``."""
        Wb = broken_space(W)
        (argument,) = residual.arguments()
        self.form = compiler.form("residual.magnitudes",
                                  ufl.replace(residual, {argument: ufl.TestFunction(Wb)}))
        self._broken = fem.Function(Wb)
        cells = W.mesh.topology.index_map(W.mesh.topology.dim).size_local
        self._rows = _unrolled(W, cells)
        self._broken_dofs = _unrolled(Wb, cells)
        if self._rows.shape != self._broken_dofs.shape:
            raise ValueError("the broken space does not match the unknown space")
        self._vector = la.vector(W.dofmap.index_map, W.dofmap.index_map_bs)
        self.owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs

    def __call__(self) -> np.ndarray:
        """Owned magnitudes at the current state (the constitutive fields as they are)."""
        values = self._broken.x.array
        values[:] = 0.0
        fem.assemble_vector(values, self.form)
        contributions = np.abs(values[self._broken_dofs.ravel()])
        size = self._vector.array.size
        self._vector.array[:] = np.bincount(self._rows.ravel(), contributions, minlength=size)
        self._vector.scatter_reverse(la.InsertMode.add)
        return self._vector.array[: self.owned].copy()


def _unrolled(V: fem.FunctionSpace, cells: int) -> np.ndarray:
    """(cells, dofs per cell) local dof indices of the owned cells, block size unrolled."""
    dofs = np.asarray(V.dofmap.list[:cells])
    bs = V.dofmap.bs
    if bs == 1:
        return dofs
    return (bs * dofs[:, :, None] + np.arange(bs)).reshape(cells, -1)


@dataclass(frozen=True)
class BlockCheck:
    """One convergence test: per block the residual, its scale, tolerance and round-off floor."""

    names: tuple[str, ...]
    residual: np.ndarray
    scale: np.ndarray
    tolerance: np.ndarray
    floor: np.ndarray

    @property
    def met(self) -> bool:
        """Every block within its tolerance."""
        return bool(np.all(self.residual <= self.tolerance))

    @property
    def at_round_off(self) -> bool:
        """Every block's residual within its round-off floor."""
        return bool(np.all(self.residual <= self.floor))

    @property
    def relative(self) -> float:
        """max_b |R_b| / S_b over the blocks above their round-off floor (0 if none).

        A block at its floor is left out: its ratio measures round-off, not convergence (a
        constraint block whose terms cancel has |R_b| ~ S_b ~ eps).
        """
        above = self.residual > self.floor
        if not np.any(above):
            return 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(self.scale[above] > 0.0, self.residual[above] / self.scale[above],
                             np.inf)  # fmt: skip
        return float(ratio.max())


class BlockConvergence:
    """The module's test as a PETSc SNES convergence callback.

    ``blocks`` maps field names to their owned rows in the solution vector; ``magnitudes``
    returns the owned term magnitudes T at the last residual evaluation (``None``: each
    block's scale is 1, so atol is absolute).
    """

    #: |R_b| <= ROUND_OFF eps S_b counts as round-off of the block's scale
    ROUND_OFF = 100.0

    def __init__(self, blocks: dict[str, np.ndarray], rtol: float, atol: float, stol: float,
                 max_iterations: int, comm, magnitudes=None, precision=None):  # fmt: skip
        self.set_blocks(blocks)
        self.rtol, self.atol, self.stol = float(rtol), float(atol), float(stol)
        self.max_iterations = int(max_iterations)
        self.comm = comm
        self.magnitudes = magnitudes
        #: nodal terms added to the residual after assembly (contact, relaxation), owned
        self.extra_terms: list[np.ndarray] = []
        self.first: np.ndarray | None = None
        self.last: BlockCheck | None = None
        self.stagnated = False
        #: per-block | |K| w | of the state-precision floor (zeros until a Jacobian is seen)
        self.state_floor = np.zeros(len(self.names))
        #: owned absolute precision w of each unknown, or None (no state floor)
        self.precision = precision
        self._floor_due = precision is not None

    def set_blocks(self, blocks: dict[str, np.ndarray]) -> None:
        """The owned rows of each block (a Dirichlet set that changed between steps)."""
        self.names = tuple(blocks)
        size = max((int(np.max(rows)) + 1 for rows in blocks.values() if len(rows)), default=0)
        #: block number of each owned row (len(blocks): in no block)
        self._labels = np.full(size, len(blocks), dtype=np.int64)
        for k, rows in enumerate(blocks.values()):
            self._labels[np.asarray(rows, dtype=np.int64)] = k

    def _norms(self, vector: np.ndarray) -> np.ndarray:
        values = vector[: self._labels.size]
        local = np.bincount(self._labels, values * values, minlength=len(self.names) + 1)
        total = np.ascontiguousarray(local[: len(self.names)], dtype=np.float64)
        self.comm.Allreduce(MPI.IN_PLACE, total, op=MPI.SUM)
        return np.sqrt(total)

    def check(self, residual: np.ndarray, iteration: int) -> BlockCheck:
        """Test the owned residual of the last evaluation (collective)."""
        norms = self._norms(residual)
        if self.magnitudes is None:
            scale = np.ones(len(self.names))
        else:
            terms = self.magnitudes()
            for extra in self.extra_terms:
                terms = terms + np.abs(extra[: terms.size])
            scale = self._norms(terms)
        floor = self.ROUND_OFF * EPS * (scale + self.state_floor)
        if iteration == 0:
            self.first = norms
            tolerance = floor
        else:
            tolerance = np.maximum.reduce([self.rtol * self.first, self.atol * scale, floor])
        self.last = BlockCheck(self.names, norms, scale, tolerance, floor)
        return self.last

    def reset(self) -> None:
        """A new solve: the next Jacobian refreshes the state floor."""
        self.first, self.last, self.stagnated = None, None, False
        self._floor_due = self.precision is not None

    def observe_jacobian(self, A) -> None:
        """| |K| w | per block from the assembled Jacobian (first iteration of a solve)."""
        if not self._floor_due:
            return
        self._floor_due = False
        w = A.createVecRight()
        w.array[:] = self.precision()
        indptr, columns, values = A.getValuesCSR()
        absolute = A.duplicate(copy=False)  # the pattern, no values
        absolute.setValuesCSR(indptr, columns, np.abs(values))
        absolute.assemble()
        product = A.createVecLeft()
        absolute.mult(w, product)
        self.state_floor = self._norms(product.array_r)
        for obj in (w, absolute, product):
            obj.destroy()

    def __call__(self, snes, iteration: int, norms) -> int:
        """SNES convergence callback: the reason for (x, update, residual) norms."""
        xnorm, gnorm, fnorm = norms
        reasons = PETSc.SNES.ConvergedReason
        if not np.isfinite(fnorm):
            return reasons.DIVERGED_FNORM_NAN
        residual = snes.getFunction()[0].array_r
        if self.check(residual, iteration).met:
            if iteration == 0:
                return reasons.CONVERGED_FNORM_ABS
            return reasons.CONVERGED_FNORM_RELATIVE
        if iteration >= self.max_iterations:
            return reasons.DIVERGED_MAX_IT
        if iteration > 0 and gnorm <= self.stol * xnorm:
            self.stagnated = True
            return reasons.DIVERGED_DTOL
        return reasons.CONVERGED_ITERATING
