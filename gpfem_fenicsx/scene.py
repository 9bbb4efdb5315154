"""One mesh epoch: mesh, tags, spaces, fields, measures, history and boundary conditions.

A scene allocates exactly what the formulation and the material declare: the unknown fields
of the formulation, the stress and tangent quadrature Functions the constitutive bridge
fills, the material's history variables and the formulation's kinematic history.  Nothing
else (no pore pressure in a total-stress case, no contact data without a body).
"""

from __future__ import annotations

from dataclasses import dataclass

from gpfem_fenicsx.compat import MPI

import basix.ufl
import numpy as np
import ufl
from dolfinx import default_scalar_type, fem

from gpfem_fenicsx.case.expressions import CompiledExpression, dirichlet_region, namespace
from gpfem_fenicsx.case.schema import Case
from gpfem_fenicsx.formulations.base import Requirements
from gpfem_fenicsx.materials import Material

#: Quadrature Functions written by the constitutive bridge: (name, value shape).
CONSTITUTIVE_FIELDS = (("stress", (4,)), ("tangent", (4, 5)))


@dataclass
class DirichletData:
    """The prescribed-displacement dofs of one condition and its value expression."""

    component: int
    dofs: np.ndarray  # local dofs (owned and ghost) of the collapsed component space
    coordinates: np.ndarray  # (n, 2) original coordinates of those dofs
    expression: CompiledExpression
    parent: np.ndarray  # the same dofs in the displacement (sub)space of the unknown
    nodes: np.ndarray  # local geometry node of each dof (current position)
    region: CompiledExpression | None = None  # where the condition holds (``Dirichlet.region``)
    active: np.ndarray | None = None  # held dofs (all without a region)


class FlowConstants:
    """Pore-water constants of a hydro-mechanical scene as UFL constants.

    Mobility k / gamma_w, 1 / K_w, gamma_w, gamma_sat, FPL factor and the physical time
    increment of the step (set by ``Scene.set_load_step``); constants, so that a new value
    needs no recompilation.
    """

    def __init__(self, mesh, hyd):
        def constant(value):
            return fem.Constant(mesh, default_scalar_type(value))

        self.mobility = constant(hyd.mobility)
        self.inverse_water_modulus = constant(1.0 / hyd.water_bulk_modulus)
        self.water_unit_weight = constant(hyd.water_unit_weight)
        self.saturated_unit_weight = constant(hyd.saturated_unit_weight)
        self.fpl = constant(hyd.fpl)
        self.time_increment = constant(0.0)
        self.initial_porosity = hyd.porosity
        self.gravity = hyd.gravity


