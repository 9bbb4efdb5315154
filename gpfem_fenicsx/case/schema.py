"""Typed, frozen description of a simulation case.

Units are SI throughout (m, Pa = N/m^2, s) unless a field says otherwise; in plane strain
forces are per unit thickness (N/m), in axisymmetry per radian (multiply by 2 pi for the whole
ring).  Stress is tension-positive in the solver; geotechnical outputs state their sign.

Every section validates itself (``validate``) and raises :class:`CaseError` naming the dotted
key and the reason.  Sections that later issues fill (contact, remeshing, hydraulics) exist
as empty slots so that case files and ``--set`` keys are stable.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..formulations.catalogue import HYDRO_NAMES, NAMES
from .errors import CaseError

#: Formulations implemented by :mod:`gpfem_fenicsx.formulations`, and those with a
#: pore-pressure unknown (they use ``hydraulics``)
FORMULATION_NAMES, HYDRO_FORMULATIONS = NAMES, HYDRO_NAMES
#: Analysis types.
ANALYSES: tuple[str, ...] = ("plane_strain", "axisymmetric")


def _positive(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise CaseError(key, f"must be > 0, got {value}")


def _non_negative(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise CaseError(key, f"must be >= 0, got {value}")


def _in_range(key: str, value: float, low: float, high: float, unit: str = "") -> None:
    """Low <= value < high, else a one-line error naming the half-open range."""
    if not low <= value < high:
        raise CaseError(key, f"must be in [{low:g}, {high:g}){unit}")


def _count(key: str, value, least: int) -> None:
    """An integer >= least."""
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= least):
        raise CaseError(key, f"must be an integer >= {least}")


def _one_of(key: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise CaseError(key, f"must be one of {', '.join(allowed)}; got {value!r}")


# --------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class Rectangle:
    """Rectangle [x0, x0 + width] x [y0, y0 + height] (m).

    Boundaries: ``left``, ``right``, ``bottom``, ``top``.  In axisymmetry x is the radius
    R >= 0 and y the axial coordinate z: a thick cylinder wall is a rectangle with x0 > 0.

    Attributes:
        width, height: side lengths (m), > 0.
        x0, y0: the lower left corner (m).
        footing_width: > 0 names the top side's part x <= x0 + footing_width ``footing``
            (m; smaller than the width).
    """

    family: ClassVar[str] = "rectangle"
    width: float = 1.0
    height: float = 1.0
    x0: float = 0.0
    y0: float = 0.0
    footing_width: float = 0.0

    @property
    def boundaries(self) -> tuple[str, ...]:
        """Named sides; ``footing`` (the top for x <= x0 + footing_width) when that is > 0."""
        sides = ("left", "right", "bottom", "top")
        return (*sides, "footing") if self.footing_width > 0 else sides

    def validate(self, prefix: str = "geometry") -> None:
        """Check sizes."""
        _positive(f"{prefix}.width", self.width)
        _positive(f"{prefix}.height", self.height)
        for name in ("x0", "y0"):
            if not math.isfinite(getattr(self, name)):
                raise CaseError(f"{prefix}.{name}", "must be finite")
        _non_negative(f"{prefix}.footing_width", self.footing_width)
        if self.footing_width >= self.width:
            raise CaseError(f"{prefix}.footing_width", "must be smaller than the width")

    @property
    def characteristic_length(self) -> float:
        """Length used to scale tolerances (m)."""
        return max(self.width, self.height)

    @property
    def area(self) -> float:
        """Area (m^2)."""
        return self.width * self.height

    @property
    def x_range(self) -> tuple[float, float]:
        """Smallest and largest x (m): the radius range in axisymmetry."""
        return self.x0, self.x0 + self.width


@dataclass(frozen=True)
class Quadrilateral:
    """A convex quadrilateral with corners (x1, y1, ..., x4, y4) counter-clockwise (m).

    Boundaries: ``bottom`` (corner 1 to 2), ``right`` (2 to 3), ``top`` (3 to 4), ``left``
    (4 to 1).  The default is Cook's membrane (48, 44, 16 mm).

    Attributes:
        corners: x1, y1, ..., x4, y4 (m), counter-clockwise, convex.
    """

    family: ClassVar[str] = "quadrilateral"
    boundaries: ClassVar[tuple[str, ...]] = ("bottom", "right", "top", "left")
    corners: tuple[float, ...] = (0.0, 0.0, 0.048, 0.044, 0.048, 0.060, 0.0, 0.044)

    def validate(self, prefix: str = "geometry") -> None:
        """Eight finite numbers, counter-clockwise and convex."""
        c = self.corners
        if len(c) != 8 or not all(math.isfinite(v) for v in c):
            raise CaseError(f"{prefix}.corners", "must be 8 finite numbers x1, y1, ..., x4, y4")
        pts = [(c[2 * i], c[2 * i + 1]) for i in range(4)]
        for i in range(4):
            (ax, ay), (bx, by), (cx, cy) = pts[i], pts[(i + 1) % 4], pts[(i + 2) % 4]
            if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) <= 0:
                raise CaseError(f"{prefix}.corners", "must be counter-clockwise and convex")

    @property
    def points(self) -> list[tuple[float, float]]:
        """The four corners."""
        return [(self.corners[2 * i], self.corners[2 * i + 1]) for i in range(4)]

    @property
    def characteristic_length(self) -> float:
        """Longest side (m)."""
        p = self.points
        return max(math.dist(p[i], p[(i + 1) % 4]) for i in range(4))

    @property
    def x_range(self) -> tuple[float, float]:
        """Smallest and largest x (m)."""
        xs = self.corners[0::2]
        return min(xs), max(xs)

    @property
    def area(self) -> float:
        """Area (m^2), shoelace formula."""
        p = self.points
        return 0.5 * sum(p[i][0] * p[(i + 1) % 4][1] - p[(i + 1) % 4][0] * p[i][1]
                         for i in range(4))  # fmt: skip


@dataclass(frozen=True)
class Annulus:
    """A quarter annulus a0 <= r <= b0, 0 <= theta <= 90 deg, centred at the origin (m).

    Boundaries: ``inner`` (r = a0), ``outer`` (r = b0), ``bottom`` (y = 0) and ``left``
    (x = 0).  Meshed by gmsh: ``mesh.size_near`` within ``mesh.near_radius`` of the inner
    arc, graded to ``mesh.size`` over a further ``near_radius`` (``size_near`` = 0: uniform
    ``size``).

    Attributes:
        inner_radius: a0 (m), > 0.
        outer_radius: b0 (m), > a0.
    """

    family: ClassVar[str] = "annulus"
    boundaries: ClassVar[tuple[str, ...]] = ("inner", "outer", "bottom", "left")
    inner_radius: float = 1.0
    outer_radius: float = 20.0

    def validate(self, prefix: str = "geometry") -> None:
        """0 < a0 < b0."""
        _positive(f"{prefix}.inner_radius", self.inner_radius)
        if not (math.isfinite(self.outer_radius) and self.outer_radius > self.inner_radius):
            reason = f"must be finite and larger than inner_radius = {self.inner_radius}"
            raise CaseError(f"{prefix}.outer_radius", reason)

    @property
    def characteristic_length(self) -> float:
        """Outer radius (m)."""
        return self.outer_radius

    @property
    def area(self) -> float:
        """Area (m^2)."""
        return 0.25 * math.pi * (self.outer_radius**2 - self.inner_radius**2)

    @property
    def x_range(self) -> tuple[float, float]:
        """Smallest and largest x (m)."""
        return 0.0, self.outer_radius


@dataclass(frozen=True)
class Disk:
    """A circular sector 0 <= r <= R, 0 <= phi <= angle about the origin, meshed by gmsh (OCC).

    ``angle`` = 360 is the whole disk, with the one boundary ``arc``; a sector also has its
    straight sides ``start`` (phi = 0, along +x) and ``end`` (phi = angle).  Meshed at
    ``mesh.size``; ``mesh.size_near`` > 0 grades it to that size within ``mesh.near_radius``
    of the arc.

    Attributes:
        radius: R (m), > 0.
        angle: the opening phi (degrees), 0 < angle <= 360.
    """

    family: ClassVar[str] = "disk"
    radius: float = 1.0
    angle: float = 90.0

    @property
    def boundaries(self) -> tuple[str, ...]:
        """``arc``, then ``start`` and ``end`` for a sector."""
        return ("arc",) if self.angle == 360.0 else ("arc", "start", "end")

    def validate(self, prefix: str = "geometry") -> None:
        """R > 0 and 0 < angle <= 360."""
        _positive(f"{prefix}.radius", self.radius)
        if not (math.isfinite(self.angle) and 0.0 < self.angle <= 360.0):
            raise CaseError(f"{prefix}.angle", "must be in (0, 360] degrees")

    @property
    def characteristic_length(self) -> float:
        """Radius (m)."""
        return self.radius

    @property
    def area(self) -> float:
        """Area (m^2)."""
        return 0.5 * math.radians(self.angle) * self.radius**2

    def _outline(self) -> list[tuple[float, float]]:
        """The points that bound the sector: its arc's ends and axis crossings, the centre."""
        phis = {0.0, self.angle} | {d for d in (90.0, 180.0, 270.0) if d < self.angle}
        points = [(self.radius * math.cos(math.radians(p)), self.radius * math.sin(math.radians(p)))
                  for p in sorted(phis)]  # fmt: skip
        return points + ([(0.0, 0.0)] if self.angle < 360.0 else [])

    @property
    def x_range(self) -> tuple[float, float]:
        """Smallest and largest x (m)."""
        xs = [x for x, _ in self._outline()]
        return min(xs), max(xs)

    @property
    def y0(self) -> float:
        """Smallest y (m)."""
        return min(y for _, y in self._outline())