class Scene:
    """Spaces, fields, measures, history and BCs of one mesh epoch."""

    def __init__(self, tagged_mesh, case: Case, requirements: Requirements, material: Material,
                 reference_nodes: np.ndarray | None = None):  # fmt: skip
        """Allocate the epoch's spaces, fields and history.

        ``reference_nodes`` (local geometry nodes, 2) are the particles' original positions X:
        the loading expressions are evaluated there.  Default: the mesh's own coordinates
        (the first epoch); a remeshed epoch passes the transferred positions.
        """
        self.case = case
        self.mesh = tagged_mesh.mesh
        if reference_nodes is None:
            reference_nodes = self.mesh.geometry.x[:, :2].copy()
        self.reference_nodes = np.asarray(reference_nodes, dtype=np.float64)
        #: node_blocks and dof_nodes per field (inverse maps: P1 on the geometry's nodes)
        self._node_blocks: dict = {}
        self.facet_tags = tagged_mesh.facet_tags
        self.boundary_ids = tagged_mesh.boundary_ids
        self.comm = self.mesh.comm
        self.axisymmetric = case.analysis == "axisymmetric"
        self.requirements = requirements
        x = ufl.SpatialCoordinate(self.mesh)
        #: R in axisymmetry (UFL), None in plane strain.
        self.radius = x[0] if self.axisymmetric else None
        #: measure weight: R in axisymmetry (per radian), 1 in plane strain (per unit thickness).
        self.volume_weight = x[0] if self.axisymmetric else 1.0

        q = requirements.quadrature_degree
        self.quadrature_degree = q
        self.dx = ufl.Measure(
            "dx",
            domain=self.mesh,
            metadata={"quadrature_degree": q, "quadrature_scheme": "default"},
        )
        # exact (degree 2) rule and the cell centroids of the pressure projection
        self.dx_exact = ufl.Measure("dx", domain=self.mesh, metadata={"quadrature_degree": 2})
        self.cell_centroid = fem.Function(
            fem.functionspace(self.mesh, ("DG", 0, (2,))), name="centroid"
        )
        #: centroid radius R_c of the axisymmetric PPP weight; None in plane strain.
        self.cell_radius = self.cell_centroid[0] if self.axisymmetric else None
        self._update_centroids()
        self.ds = ufl.Measure(
            "ds",
            domain=self.mesh,
            subdomain_data=self.facet_tags,
            metadata={"quadrature_degree": 2},
        )

        self._build_unknowns(requirements)

        # constitutive quadrature Functions
        cell = self.mesh.basix_cell()
        self.quadrature: dict[str, fem.Function] = {}
        for name, shape in CONSTITUTIVE_FIELDS:
            element = basix.ufl.quadrature_element(
                cell, value_shape=shape, scheme="default", degree=q
            )
            self.quadrature[name] = fem.Function(fem.functionspace(self.mesh, element), name=name)
        stress_space = self.quadrature["stress"].function_space
        self.quadrature_points = stress_space.element.interpolation_points
        cmap = self.mesh.topology.index_map(self.mesh.topology.dim)
        self.num_cells = cmap.size_local + cmap.num_ghosts
        self.num_gauss_points = self.num_cells * self.quadrature_points.shape[0]

        # converged history as quadrature Functions: the material's variables in one block
        # (the kernel's layout), then each kinematic variable; numpy views for the kernels
        self.history_functions: dict[str, fem.Function] = {}
        blocks = [("material_history", material.history_size, material.initial_history(1)[0])]
        blocks += [
            (h.name, h.size, np.asarray(h.initial, float)) for h in requirements.kinematic_history
        ]
        views = {}
        for name, size, initial in blocks:
            element = basix.ufl.quadrature_element(
                cell, value_shape=(size,), scheme="default", degree=q
            )
            fn = fem.Function(fem.functionspace(self.mesh, element), name=name)
            views[name] = fn.x.array.reshape(-1, size)
            views[name][:] = initial
            self.history_functions[name] = fn
        self.material_history = views.pop("material_history")
        self.history: dict[str, np.ndarray] = {
            name: self.material_history[:, sl] for name, sl in material.history_slices().items()
        }
        self.history.update(views)
        self._cell_history: dict[str, fem.Function] = {}

        self._build_loading()
        #: converged values of the total nodal fields the forms difference (pw_n)
        self.previous: dict[str, fem.Function] = {}
        #: pore-water constants (hydro-mechanical formulations only; None otherwise)
        self.flow = None
        if requirements.hydro_mechanical:
            self._build_flow()

    def cell_history(self, name: str) -> fem.Function:
        """A converged kinematic history variable as a DG0 Function, for rules other than q.

        A quadrature Function has values only at its own rule's points: in an integral of
        another degree (``dx_exact``) FFCx evaluates the whole integral at those points
        instead, and a term that vanishes there (PPP at the centroid) is lost.  With one
        Gauss point per cell the history is a cell constant, so the DG0 Function shares the
        quadrature Function's vector and follows every update of it.
        """
        if name not in self._cell_history:
            source = self.history_functions[name]
            space = source.function_space
            size = space.value_shape[0] if space.value_shape else 1
            cell_space = fem.functionspace(self.mesh, ("DG", 0, (size,)))
            if self.quadrature_points.shape[0] != 1 or not np.array_equal(
                cell_space.dofmap.list, space.dofmap.list
            ):
                raise ValueError(f"history '{name}' is not one value per cell")
            self._cell_history[name] = fem.Function(cell_space, x=source.x, name=f"{name}_cell")
        return self._cell_history[name]

    # ------------------------------------------------------------------ pore water
    def _build_flow(self) -> None:
        """Flow constants, pw_n, the drained-boundary conditions and the initial pw."""
        hyd = self.case.hydraulics
        self.flow = FlowConstants(self.mesh, hyd)
        V = self.spaces["pore_pressure"]
        self.previous["pore_pressure"] = fem.Function(V, name="pore_pressure_previous")
        names = namespace(self.case)
        fdim = self.mesh.topology.dim - 1
        index = [s.name for s in self.requirements.unknowns].index("pore_pressure")
        W = self.unknown_space.sub(index)
        self._drained = []
        per_dof = []
        g = fem.Function(V, name="drained_pore_pressure")
        coords = self.reference_nodes[self._nodes_of_dofs(V)]
        for i, bc in enumerate(hyd.drained):
            facets = self.facet_tags.find(self.boundary_ids[bc.boundary])
            parent, plain = fem.locate_dofs_topological((W, V), fdim, facets)
            expr = CompiledExpression(f"hydraulics.drained.{i}.value", bc.value, names,
                                      ("x", "y", "t", "time"))  # fmt: skip
            plain = np.asarray(plain)
            self._drained.append((plain, coords[plain], expr))
            per_dof.append(np.stack([np.asarray(parent), plain], 1))
        self._drained_values = g
        if per_dof:
            pairs = np.unique(np.concatenate(per_dof), axis=0)
            dofs = [pairs[:, 0].astype(np.int32), pairs[:, 1].astype(np.int32)]
            self.bcs.append(fem.dirichletbc(g, dofs, W))
        initial = CompiledExpression("hydraulics.initial_pore_pressure",
                                     hyd.initial_pore_pressure, names, ("x", "y"))  # fmt: skip
        self._initial_pore_pressure = np.broadcast_to(
            initial(x=coords[:, 0], y=coords[:, 1]), (coords.shape[0],)
        ).astype(float)

    def initial_pore_pressure(self) -> np.ndarray:
        """Initial pw at the local dofs of the plain pore-pressure space (Pa)."""
        return self._initial_pore_pressure.copy()

    def commit_fields(self) -> None:
        """pw_n := pw after a converged step (or a new epoch); no-op without pore pressure."""
        for name, fn in self.previous.items():
            fn.x.array[:] = self.field_values(name)

    # ------------------------------------------------------------------ unknowns
    def _build_unknowns(self, requirements: Requirements) -> None:
        """The solver's unknown: one P1 space, or a mixed space of the formulation's fields.

        ``solution`` is what Newton iterates; ``parts`` / ``tests`` are its UFL components by
        field name.  ``spaces[name]`` is a plain (non-mixed) space of each field and
        ``dof_maps[name]`` the indices of its (unrolled, local + ghost) dofs in
        ``solution.x.array``, so numpy code never needs to know the mixed layout.
        """
        specs = requirements.unknowns
        cell = self.mesh.basix_cell()
        self.spaces: dict[str, fem.FunctionSpace] = {}
        self.dof_maps: dict[str, np.ndarray] = {}
        self.incremental = {s.name: s.incremental for s in specs}
        for s in specs:
            self.spaces[s.name] = fem.functionspace(self.mesh, ("Lagrange", s.degree, s.shape))
        if len(specs) == 1:
            W = self.spaces[specs[0].name]
            self.solution = fem.Function(W, name=specs[0].name)
            self.parts = {specs[0].name: self.solution}
            self.tests = {specs[0].name: ufl.TestFunction(W)}
            self.dof_maps[specs[0].name] = np.arange(self.solution.x.array.size)
            self._displacement_view = W
        else:
            elements = [basix.ufl.element("Lagrange", cell, s.degree, shape=s.shape) for s in specs]
            W = fem.functionspace(self.mesh, basix.ufl.mixed_element(elements))
            self.solution = fem.Function(W, name="solution")
            self.parts = dict(zip((s.name for s in specs), ufl.split(self.solution), strict=True))
            self.tests = dict(zip((s.name for s in specs), ufl.TestFunctions(W), strict=True))
            for i, s in enumerate(specs):
                V = self.spaces[s.name]
                bs = V.dofmap.bs
                nodes = V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts
                out = np.empty(nodes * bs, dtype=np.int64)
                if bs == 1:
                    out[V.dofmap.list.ravel()] = W.sub(i).dofmap.list.ravel()
                else:
                    for c in range(bs):
                        out[bs * V.dofmap.list.ravel() + c] = W.sub(i).sub(c).dofmap.list.ravel()
                self.dof_maps[s.name] = out
            self._displacement_view = W.sub([s.name for s in specs].index("displacement"))
        self.unknown_space = W
        self.trial = ufl.TrialFunction(W)

    def field_values(self, name: str, array: np.ndarray | None = None) -> np.ndarray:
        """Dofs of field ``name`` (plain-space layout) taken from a solution-layout array."""
        source = self.solution.x.array if array is None else array
        return source[self.dof_maps[name]]

    # ------------------------------------------------------------------ loading
    def _build_loading(self) -> None:
        case = self.case
        names = namespace(case)
        V = self._displacement_view
        fdim = self.mesh.topology.dim - 1
        # one DirichletBC per component, on the collapsed component space
        self._component_spaces = [V.sub(c).collapse() for c in (0, 1)]
        self.dirichlet: list[DirichletData] = []
        self.bcs = []
        for i, bc in enumerate(case.loading.dirichlet):
            Vc, _ = self._component_spaces[bc.component]
            facets = self.facet_tags.find(self.boundary_ids[bc.boundary])
            parent, collapsed = fem.locate_dofs_topological((V.sub(bc.component), Vc), fdim, facets)
            expr = CompiledExpression(
                f"loading.dirichlet.{i}.value", bc.value, names, ("x", "y", "t", "time")
            )
            collapsed = np.asarray(collapsed)
            nodes = self._nodes_of_dofs(Vc)[collapsed]
            region = dirichlet_region(i, bc, names) if bc.region else None
            self.dirichlet.append(DirichletData(
                bc.component, collapsed, self.reference_nodes[nodes], expr, np.asarray(parent),
                nodes, region, np.ones(collapsed.size, dtype=bool),
            ))  # fmt: skip
        self._loaded_condition = None
        for i, final in enumerate(self.prescribed_displacement(1.0)):
            if self.comm.allreduce(float(np.max(np.abs(final), initial=0.0)), op=MPI.MAX) > 0:
                self._loaded_condition = i
                break
        self.dirichlet_increment = []
        #: position in ``bcs`` of each component's condition (None: the component is free)
        self._bc_slot: list[int | None] = []
        for c in (0, 1):
            Vc, _ = self._component_spaces[c]
            self.dirichlet_increment.append(fem.Function(Vc, name=f"dirichlet_increment_{c}"))
            if any(d.component == c for d in self.dirichlet):
                self._bc_slot.append(len(self.bcs))
                self.bcs.append(self._component_bc(c))
            else:
                self._bc_slot.append(None)
        self.update_dirichlet_regions(0.0)
        self.pressures: dict[str, fem.Constant] = {}
        #: per boundary, the UFL weight of a faded pressure (``Pressure.fade_below``)
        self.pressure_weights: dict[str, object] = {}
        self._pressure_expr = {}
        for i, load in enumerate(case.loading.pressure):
            self.pressures[load.boundary] = fem.Constant(self.mesh, default_scalar_type(0.0))
            if load.fade_below > 0:
                height = ufl.SpatialCoordinate(self.mesh)[1]
                ramp = (height - (load.fade_level - load.fade_below)) / load.fade_below
                self.pressure_weights[load.boundary] = ufl.max_value(ufl.min_value(ramp, 1.0),
                                                                     0.0)  # fmt: skip
            self._pressure_expr[load.boundary] = CompiledExpression(
                f"loading.pressure.{i}.value", load.value, names, ("t", "time")
            )
        self.tractions: dict[str, fem.Constant] = {}
        self._traction_expr = {}
        for i, load in enumerate(case.loading.traction):
            self.tractions[load.boundary] = fem.Constant(
                self.mesh, np.zeros(2, dtype=default_scalar_type)
            )
            self._traction_expr[load.boundary] = tuple(
                CompiledExpression(
                    f"loading.traction.{i}.{c}", getattr(load, c), names, ("t", "time")
                )
                for c in ("x", "y")
            )

    def prescribed_displacement(self, t: float) -> list[np.ndarray]:
        """Total prescribed displacement of each Dirichlet condition at load factor t."""
        time = self.case.loading.physical_time(t)
        return [
            np.broadcast_to(
                d.expression(x=d.coordinates[:, 0], y=d.coordinates[:, 1], t=t, time=time),
                d.dofs.shape,
            )
            for d in self.dirichlet
        ]

    def _component_bc(self, component: int):
        """One DirichletBC on the held dofs of every condition on ``component``."""
        V = self._displacement_view
        held = [(d.parent[d.active], d.dofs[d.active]) for d in self.dirichlet
                if d.component == component]  # fmt: skip
        pairs = np.unique(np.concatenate([np.stack([p, q], 1) for p, q in held]), axis=0)
        dofs = [pairs[:, 0].astype(np.int32), pairs[:, 1].astype(np.int32)]
        return fem.dirichletbc(self.dirichlet_increment[component], dofs, V.sub(component))

    def update_dirichlet_regions(self, t: float) -> bool:
        """Re-evaluate the conditions' regions at the current positions (a step's start, t).

        The DirichletBCs are rebuilt in place if a particle left or entered a region.  Returns
        True (on every rank) if the held dofs changed anywhere.
        """
        changed_components = set()
        time = self.case.loading.physical_time(t)
        positions = self.mesh.geometry.x
        for d in self.dirichlet:
            if d.region is None:
                continue
            where = positions[d.nodes]
            with np.errstate(all="ignore"):
                value = d.region(xc=where[:, 0], yc=where[:, 1], t=t, time=time)
            active = np.broadcast_to(np.asarray(value) >= 0.0, d.dofs.shape).copy()
            if not np.array_equal(active, d.active):
                d.active = active
                changed_components.add(d.component)
        changed = self.comm.allreduce(len(changed_components), op=MPI.MAX) > 0
        if changed:  # collective: a component changed on one rank is rebuilt on all
            for c in (0, 1):
                if self._bc_slot[c] is not None:
                    self.bcs[self._bc_slot[c]] = self._component_bc(c)
        return changed

    def set_load_step(self, t_old: float, t_new: float) -> bool:
        """Set the Dirichlet increments and the pressures for the step t_old -> t_new.

        Returns True if a condition's region changed its held dofs
        (``update_dirichlet_regions``).
        """
        changed = self.update_dirichlet_regions(t_old)
        for g in self.dirichlet_increment:
            g.x.array[:] = 0.0
        for d, new, old in zip(self.dirichlet, self.prescribed_displacement(t_new),
                               self.prescribed_displacement(t_old)):  # fmt: skip
            held = d.active
            self.dirichlet_increment[d.component].x.array[d.dofs[held]] = (new - old)[held]
        time = self.case.loading.physical_time(t_new)
        for boundary, const in self.pressures.items():
            const.value = float(self._pressure_expr[boundary](t=t_new, time=time))
        for boundary, const in self.tractions.items():
            const.value = [float(e(t=t_new, time=time)) for e in self._traction_expr[boundary]]
        if self.flow is not None:
            loading = self.case.loading
            self.flow.time_increment.value = (loading.physical_time(t_new)
                                              - loading.physical_time(t_old))  # fmt: skip
            values = self._drained_values.x.array
            for dofs, coords, expr in self._drained:
                values[dofs] = expr(x=coords[:, 0], y=coords[:, 1], t=t_new, time=time)
        return changed

    def _owned_mean(self, d: DirichletData, values: np.ndarray) -> float:
        owned = d.dofs < self._component_spaces[d.component][0].dofmap.index_map.size_local
        total = self.comm.allreduce(float(np.sum(values[owned])))
        return total / max(self.comm.allreduce(int(np.sum(owned))), 1)

    def imposed_displacement(self, t: float) -> float:
        """Mean prescribed value of the first Dirichlet condition that is not zero at t = 1."""
        if self._loaded_condition is None:
            return 0.0
        d = self.dirichlet[self._loaded_condition]
        return self._owned_mean(d, self.prescribed_displacement(t)[self._loaded_condition])

    # ------------------------------------------------------------------ helpers
    def dof_nodes(self, name: str = "displacement") -> np.ndarray:
        """Geometry node of each dof block of field ``name`` (its plain P1 space)."""
        key = ("dof_nodes", name)
        if key not in self._node_blocks:
            self._node_blocks[key] = self._nodes_of_dofs(self.spaces[name])
        return self._node_blocks[key]

    def _nodes_of_dofs(self, V) -> np.ndarray:
        """Geometry node of each dof block of a P1 space V."""
        out = np.empty(V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts, np.int64)
        out[V.dofmap.list.ravel()] = self.mesh.geometry.dofmaps[0].ravel()
        return out

    def node_blocks(self, name: str = "displacement") -> np.ndarray:
        """Dof block of field ``name`` (its plain P1 space) at each local geometry node."""
        if name not in self._node_blocks:
            V = self.spaces[name]
            blocks = np.empty(self.mesh.geometry.x.shape[0], dtype=np.int64)
            blocks[self.mesh.geometry.dofmaps[0].ravel()] = V.dofmap.list.ravel()
            self._node_blocks[name] = blocks
        return self._node_blocks[name]

    def boundary_dofs(self, boundary: str, component: int) -> np.ndarray:
        """Owned dofs of ``component`` on a named boundary, in the plain displacement space.

        Index the total displacement with them; map them with ``dof_maps["displacement"]``
        to index solution-layout vectors (reactions).
        """
        V = self.spaces["displacement"]
        facets = self.facet_tags.find(self.boundary_ids[boundary])
        dofs = np.asarray(
            fem.locate_dofs_topological(V.sub(component), self.mesh.topology.dim - 1, facets)
        )
        return dofs[dofs < V.dofmap.index_map.size_local * 2]

    def nearest_node_dofs(self, x: float, y: float, field: str = "displacement"):
        """Dofs of ``field`` at the particle whose original position is nearest (x, y).

        Plain-space dofs: (dof_x, dof_y) for the displacement, one dof for a scalar field.

        The nearest owned particle is found on every rank and the global minimum distance
        wins (ties to the lowest rank): exactly one rank returns the dofs, the others None.
        """
        V = self.spaces["displacement"]
        owned = V.dofmap.index_map.size_local
        coords = self.reference_nodes[self.dof_nodes("displacement")][:owned]
        dist = np.hypot(coords[:, 0] - x, coords[:, 1] - y) if owned else np.array([np.inf])
        k = int(np.argmin(dist))
        best = (float(dist[k]), self.comm.rank)
        winner = self.comm.allreduce(best, op=MPI.MIN)
        if winner[1] != self.comm.rank:
            return None
        if field == "displacement":
            return 2 * k, 2 * k + 1
        return int(self.node_blocks(field)[self.dof_nodes("displacement")[k]])

    @property
    def force_scale(self) -> float:
        """E L (plane strain, N/m) or E L R (axisymmetric, N/rad): scales the remesh imbalance."""
        g = self.case.geometry
        scale = self.case.material.reference_modulus * g.characteristic_length
        if self.axisymmetric:
            scale *= max(g.x_range[1], g.characteristic_length)
        return scale

    @property
    def stiffness_scale(self) -> float:
        """Force per displacement used for the Dirichlet rows (same units as the residual)."""
        return self.force_scale / self.case.geometry.characteristic_length

    def num_dofs(self) -> int:
        """Global number of unknowns."""
        return sum(
            V.dofmap.index_map.size_global * V.dofmap.index_map_bs for V in self.spaces.values()
        )

    def owned_solution_size(self) -> int:
        """Number of owned entries of the solution array."""
        im = self.unknown_space.dofmap.index_map
        return im.size_local * self.unknown_space.dofmap.index_map_bs

    def num_nodes(self) -> int:
        """Global number of mesh nodes (particles)."""
        return self.mesh.geometry.index_map().size_global

    def num_global_cells(self) -> int:
        """Global number of cells."""
        return self.mesh.topology.index_map(self.mesh.topology.dim).size_global

    def _update_centroids(self) -> None:
        """DG0 interpolation of x evaluates at the cell midpoints: the centroids."""
        self.cell_centroid.interpolate(lambda x: x[:2])

    @property
    def reference_moduli(self) -> tuple[float, float]:
        """(K, G) of the material's reference state (Pa): scales of the mixed equations."""
        return self.case.material.reference_moduli

    def move_mesh(self, increment: np.ndarray) -> None:
        """Updated Lagrangian: move the nodes by the converged displacement increment.

        ``increment`` is in the plain displacement space's layout (local + ghost dofs).
        """
        blocks = self.node_blocks("displacement")
        self.mesh.geometry.x[:, :2] += increment.reshape(-1, 2)[blocks]
        self._update_centroids()