@dataclass(frozen=True)
class Polygon:
    """A polygon with circular holes, meshed by gmsh (OCC) at ``mesh.size``.

    ``mesh.size_near`` > 0 grades the mesh to that size within ``mesh.near_radius`` of the
    holes (of the sides where there is none).

    Attributes:
        vertices: x1, y1, x2, y2, ... (m), counter-clockwise, at least three, a simple polygon.
        sides: a boundary name per side (side k from vertex k to k + 1); empty: ``side0``,
            ``side1``, ...
        holes: x, y, r of each circular hole (m), inside the polygon and apart.
        hole_names: a boundary name per hole; empty: ``hole0``, ``hole1``, ...
    """

    family: ClassVar[str] = "polygon"
    vertices: tuple[float, ...] = (0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0)
    sides: tuple[str, ...] = ()
    holes: tuple[float, ...] = ()
    hole_names: tuple[str, ...] = ()

    @property
    def boundaries(self) -> tuple[str, ...]:
        """The sides' names, then the holes'."""
        n, m = len(self.vertices) // 2, len(self.holes) // 3
        sides = self.sides or tuple(f"side{k}" for k in range(n))
        holes = self.hole_names or tuple(f"hole{k}" for k in range(m))
        return (*sides, *holes)

    def validate(self, prefix: str = "geometry") -> None:
        """Counter-clockwise vertices, one name per side and hole, holes inside."""
        v, h = self.vertices, self.holes
        if len(v) < 6 or len(v) % 2 or not all(math.isfinite(c) for c in v):
            raise CaseError(f"{prefix}.vertices", "must be at least 3 points x1, y1, x2, y2, ...")
        if self.signed_area <= 0:
            raise CaseError(f"{prefix}.vertices", "must be counter-clockwise")
        if self.sides and len(self.sides) != len(v) // 2:
            raise CaseError(f"{prefix}.sides", f"must name each of the {len(v) // 2} sides")
        if len(h) % 3 or not all(math.isfinite(c) for c in h):
            raise CaseError(f"{prefix}.holes", "must be x, y, r triples")
        if self.hole_names and len(self.hole_names) != len(h) // 3:
            raise CaseError(f"{prefix}.hole_names", f"must name each of the {len(h) // 3} holes")
        names = self.boundaries
        if len(set(names)) != len(names):
            raise CaseError(f"{prefix}.sides", "boundary names must differ")
        x0, x1 = self.x_range
        ys = v[1::2]
        for k in range(len(h) // 3):
            x, y, r = h[3 * k : 3 * k + 3]
            if r <= 0 or x - r <= x0 or x + r >= x1 or y - r <= min(ys) or y + r >= max(ys):
                raise CaseError(f"{prefix}.holes", f"hole {k} must have r > 0 and lie inside")

    @property
    def signed_area(self) -> float:
        """Shoelace area of the outline (m^2; positive counter-clockwise)."""
        x, y = self.vertices[0::2], self.vertices[1::2]
        n = len(x)
        return 0.5 * sum(x[k] * y[(k + 1) % n] - x[(k + 1) % n] * y[k] for k in range(n))

    @property
    def area(self) -> float:
        """Area without the holes (m^2)."""
        return self.signed_area - sum(math.pi * r * r for r in self.holes[2::3])

    @property
    def characteristic_length(self) -> float:
        """The larger extent of the outline (m)."""
        x, y = self.vertices[0::2], self.vertices[1::2]
        return max(max(x) - min(x), max(y) - min(y))

    @property
    def x_range(self) -> tuple[float, float]:
        """Smallest and largest x (m)."""
        return min(self.vertices[0::2]), max(self.vertices[0::2])

    @property
    def y0(self) -> float:
        """Smallest y (m)."""
        return min(self.vertices[1::2])


@dataclass(frozen=True)
class MeshFile:
    """A domain of P1 triangles read from a file.

    A gmsh ``.geo`` is meshed by gmsh; a ``.msh`` or any other mesh meshio reads is taken as
    it is.  Its boundaries are the physical curves (by name; tag numbers where the file has no
    names).  The file is read as it is: ``mesh.*`` sizes do not apply.

    Attributes:
        path: the file (absolute, or relative to the working directory).
        boundaries: the boundary names the case uses; each must be in the file.
    """

    family: ClassVar[str] = "file"
    path: str = ""
    boundaries: tuple[str, ...] = ()

    def validate(self, prefix: str = "geometry") -> None:
        """The file exists and is readable (its boundary names are checked when meshing)."""
        from gpfem_fenicsx.geometry.from_file import file_bounds

        if not self.path:
            raise CaseError(f"{prefix}.path", "must name a mesh file")
        file_bounds(self.path)

    def _bounds(self) -> tuple[float, float, float, float, float]:
        from gpfem_fenicsx.geometry.from_file import file_bounds

        return file_bounds(self.path)

    @property
    def characteristic_length(self) -> float:
        """The larger extent of the domain (m)."""
        x0, x1, y0, y1, _ = self._bounds()
        return max(x1 - x0, y1 - y0)

    @property
    def area(self) -> float:
        """Area of the triangles (m^2)."""
        return self._bounds()[4]

    @property
    def x_range(self) -> tuple[float, float]:
        """Smallest and largest x (m)."""
        x0, x1 = self._bounds()[:2]
        return x0, x1

    @property
    def y0(self) -> float:
        """Smallest y (m)."""
        return self._bounds()[2]


GEOMETRIES = {cls.family: cls
              for cls in (Rectangle, Quadrilateral, Annulus, Disk, Polygon, MeshFile)}  # fmt: skip


# --------------------------------------------------------------------------- mesh
@dataclass(frozen=True)
class RefineBox:
    """A box [x0, x1] x [y0, y1] meshed at ``size``, grading to the outer size over ``grading``.

    E.g. the column a penetrometer will cross, so that the soil ahead of the tool is already
    fine when it arrives (the particle manager refines only where the soil has yielded).

    Attributes:
        x0, x1, y0, y1: the box (m), inside the geometry.
        size: element size in the box (m), not above ``mesh.size``.
        grading: distance over which the size grows back to ``mesh.size`` (m; 0: at once).
    """

    x0: float
    x1: float
    y0: float
    y1: float
    size: float
    grading: float = 0.0


@dataclass(frozen=True)
class MeshSpec:
    """Triangulation of the geometry.

    Attributes:
        size: target element size h (m).
        generator: ``structured`` (dolfinx rectangle, exact node rows) or ``gmsh``
            (unstructured frontal-Delaunay).
        diagonal: diagonal pattern of the structured mesh: ``right``, ``left``, ``crossed``.
        divisions: cells per side of the structured mesh (0: from ``size``).
        size_near, near_radius: grading to ``size_near`` within ``near_radius`` of the
            footing edge (or of the top-left corner) (m; 0: uniform ``size``).
        refine_boxes: boxes meshed finer (gmsh only).
    """

    size: float = 0.1
    generator: str = "structured"
    diagonal: str = "right"
    divisions: int = 0
    size_near: float = 0.0
    near_radius: float = 0.0
    refine_boxes: tuple[RefineBox, ...] = ()

    def validate(self, geometry, prefix: str = "mesh") -> None:
        """Check the sizes against the geometry."""
        for i, box in enumerate(self.refine_boxes):
            key = f"{prefix}.refine_boxes.{i}"
            if self.generator != "gmsh" or not hasattr(geometry, "width"):
                raise CaseError(key, "refinement boxes need a rectangle with generator = gmsh")
            _positive(f"{key}.size", box.size)
            _non_negative(f"{key}.grading", box.grading)
            if box.size > self.size:
                raise CaseError(f"{key}.size", "must not exceed mesh.size")
            if not (box.x0 < box.x1 and box.y0 < box.y1):
                raise CaseError(key, "needs x0 < x1 and y0 < y1")
            gx0, gy0, w, h = geometry.x0, geometry.y0, geometry.width, geometry.height
            if box.x1 <= gx0 or box.x0 >= gx0 + w or box.y1 <= gy0 or box.y0 >= gy0 + h:
                raise CaseError(key, "lies outside the geometry")
        _positive(f"{prefix}.size", self.size)
        _one_of(f"{prefix}.generator", self.generator, ("structured", "gmsh"))
        _one_of(f"{prefix}.diagonal", self.diagonal, ("right", "left", "crossed"))
        if not (isinstance(self.divisions, int) and self.divisions >= 0):
            raise CaseError(f"{prefix}.divisions", f"must be an integer >= 0, got {self.divisions}")
        _non_negative(f"{prefix}.size_near", self.size_near)
        _non_negative(f"{prefix}.near_radius", self.near_radius)
        if self.size_near > 0:
            if self.generator != "gmsh":
                raise CaseError(f"{prefix}.size_near", "grading needs generator = gmsh")
            if not (getattr(geometry, "footing_width", 0) > 0 or self.near_radius > 0):
                raise CaseError(f"{prefix}.size_near", "grades towards the footing edge (or the "
                                "top-left corner): set geometry.footing_width or "
                                "mesh.near_radius")  # fmt: skip
            if self.size_near > self.size:
                raise CaseError(f"{prefix}.size_near", "must not exceed mesh.size")
        if self.size > geometry.characteristic_length and not self.divisions:
            raise CaseError(
                f"{prefix}.size",
                f"{self.size} is larger than the geometry ({geometry.characteristic_length})",
            )
        footing = getattr(geometry, "footing_width", 0.0)
        if footing > 0 and self.generator == "structured":
            nx = math.ceil(geometry.width / self.size - 1e-9)
            cells_under = footing * nx / geometry.width
            if abs(cells_under - round(cells_under)) > 1e-6 or round(cells_under) < 1:
                raise CaseError(f"{prefix}.size", "the structured mesh must have a node at the "
                                f"footing edge: width / size = {nx} columns, footing covers "
                                f"{cells_under:.3g}")  # fmt: skip
        cells = geometry.area / min(self.size, self.size_near or self.size) ** 2
        if self.refine_boxes and not self.size_near:
            cells = geometry.area / self.size**2 + sum(
                (b.x1 - b.x0) * (b.y1 - b.y0) / b.size**2 for b in self.refine_boxes
            )
        if self.divisions:
            cells = 2 * self.divisions**2
        if cells > 5e6:
            raise CaseError(f"{prefix}.size", f"{self.size} would give about {cells:.3g} cells")


# --------------------------------------------------------------------------- materials
INTEGRATIONS: tuple[str, ...] = ("explicit", "implex", "implicit")


@dataclass(frozen=True)
class _InitialStress:
    """Uniform initial (effective) stress, compression positive (Pa).

    Attributes:
        sigma_v0: vertical stress (along y / z), >= 0.
        sigma_h0: horizontal stress (x / R and the out-of-plane or hoop direction), >= 0.
        K0: if > 0, sigma_h0 = K0 sigma_v0 (then sigma_h0 must be left at 0).

    The initial elastic strains are the inverse of the elastic law at this stress, so the
    material starts stressed in the undeformed mesh; boundary tractions that balance it are
    the case's business.
    """

    sigma_v0: float = 0.0
    sigma_h0: float = 0.0
    K0: float = 0.0

    def _validate_initial_stress(self, prefix: str) -> None:
        _non_negative(f"{prefix}.sigma_v0", self.sigma_v0)
        _non_negative(f"{prefix}.sigma_h0", self.sigma_h0)
        _non_negative(f"{prefix}.K0", self.K0)
        if self.K0 > 0 and self.sigma_h0 > 0:
            raise CaseError(f"{prefix}.K0", "give sigma_h0 or K0, not both")

    @property
    def horizontal_stress(self) -> float:
        """sigma_h0 (Pa, compression positive), from K0 when given."""
        return self.K0 * self.sigma_v0 if self.K0 > 0 else self.sigma_h0

    @property
    def initial_principal_stress(self) -> tuple[float, float, float]:
        """Initial Kirchhoff stress (11, 22, 33), tension positive (Pa)."""
        h = self.horizontal_stress
        return (-h, -self.sigma_v0, -h)


@dataclass(frozen=True)
class Hencky(_InitialStress):
    """Isotropic Hencky (logarithmic-strain) hyperelasticity.

    tau = K tr(eps) 1 + 2 G dev(eps), eps = 1/2 ln b (Kirchhoff stress, Pa).

    Attributes:
        E: Young's modulus (Pa), > 0.
        nu: Poisson's ratio, in (-1, 0.5).
    """

    model: ClassVar[str] = "hencky"
    E: float = 1.0e4
    nu: float = 0.3

    def validate(self, prefix: str = "material") -> None:
        """Check the elastic constants."""
        _positive(f"{prefix}.E", self.E)
        if not (isinstance(self.nu, (int, float)) and -1.0 < self.nu < 0.5):
            raise CaseError(f"{prefix}.nu", f"must be in (-1, 0.5), got {self.nu}")
        self._validate_initial_stress(prefix)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) (Pa)."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def bulk_modulus(self) -> float:
        """K = E / (3 (1 - 2 nu)) (Pa)."""
        return self.E / (3.0 * (1.0 - 2.0 * self.nu))

    @property
    def reference_modulus(self) -> float:
        """Stiffness used to scale forces and tolerances (Pa): E."""
        return self.E

    @property
    def reference_moduli(self) -> tuple[float, float]:
        """(K, G) (Pa), the scales of the mixed formulations' scalar equations."""
        return self.bulk_modulus, self.shear_modulus


def _validate_integration(m, prefix: str) -> None:
    _one_of(f"{prefix}.integration", m.integration, INTEGRATIONS)
    if not 0 < m.tolerance <= 0.1:
        raise CaseError(f"{prefix}.tolerance", f"must be in (0, 0.1], got {m.tolerance}")
    if not 0 < m.yield_tolerance <= 1e-3:
        raise CaseError(f"{prefix}.yield_tolerance", "must be in (0, 1e-3]")


@dataclass(frozen=True)
class _PerfectlyPlastic(Hencky):
    """Hencky elasticity with a pressure-independent yield surface (total stress).

    Attributes:
        Su: undrained shear strength (Pa), > 0.
        H: linear hardening dSu/dkappa (Pa), kappa the accumulated plastic multiplier; >= 0.
        integration: ``explicit`` (Sloan et al 2001 substepping), ``implex`` (Oliver et al
            2008: the step's stress uses the extrapolated plastic multiplier) or ``implicit``
            (backward-Euler return in principal log strains, Simo 1992; no substeps, exact
            on Tresca's flat sides; ``tolerance`` unused).
        tolerance: relative local error of the substepping (STOL), in (0, 0.1].
        yield_tolerance: |f| / Su accepted after drift correction (FTOL).
    """

    Su: float = 1.0
    H: float = 0.0
    integration: str = "explicit"
    tolerance: float = 1.0e-6
    yield_tolerance: float = 1.0e-9

    def validate(self, prefix: str = "material") -> None:
        """Check the elastic constants, strength and integration settings."""
        super().validate(prefix)
        _positive(f"{prefix}.Su", self.Su)
        _non_negative(f"{prefix}.H", self.H)
        _validate_integration(self, prefix)

    @property
    def rigidity_index(self) -> float:
        """Ir = G / Su."""
        return self.shear_modulus / self.Su


@dataclass(frozen=True)
class VonMises(_PerfectlyPlastic):
    """Von Mises (J2): sqrt(3 J2) = sqrt(3) (Su + H kappa), Hencky elasticity."""

    model: ClassVar[str] = "von_mises"


@dataclass(frozen=True)
class Tresca(_PerfectlyPlastic):
    """Tresca: sqrt(J2) cos(theta) = Su + H kappa, corners rounded beyond ``lode_rounding``.

    Attributes:
        lode_rounding: Lode angle theta_T (degrees, in [20, 29.99]) beyond which the corner
            is replaced by a C1 fit (Sloan & Booker 1986).  The default 28 makes the
            triaxial corners 1.0 % weaker than Tresca (cos 30 / K(30) = 0.990); values above
            about 28.5 make the corner so sharply curved that the explicit integration (and
            Newton, in axisymmetry) degrades: 29.5 took 12.6 iterations a step on the
            triaxial block against 1.15 at 28.
    """

    model: ClassVar[str] = "tresca"
    lode_rounding: float = 28.0

    def validate(self, prefix: str = "material") -> None:
        """Also check the rounding angle."""
        super().validate(prefix)
        if not 20.0 <= self.lode_rounding <= 29.99:
            raise CaseError(f"{prefix}.lode_rounding", "must be in [20, 29.99] degrees")


@dataclass(frozen=True)
class CamClay(_InitialStress):
    """Hyperelastic Modified Cam clay (Houlsby 1985 elasticity; effective stress).

    Elasticity (free energy psi = kappa* w + (G0 + alpha w) |e|^2, w = p0 exp(-eps_v^e/kappa*)):
    p' = w (1 + alpha |e|^2 / kappa*), G = G0 + alpha w.  Yield f = (q/M)^2 + p'(p' - pc),
    pc = pc0 exp(-eps_v^p / (lambda* - kappa*)), associated flow.

    Attributes:
        kappa_star: modified swelling index kappa* > 0: the slope -d ln J / d ln(J p') of an
            elastic unloading, on the Kirchhoff mean effective stress J p' the laws are
            written on; against the Cauchy p' (``material-test``'s ``p``) the slope is
            kappa* / (1 + kappa*).
        lambda_star: modified compression index lambda* > kappa*: the slope -d ln J / d ln(J p')
            of the normal compression line (lambda* / (1 + lambda*) against the Cauchy p').
        alpha: pressure-shear coupling (dimensionless), >= 0.
        G0: constant part of the shear modulus (Pa), >= 0.
        p0: reference pressure of the elastic law (Pa), > 0.
        M: critical-state stress ratio q/p' in triaxial compression, > 0.
        lode: ``constant`` M, or ``sheng`` (M(theta) of Sheng, Sloan & Yu 2000: Mohr-Coulomb
            ratio between compression and extension).
        pc0: initial preconsolidation pressure (Pa); 0 means pc0 = OCR p_y, with p_y the
            isotropic preconsolidation of the yield surface through the initial stress
            (p_y = p'_0 + q_0^2 / (M^2 p'_0)).  When pc0 > 0 it is used and OCR is ignored.
        OCR: overconsolidation ratio pc0 / p_y used when pc0 = 0, >= 1.
        integration, tolerance, yield_tolerance: as for Tresca (FTOL scaled by pc^2).
    """

    model: ClassVar[str] = "cam_clay"
    kappa_star: float = 0.016
    lambda_star: float = 0.1
    alpha: float = 0.0
    G0: float = 1.0e6
    p0: float = 1.0e5
    M: float = 1.0
    lode: str = "constant"
    pc0: float = 0.0
    OCR: float = 1.0
    integration: str = "explicit"
    tolerance: float = 1.0e-6
    yield_tolerance: float = 1.0e-9

    def validate(self, prefix: str = "material") -> None:
        """Check the parameters and that the initial state is inside the yield surface."""
        _positive(f"{prefix}.kappa_star", self.kappa_star)
        _positive(f"{prefix}.lambda_star", self.lambda_star)
        if self.lambda_star <= self.kappa_star:
            raise CaseError(
                f"{prefix}.lambda_star",
                f"must exceed kappa_star ({self.kappa_star}), got {self.lambda_star}",
            )
        _non_negative(f"{prefix}.alpha", self.alpha)
        _non_negative(f"{prefix}.G0", self.G0)
        _positive(f"{prefix}.p0", self.p0)
        _positive(f"{prefix}.M", self.M)
        _one_of(f"{prefix}.lode", self.lode, ("constant", "sheng"))
        _non_negative(f"{prefix}.pc0", self.pc0)
        if not (math.isfinite(self.OCR) and self.OCR >= 1.0):
            raise CaseError(f"{prefix}.OCR", f"must be >= 1, got {self.OCR}")
        if self.G0 == 0 and math.sqrt(1.5 * self.alpha * self.kappa_star) <= self.M:
            raise CaseError(
                f"{prefix}.G0",
                "must be > 0: with G0 = 0 the largest elastic stress ratio "
                f"sqrt(1.5 alpha kappa*) = {math.sqrt(1.5 * self.alpha * self.kappa_star):.3g}"
                f" does not reach M = {self.M}",
            )
        _validate_integration(self, prefix)
        self._validate_initial_stress(prefix)
        if self.mean_initial_stress <= 0:
            raise CaseError(f"{prefix}.sigma_v0", "Cam clay needs a compressive initial stress")
        if self.preconsolidation_pressure < self.yield_pressure * (1 - 1e-12):
            raise CaseError(
                f"{prefix}.pc0",
                f"{self.pc0} puts the initial stress outside the yield surface "
                f"(needs >= {self.yield_pressure:.6g})",
            )

    @property
    def mean_initial_stress(self) -> float:
        """p'_0 (Pa, compression positive)."""
        return (self.sigma_v0 + 2.0 * self.horizontal_stress) / 3.0

    @property
    def initial_lode_ratio(self) -> float:
        """M(theta_0) / M at the initial stress (1 for constant M or an isotropic state)."""
        if self.lode == "constant" or self.sigma_v0 == self.horizontal_stress:
            return 1.0
        if self.sigma_v0 > self.horizontal_stress:  # triaxial compression, theta = +30 deg
            return 1.0
        sin_phi = 3.0 * self.M / (6.0 + self.M)
        return (3.0 - sin_phi) / (3.0 + sin_phi)

    @property
    def yield_pressure(self) -> float:
        """p_y = p'_0 + q_0^2 / (M(theta_0)^2 p'_0): the surface through the initial stress."""
        p = self.mean_initial_stress
        q = abs(self.sigma_v0 - self.horizontal_stress)
        m = self.M * self.initial_lode_ratio
        return p + q * q / (m * m * p) if p > 0 else 0.0

    @property
    def preconsolidation_pressure(self) -> float:
        """pc0 if given, else OCR p_y (Pa)."""
        return self.pc0 if self.pc0 > 0 else self.OCR * self.yield_pressure

    @property
    def reference_moduli(self) -> tuple[float, float]:
        """(K, G) of the initial elastic state (Pa): K = p'_0 / kappa*, G = G0 + alpha p'_0."""
        p = max(self.mean_initial_stress, self.p0)
        return p / self.kappa_star, self.G0 + self.alpha * p

    @property
    def reference_modulus(self) -> float:
        """Young's modulus of the initial elastic state (Pa), for force and tolerance scales."""
        K, G = self.reference_moduli
        return 9.0 * K * G / (3.0 * K + G)


MATERIALS = {cls.model: cls for cls in (Hencky, VonMises, Tresca, CamClay)}


# --------------------------------------------------------------------------- loading
@dataclass(frozen=True)
class Dirichlet:
    """Prescribed displacement of one component on a named boundary.

    ``value`` is an expression of the original coordinates ``x``, ``y`` (m), the load
    factor ``t`` in [0, 1], the physical time ``time`` (s, ``loading.schedule``), the case
    parameters and the geometry fields; the functions
    sqrt, exp, log, sin, cos, tan, arctan2, abs, minimum, maximum and the constant pi are
    available.  The total displacement of a node is value(x, y, t).

    ``region`` (optional) is a level set: the condition holds only at the boundary's
    particles whose current position (``xc``, ``yc``, m) gives region >= 0, re-evaluated at
    the start of every step with ``t`` and ``time`` of the step's start.  A particle that
    leaves the region is released (a smooth prescribed footing holds only the particles under
    it: ``"0.5 * footing_width - abs(xc)"``); one that enters it is held from then on, with
    the increments of ``value``.

    Attributes:
        boundary: a boundary name of the geometry.
        component: 0 (x, or the radius R) or 1 (y, or the axis z).
        value: the total displacement (m), an expression as above.
        region: the level set (an expression of ``xc``, ``yc``, ``t``, ``time``); empty: the
            whole boundary.
    """

    boundary: str
    component: int
    value: str = "0"
    region: str = ""


@dataclass(frozen=True)
class Pressure:
    """Uniform follower pressure (Pa, positive pushes into the body) on a named boundary.

    ``value`` is an expression of ``t``, ``time`` and the case parameters.  ``fade_below`` >
    0 (m) limits a surcharge to the free surface: the pressure fades linearly to zero over
    ``fade_below`` beneath the boundary's original height ``fade_level`` (m), so that surface
    particles a tool drags down (a CPT cone's face and shaft) do not carry it.

    Attributes:
        boundary: a boundary name of the geometry.
        value: the pressure (Pa), an expression of ``t``, ``time`` and the parameters.
        fade_level: the boundary's original height the fading starts at (m).
        fade_below: the depth over which it fades to zero (m; 0: no fading).
    """

    boundary: str
    value: str
    fade_level: float = 0.0
    fade_below: float = 0.0


@dataclass(frozen=True)
class Traction:
    """Uniform traction of fixed direction (Pa) on a named boundary, per unit current area.

    ``x`` and ``y`` are expressions of ``t`` and the case parameters.

    Attributes:
        boundary: a boundary name of the geometry.
        x, y: the traction's components (Pa).
    """

    boundary: str
    x: str = "0"
    y: str = "0"


@dataclass(frozen=True)
class TimeSegment:
    """Part of the physical time schedule: ``steps`` equal steps over ``duration`` seconds.

    Attributes:
        steps: load steps in the segment, >= 1.
        duration: its physical time (s), > 0.
    """

    steps: int = 1
    duration: float = 1.0


@dataclass(frozen=True)
class Loading:
    """Load stepping over the load factor t in [0, 1].

    Attributes:
        steps: number of equal load increments a run starts with (ignored when ``schedule``
            is given: then it is the sum of the segments' steps).
        max_cuts: the solver gives up (exit 3) after this many consecutive halvings.
        growth: factor by which a cut step grows again after two converged steps.
        dirichlet: prescribed displacements.
        pressure: follower pressures.
        traction: tractions of fixed direction.
        schedule: physical time (s) of the hydro-mechanical forms: segments of equal steps,
            e.g. one short undrained loading step then the consolidation.  The load factor
            runs uniformly over all steps; physical time is piecewise linear in it.  Empty:
            physical time = t (one second for the whole run).
        max_plastic_increment: bound on a step's plastic strain increment (the plastic
            measure's 99th percentile over the Gauss points); a step above it makes the
            result depend on the step size, which ``summary.json`` (``warnings``) and the log
            report (0: no check).  The case declares it from a step-size study.
    """

    steps: int = 10
    max_cuts: int = 8
    growth: float = 2.0
    max_plastic_increment: float = 0.0
    dirichlet: tuple[Dirichlet, ...] = ()
    pressure: tuple[Pressure, ...] = ()
    traction: tuple[Traction, ...] = ()
    schedule: tuple[TimeSegment, ...] = ()

    @property
    def total_steps(self) -> int:
        """Steps of the run: the schedule's, or ``steps``."""
        return sum(seg.steps for seg in self.schedule) if self.schedule else self.steps

    def physical_time(self, t: float) -> float:
        """Physical time (s) at load factor t (piecewise linear through the schedule)."""
        if not self.schedule:
            return t
        n = self.total_steps
        knots_t, knots_time = [0.0], [0.0]
        for seg in self.schedule:
            knots_t.append(knots_t[-1] + seg.steps / n)
            knots_time.append(knots_time[-1] + seg.duration)
        knots_t[-1] = 1.0
        for k in range(1, len(knots_t)):
            if t <= knots_t[k] or k == len(knots_t) - 1:
                a, b = knots_t[k - 1], knots_t[k]
                w = (t - a) / (b - a)
                return knots_time[k - 1] + w * (knots_time[k] - knots_time[k - 1])
        return knots_time[-1]

    def validate(self, boundaries: tuple[str, ...], prefix: str = "loading") -> None:
        """Check counts and boundary names."""
        if not (isinstance(self.steps, int) and self.steps > 0):
            raise CaseError(f"{prefix}.steps", f"must be a positive integer, got {self.steps}")
        if not (isinstance(self.max_cuts, int) and self.max_cuts >= 0):
            raise CaseError(f"{prefix}.max_cuts", f"must be an integer >= 0, got {self.max_cuts}")
        if not self.growth >= 1.0:
            raise CaseError(f"{prefix}.growth", f"must be >= 1, got {self.growth}")
        _non_negative(f"{prefix}.max_plastic_increment", self.max_plastic_increment)
        for i, seg in enumerate(self.schedule):
            if not (isinstance(seg.steps, int) and seg.steps > 0):
                raise CaseError(f"{prefix}.schedule.{i}.steps",
                                f"must be a positive integer, got {seg.steps}")  # fmt: skip
            _positive(f"{prefix}.schedule.{i}.duration", seg.duration)
        for i, bc in enumerate(self.dirichlet):
            _one_of(f"{prefix}.dirichlet.{i}.boundary", bc.boundary, boundaries)
            if bc.component not in (0, 1):
                raise CaseError(f"{prefix}.dirichlet.{i}.component", "must be 0 or 1")
        for i, load in enumerate(self.pressure):
            _one_of(f"{prefix}.pressure.{i}.boundary", load.boundary, boundaries)
        for i, load in enumerate(self.traction):
            _one_of(f"{prefix}.traction.{i}.boundary", load.boundary, boundaries)


# --------------------------------------------------------------------------- solver
@dataclass(frozen=True)
class SolverSpec:
    """Newton (PETSc SNES) settings for each load step.

    Attributes:
        rtol: reduction of each field block's residual norm relative to its first residual
            of the step (after at least one Newton update).
        atol: each field block's residual norm relative to that block's force (or flux)
            scale at the current iterate, the norm of the magnitudes of all cell, facet and
            nodal terms assembled into its rows (``solver.convergence``): scale-free, so one
            value suits every unit system, domain size and formulation.  A block is also
            converged at its round-off floor, and a step is accepted without a Newton
            update only at that floor.
        max_iterations: Newton iterations before a step counts as failed.
        line_search: SNES line search, ``basic`` (full Newton step) or ``bt``.
        linear_solver: ``mumps`` or ``superlu_dist`` (direct LU), or ``gamg`` (GMRES with
            smoothed-aggregation algebraic multigrid and the rigid-body modes as its near
            null space; relative tolerance ``linear_rtol``), for large displacement-only
            (``u``) runs: the mixed forms' saddle-point systems need the direct solvers.
        linear_rtol: relative tolerance of the ``gamg`` Krylov solve.
        monitor: print every Newton iterate's residual norm (PETSc ``snes_monitor``), to
            see why a step stalls.
        inversion_guard: 0 (off) or the fraction of its area below which no cell may be
            taken by one Newton update: each search direction is shortened to the largest
            fraction of it that keeps every cell above ``inversion_guard`` times its current
            area (``Epoch.inversion_limit``), before the line search.
    """

    rtol: float = 1.0e-9
    atol: float = 1.0e-10
    max_iterations: int = 25
    line_search: str = "basic"
    linear_solver: str = "mumps"
    linear_rtol: float = 1.0e-8
    monitor: bool = False
    inversion_guard: float = 0.0

    def validate(self, prefix: str = "solver") -> None:
        """Check tolerances and names."""
        _positive(f"{prefix}.rtol", self.rtol)
        _non_negative(f"{prefix}.atol", self.atol)
        if not (isinstance(self.max_iterations, int) and self.max_iterations > 0):
            raise CaseError(f"{prefix}.max_iterations", "must be a positive integer")
        _one_of(f"{prefix}.line_search", self.line_search, ("basic", "bt", "l2", "cp"))
        _one_of(f"{prefix}.linear_solver", self.linear_solver, ("mumps", "superlu_dist", "gamg"))
        if not 0.0 < self.linear_rtol < 1.0:
            raise CaseError(f"{prefix}.linear_rtol", f"must be in (0, 1), got {self.linear_rtol}")
        if not 0.0 <= self.inversion_guard < 1.0:
            raise CaseError(f"{prefix}.inversion_guard",
                            f"must be in [0, 1), got {self.inversion_guard}")  # fmt: skip


# --------------------------------------------------------------------------- output
@dataclass(frozen=True)
class PointProbe:
    """The particle (mesh node) nearest to (x, y) at the start.

    Its total displacement is written to history.csv as ``u_<name>_x`` / ``u_<name>_y``, and
    with a pore-pressure formulation its pore pressure as ``pw_<name>`` (Pa).

    Attributes:
        name: the history columns' suffix.
        x, y: the point (m), original coordinates.
    """

    name: str
    x: float
    y: float


@dataclass(frozen=True)
class ToolProbe:
    """A point attached to a rigid body: the soil particle nearest to it now.

    ``x``, ``y`` are in the body's original coordinates (they move with it).  history.csv
    gets ``pw_<name>`` (the pore pressure there, Pa; pore-pressure formulations) and
    ``sn_<name>``, the contact normal stress of that particle on the body (Pa, compression
    positive; 0 if it does not touch).  CPT u1 / u2 / u3 filters.  ``radius`` > 0 averages
    over the soil particles touching the body within that distance of the point instead (a
    filter's area: the nearest particle changes as particles stream past a shoulder).

    Attributes:
        name: the history columns' suffix.
        body: the rigid body's name.
        x, y: the point in the body's original coordinates (m).
        radius: the averaging distance (m; 0: the nearest particle).
    """

    name: str
    body: str
    x: float
    y: float
    radius: float = 0.0


@dataclass(frozen=True)
class OutputSpec:
    """What is written to the output directory.

    Attributes:
        fields_every: write ParaView fields every N converged steps (0: only the last).
        reactions: boundaries whose reaction force is written to history.csv.
        radial_reactions: boundaries whose radial reaction about the origin, the sum over
            their particles of f . x / |x| at the current positions x, is written to
            history.csv as ``reaction_<name>_radial`` (a cavity's or pile's pressure
            resultant, free of what a symmetry support adds at the boundary's ends).
        probes: boundaries whose mean displacement is written to history.csv.
        point_probes: particles whose displacement is written to history.csv.
        columns: extra history.csv columns, name -> expression of the row's other columns
            (``load_factor``, ``reaction_footing_y``, ...) and the case parameters.
        plots: write PNG plots of the history at the end.
        stop_min_angle: end the run (status ``distorted``, exit 0) once the smallest angle of
            any cell falls below this many degrees; 0 never stops.  history.csv has
            ``min_angle`` every step.
        checkpoint_every: write ``checkpoint.h5`` (the particles with their state and the
            driver's counters) every N converged steps and where the run stops (never of a
            distorted mesh); 0: never.
            ``gpfem resume DIR`` goes on from it.
    """

    fields_every: int = 1
    reactions: tuple[str, ...] = ()
    radial_reactions: tuple[str, ...] = ()
    probes: tuple[str, ...] = ()
    point_probes: tuple[PointProbe, ...] = ()
    tool_probes: tuple[ToolProbe, ...] = ()
    columns: dict[str, str] = field(default_factory=dict)
    plots: bool = True
    stop_min_angle: float = 0.0
    checkpoint_every: int = 0

    def validate(self, boundaries: tuple[str, ...], prefix: str = "output") -> None:
        """Check names and counts."""
        if not (isinstance(self.fields_every, int) and self.fields_every >= 0):
            raise CaseError(f"{prefix}.fields_every", "must be an integer >= 0")
        if not (isinstance(self.checkpoint_every, int) and self.checkpoint_every >= 0):
            raise CaseError(f"{prefix}.checkpoint_every", "must be an integer >= 0")
        for i, name in enumerate(self.reactions):
            _one_of(f"{prefix}.reactions.{i}", name, boundaries)
        for i, name in enumerate(self.radial_reactions):
            _one_of(f"{prefix}.radial_reactions.{i}", name, boundaries)
        for i, name in enumerate(self.probes):
            _one_of(f"{prefix}.probes.{i}", name, boundaries)
        if not 0.0 <= self.stop_min_angle < 60.0:
            raise CaseError(f"{prefix}.stop_min_angle", "must be in [0, 60) degrees")
        for name in self.columns:
            if not name.isidentifier():
                raise CaseError(f"{prefix}.columns.{name}", "must be an identifier")
        for i, probe in enumerate(self.tool_probes):
            if not probe.name.isidentifier():
                raise CaseError(f"{prefix}.tool_probes.{i}.name", "must be an identifier")
            _non_negative(f"{prefix}.tool_probes.{i}.radius", probe.radius)
        for i, probe in enumerate(self.point_probes):
            if not probe.name.isidentifier():
                raise CaseError(f"{prefix}.point_probes.{i}.name", "must be an identifier")
            if not (math.isfinite(probe.x) and math.isfinite(probe.y)):
                raise CaseError(f"{prefix}.point_probes.{i}", "x and y must be finite")


# --------------------------------------------------------------------------- contact
FRICTION_LAWS: tuple[str, ...] = ("frictionless", "coulomb", "adhesion")


@dataclass(frozen=True)
class RigidBodySpec:
    """A rigid body: a union of convex polygons moved by a prescribed translation.

    Attributes:
        name: used in history.csv (``reaction_<name>_x``, ``_y``: force on the body, N/m in
            plane strain, N/rad in axisymmetry).
        parts: each part a flat list x1, y1, x2, y2, ... of a convex polygon, counter-clockwise,
            in the original coordinates (m).
        displacement_x, displacement_y: the body's rigid translation (m), expressions of t
            and the case parameters.
        friction: ``frictionless``; ``coulomb`` (|t| <= tan(friction_angle) sigma'_n, on the
            effective normal stress sigma_n - pw with a pore-pressure formulation, on the
            total one otherwise); ``adhesion`` (|t| <= adhesion_factor Su, the seed's sampler
            roughness).
        friction_angle: interface friction angle delta (degrees), in [0, 90).
        adhesion_factor: alpha in [0, 1] (times the material's Su).
        tangential_penalty: eps_T / eps_N, in (0, 1] (0.01-0.1 avoid stick/slip flip-flops).
        zones: heights (m, in the body's original coordinates, increasing) that split the
            body's reaction into zones, e.g. a CPT cone's tip, friction sleeve and shaft.
        zone_names: one identifier per zone (len(zones) + 1): history.csv gets
            ``reaction_<name>_<zone>_x|y`` besides the total.
        smoothing: length delta (m) over which the contact outline is smoothed.  0: each
            particle's depth within a step is taken from its entry face (the normal jumps
            from face to face); > 0: from the tangent plane, at its step-start position, of
            the log-sum-exp of the face distances, whose normal turns continuously round
            every corner.  The corners are cut by up to delta log(faces), so a particle a few
            delta from a corner leaves the contact: keep delta well below the spacing.
    """

    name: str
    parts: tuple[tuple[float, ...], ...]
    displacement_x: str = "0"
    displacement_y: str = "0"
    friction: str = "frictionless"
    friction_angle: float = 0.0
    adhesion_factor: float = 0.0
    tangential_penalty: float = 0.05
    zones: tuple[float, ...] = ()
    zone_names: tuple[str, ...] = ()
    smoothing: float = 0.0


@dataclass(frozen=True)
class ContactSpec:
    """Rigid bodies in penalty contact with the soil boundary.

    Attributes:
        bodies: the rigid bodies; none means no contact terms are built at all.
        penalty: dimensionless normal penalty: eps_N = penalty E_ref / h_k at each soil
            boundary node, h_k its tributary boundary length (E_ref the material's reference
            modulus).  The load error is O(1 / penalty).
        active_set: ``newton`` (the contact set is re-detected at every Newton iterate) or
            ``fixed`` (held fixed during a solve, then corrected and re-solved until it stops
            changing: a node can neither chatter in and out nor take tension at the end) or
            ``growing`` (as fixed, but a node that penetrates at any iterate joins the set at
            once, so a free node cannot sink deep into a thin tool during a solve; releases
            still wait for the end of the solve).
    """

    bodies: tuple[RigidBodySpec, ...] = ()
    penalty: float = 100.0
    active_set: str = "newton"

    def validate(self, prefix: str = "contact") -> None:
        """Names, convex counter-clockwise parts, known friction laws, penalty > 0."""
        from gpfem_fenicsx.contact.rigid_body import ConvexPart

        _positive(f"{prefix}.penalty", self.penalty)
        _one_of(f"{prefix}.active_set", self.active_set, ("newton", "fixed", "growing"))
        names = set()
        for i, body in enumerate(self.bodies):
            key = f"{prefix}.bodies.{i}"
            if not body.name.isidentifier() or body.name in names:
                raise CaseError(f"{key}.name", "must be a unique identifier")
            names.add(body.name)
            if not body.parts:
                raise CaseError(f"{key}.parts", "needs at least one convex part")
            for j, part in enumerate(body.parts):
                if len(part) < 6 or len(part) % 2:
                    raise CaseError(f"{key}.parts.{j}", "needs x, y pairs of >= 3 vertices")
                try:
                    ConvexPart(np.reshape(np.asarray(part, dtype=float), (-1, 2)))
                except ValueError as err:
                    raise CaseError(f"{key}.parts.{j}", str(err)) from None
            _one_of(f"{key}.friction", body.friction, FRICTION_LAWS)
            if not 0.0 <= body.friction_angle < 90.0:
                raise CaseError(f"{key}.friction_angle", "must be in [0, 90) degrees")
            if not 0.0 <= body.adhesion_factor <= 1.0:
                raise CaseError(f"{key}.adhesion_factor", "must be in [0, 1]")
            if not 0.0 < body.tangential_penalty <= 1.0:
                raise CaseError(f"{key}.tangential_penalty", "must be in (0, 1]")
            if not 0.0 <= body.smoothing < np.inf:
                raise CaseError(f"{key}.smoothing", "must be a length >= 0 (m)")
            if list(body.zones) != sorted(body.zones):
                raise CaseError(f"{key}.zones", "must be increasing heights")
            if body.zones and len(body.zone_names) != len(body.zones) + 1:
                raise CaseError(f"{key}.zone_names", "needs one name per zone (zones + 1)")
            if any(not z.isidentifier() for z in body.zone_names):
                raise CaseError(f"{key}.zone_names", "must be identifiers")


MAPPINGS: tuple[str, ...] = ("centroid", "least-squares")


@dataclass(frozen=True)
class RemeshingSpec:
    """PFEM remeshing of the particle cloud (``particles``).

    The mesh is rebuilt from the particles (constrained Delaunay inside the current boundary)
    after a converged step when a trigger fires; nodes are inserted where the soil yields and
    removed where they crowd or the soil is elastic; Gauss-point history is mapped.

    Attributes:
        enabled: remesh at all (off: gmsh is never called after set-up).
        every: remesh every N converged steps (0: no schedule).
        min_angle: remesh when the smallest cell angle falls below this (degrees; 0: off).
        min_quality: remesh when the smallest shape quality 4 sqrt(3) A / sum(l^2) (the P1
            Jacobian ratio: 1 equilateral, 0 flat) falls below this (0: off).
        mapping: Gauss-point history transfer, ``centroid`` or ``least-squares``.
        min_size: smallest cell size the refinement makes (m; 0: no insertion).
        refine_threshold: increment of the accumulated plastic strain over the nominal
            remeshing interval (``every`` nominal steps; one if ``every`` is 0) above which a
            cell is refined (dimensionless); a remesh that comes sooner scales the increment
            since the last one to that interval.
        remove_fraction: particles closer than this fraction of their target size to another
            are removed (the target is min_size where the soil yields, the initial mesh size
            elsewhere).
        boundary_clearance: interior particles closer to a boundary edge than this fraction
            of its length are removed (no slivers against the contour).
        boundary_angle: crowded boundary particles where the contour turns by less than this
            (degrees) are merged.
        max_nodes: upper bound on the particle count (0: 4 times the initial count).
        refine_contact: particles touching a rigid body take the target size
            ``contact_size`` (boundary edges there longer than twice it are split).
        contact_size: that target size (m); 0 means ``min_size``.
        wrap_bodies: a long boundary edge whose chord crosses a rigid body is split too,
            its new particles projected onto the body's surface (the soil wraps a tool such
            as a cone instead of bridging across it); off: such an edge is not split, so it
            stretches with the soil it joins (beside a footing, one edge from the particle at
            the corner to the heave, with the soil hanging from that particle).
            With it, a boundary edge that a tool's corner protrudes through (a cutting shoe
            narrower than the particle spacing, passing between two particles) gets
            particles on the tool's outline on the soil side, and interior particles inside
            a body are removed whatever their depth.
        wrap_tolerance: the protrusion of a tool's corner through a boundary chord, as a
            fraction of the chord's target size, above which the chord is wrapped round it
            (smaller overlaps are left to the penalty and the next refinement).
        sliver_angle: the obtuse vertex of a cell flatter than this (degrees) is removed (an
            interior particle) or merged (a boundary particle between edges of one tag).
        local: re-triangulate only the cells a remesh changes or finds poorly shaped, with one
            layer of neighbours; the other cells keep their history untouched (false: the
            whole cloud is re-triangulated and every cell mapped).
        quality_angle: cells with a smaller angle (degrees) are rebuilt by every remesh.
        fan_splits: a cell whose one change is a boundary side split at points on its chord
            (none of its particles touching a body) is fanned from its opposite vertex, and
            its children keep its history: the transfer is exact there, where
            re-triangulating and mapping lose accuracy in steep stress gradients (a cavity's
            bore).  Only with ``local``; a fan whose children would fall below
            ``quality_angle`` is re-triangulated instead.
        relaxation_steps: the out-of-balance force the transfer leaves is released over the
            load interval of this many nominal steps, in proportion to the load applied
            (1: over one nominal step).
    """

    enabled: bool = False
    every: int = 0
    min_angle: float = 0.0
    min_quality: float = 0.0
    mapping: str = "centroid"
    min_size: float = 0.0
    refine_threshold: float = 1e-3
    remove_fraction: float = 0.5
    boundary_clearance: float = 0.3
    boundary_angle: float = 3.0
    max_nodes: int = 0
    refine_contact: bool = True
    contact_size: float = 0.0
    wrap_bodies: bool = True
    wrap_tolerance: float = 0.3
    sliver_angle: float = 10.0
    local: bool = True
    quality_angle: float = 20.0
    fan_splits: bool = False
    relaxation_steps: int = 4

    def validate(self, prefix: str = "remeshing") -> None:
        """Check the triggers and thresholds."""
        if not isinstance(self.enabled, bool):
            raise CaseError(f"{prefix}.enabled", "must be true or false")
        _count(f"{prefix}.every", self.every, 0)
        _count(f"{prefix}.max_nodes", self.max_nodes, 0)
        _count(f"{prefix}.relaxation_steps", self.relaxation_steps, 1)
        for name, high, unit in (("min_angle", 60, " degrees"), ("min_quality", 1, ""),
                                 ("remove_fraction", 1, ""), ("boundary_clearance", 1, ""),
                                 ("boundary_angle", 90, " degrees"),
                                 ("wrap_tolerance", 1, ""),
                                 ("sliver_angle", 60, " degrees"),
                                 ("quality_angle", 60, " degrees")):  # fmt: skip
            _in_range(f"{prefix}.{name}", getattr(self, name), 0, high, unit)
        if self.enabled and not (self.every or self.min_angle or self.min_quality):
            raise CaseError(f"{prefix}", "enabled needs a trigger: every, min_angle or min_quality")
        _one_of(f"{prefix}.mapping", self.mapping, MAPPINGS)
        _non_negative(f"{prefix}.min_size", self.min_size)
        _non_negative(f"{prefix}.contact_size", self.contact_size)
        _non_negative(f"{prefix}.refine_threshold", self.refine_threshold)


@dataclass(frozen=True)
class DrainedBoundary:
    """A boundary with prescribed pore pressure (free drainage); the others are impermeable.

    Attributes:
        boundary: boundary name of the geometry.
        value: total pore pressure there (Pa), an expression of x, y (original position),
            the load factor t and the physical time ``time``.
    """

    boundary: str
    value: str = "0"


@dataclass(frozen=True)
class HydraulicsSpec:
    """Pore water of the hydro-mechanical formulations (``u-pw``, ``u-J-pw``, ``u-p'-pw``).

    Sign convention (everywhere in the code and the output): stresses are tension positive,
    the pore pressure pw is the water pressure, positive in compression, and the total stress
    is sigma = sigma' - pw 1 (Terzaghi).  Grains are incompressible; water has bulk modulus
    K_w; Darcy's law for the flux relative to the solid w = -(k / gamma_w)(grad pw + gamma_w
    e_y) (the gravity term only when ``gravity`` is on, e_y pointing up).

    Attributes:
        permeability: hydraulic conductivity k (m/s), > 0 unless ``intrinsic_permeability``
            is given.
        intrinsic_permeability: kappa (m^2); when > 0, k / gamma_w = kappa / viscosity.
        viscosity: dynamic viscosity of water mu (Pa s), > 0.
        water_bulk_modulus: K_w (Pa), > 0.
        water_unit_weight: gamma_w (N/m^3), > 0.
        porosity: initial porosity n_0 in (0, 1); the storage term is n / K_w with the
            current porosity n = 1 - (1 - n_0) / J.
        gravity: the hydrostatic gradient in Darcy's law and the mixture's weight as a body
            force (its unit weight follows the porosity; the grains' weight is conserved).
        saturated_unit_weight: initial gamma_sat (N/m^3) of the body force when ``gravity``
            is on, > n_0 gamma_w.
        initial_pore_pressure: pw at t = 0 (Pa), an expression of x and y.
        drained: boundaries with prescribed pore pressure.
        fpl: factor of the Fluid Pressure Laplacian stabilisation (0 off, 1 the G-PFEM
            coefficient tau = max(0, h^2 / (6 M_c) - k dt / (2 gamma_w)), >= 0).
    """

    permeability: float = 0.0
    intrinsic_permeability: float = 0.0
    viscosity: float = 1.0e-3
    water_bulk_modulus: float = 2.2e9
    water_unit_weight: float = 9.81e3
    porosity: float = 0.5
    gravity: bool = False
    saturated_unit_weight: float = 2.0e4
    initial_pore_pressure: str = "0"
    drained: tuple[DrainedBoundary, ...] = ()
    fpl: float = 1.0

    @property
    def mobility(self) -> float:
        """Mobility k / gamma_w (m^2 / (Pa s)), the factor of grad pw in Darcy's law."""
        if self.intrinsic_permeability > 0:
            return self.intrinsic_permeability / self.viscosity
        return self.permeability / self.water_unit_weight

    def validate(self, boundaries: tuple[str, ...], used: bool,
                 prefix: str = "hydraulics") -> None:  # fmt: skip
        """Check the values; ``used`` is False for a total-stress formulation."""
        if not used:
            if self != HydraulicsSpec():
                raise CaseError(prefix, "only the hydro-mechanical formulations "
                                f"({', '.join(HYDRO_FORMULATIONS)}) use it")  # fmt: skip
            return
        _non_negative(f"{prefix}.permeability", self.permeability)
        _non_negative(f"{prefix}.intrinsic_permeability", self.intrinsic_permeability)
        if self.permeability <= 0 and self.intrinsic_permeability <= 0:
            raise CaseError(f"{prefix}.permeability",
                            "must be > 0 (or give intrinsic_permeability)")  # fmt: skip
        _positive(f"{prefix}.viscosity", self.viscosity)
        _positive(f"{prefix}.water_bulk_modulus", self.water_bulk_modulus)
        _positive(f"{prefix}.water_unit_weight", self.water_unit_weight)
        if not 0.0 < self.porosity < 1.0:
            raise CaseError(f"{prefix}.porosity", f"must be in (0, 1), got {self.porosity}")
        if self.saturated_unit_weight <= self.porosity * self.water_unit_weight:
            reason = "must exceed porosity * water_unit_weight (the grains weigh > 0)"
            raise CaseError(f"{prefix}.saturated_unit_weight", reason)
        _non_negative(f"{prefix}.fpl", self.fpl)
        for i, bc in enumerate(self.drained):
            _one_of(f"{prefix}.drained.{i}.boundary", bc.boundary, boundaries)


# --------------------------------------------------------------------------- case
@dataclass(frozen=True)
class Case:
    """One simulation: what is solved and how.

    Attributes:
        name: short name, used for output folders and plots.
        description: one line for ``gpfem list``.
        analysis: ``plane_strain`` or ``axisymmetric`` (x = R, y = z).
        formulation: weak form by name: ``u``, ``u-p``, ``u-J``, ``u-J-p`` (total or
            drained effective stress), ``u-pw``, ``u-J-pw``, ``u-p'-pw`` (saturated soil,
            pore pressure unknown; ``hydraulics``).
        stabilization: alpha_s of the Polynomial Pressure Projection terms of the mixed forms
            (dimensionless, >= 0; default 1, the Bochev et al 2006 choice; 0 switches PPP off,
            which leaves P1-P1 unstable: for studies only).
        parameters: named scalars used by the loading expressions and by the case's
            reference solution (``--set parameters.<name>=...``).
    """

    name: str
    geometry: Rectangle | Quadrilateral | Annulus | Disk | Polygon | MeshFile
    material: Hencky | VonMises | Tresca | CamClay
    loading: Loading
    description: str = ""
    analysis: str = "plane_strain"
    formulation: str = "u"
    stabilization: float = 1.0
    mesh: MeshSpec = field(default_factory=MeshSpec)
    solver: SolverSpec = field(default_factory=SolverSpec)
    output: OutputSpec = field(default_factory=OutputSpec)
    contact: ContactSpec = field(default_factory=ContactSpec)
    remeshing: RemeshingSpec = field(default_factory=RemeshingSpec)
    hydraulics: HydraulicsSpec = field(default_factory=HydraulicsSpec)
    parameters: dict[str, float] = field(default_factory=dict)

    def validate(self) -> Case:
        """Validate every section; return self so calls chain."""
        if not isinstance(self.name, str) or not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*",
                                                               self.name):  # fmt: skip
            raise CaseError("name", "must be a file name of letters, digits, '_', '-' and '.' "
                            f"(the run's folder under results/), got {self.name!r}")  # fmt: skip
        _one_of("analysis", self.analysis, ANALYSES)
        _one_of("formulation", self.formulation, FORMULATION_NAMES)
        if self.solver.linear_solver == "gamg" and self.formulation != "u":
            raise CaseError("solver.linear_solver", "gamg needs formulation = u (the mixed "
                            "forms' saddle-point systems need mumps or superlu_dist)")  # fmt: skip
        _non_negative("stabilization", self.stabilization)
        self.geometry.validate()
        if self.analysis == "axisymmetric" and self.geometry.x_range[0] < 0:
            raise CaseError("geometry", "the radius x must be >= 0 in axisymmetry")
        self.mesh.validate(self.geometry)
        self.material.validate()
        boundaries = self.geometry.boundaries
        self.loading.validate(boundaries)
        self.solver.validate()
        self.output.validate(boundaries)
        self.contact.validate()
        bodies = tuple(b.name for b in self.contact.bodies)
        for i, probe in enumerate(self.output.tool_probes):
            _one_of(f"output.tool_probes.{i}.body", probe.body, bodies)
        for i, body in enumerate(self.contact.bodies):
            if body.friction == "adhesion" and not hasattr(self.material, "Su"):
                reason = f"adhesion needs a material with Su, not {self.material.model}"
                raise CaseError(f"contact.bodies.{i}.friction", reason)
        self.remeshing.validate()
        self.hydraulics.validate(boundaries, self.formulation in HYDRO_FORMULATIONS)
        for key, value in self.parameters.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise CaseError(f"parameters.{key}", f"must be a finite number, got {value!r}")
        from .expressions import check_expressions

        check_expressions(self)
        return self
