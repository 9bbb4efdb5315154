"""The contact state of one converged step, as the output and the next step read it.

A :class:`ContactReport` is made once per converged step from the penalty evaluation at the
converged iterate (``NodalContact.report``) and never changes: the history's body forces, the
tool probes, the interface distributions, the refinement near contact and the elastic slips
the step commits all come from it, so reading the output cannot change the contact's history.
Values are this rank's candidate nodes; sums and extremes are reduced by the caller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BodyContact:
    """One body's contact with the candidate nodes.

    Attributes:
        name: the body's name.
        depth: (n,) penetration (0 off contact).
        force: (n, 2) force of the body on each node (N/m or N/rad).
        normal_stress: (n,) eps_N d, compression positive.
        tangential_stress: (n,) t along tau = (-n_y, n_x).
        elastic_slip: (n,) the tangential elastic gap g^e at the end of the step.
        offset: (2,) the body's displacement.
        lowest: height of the body's lowest point.
        zones: (zone levels relative to the body, zone names).
    """

    name: str
    depth: np.ndarray
    force: np.ndarray
    normal_stress: np.ndarray
    tangential_stress: np.ndarray
    elastic_slip: np.ndarray
    offset: np.ndarray
    lowest: float
    zones: tuple[np.ndarray, tuple[str, ...]]


@dataclass(frozen=True)
class ContactReport:
    """The contact of this rank's candidate nodes at a converged step.

    Attributes:
        positions: (n, 2) current positions of the candidate nodes.
        bodies: per body, its :class:`BodyContact`.
        pore_pressure: (n,) nodal pw, or None for a total-stress soil.
        deepest: per body name, the largest depth of any owned particle inside it.
    """

    positions: np.ndarray
    bodies: tuple[BodyContact, ...]
    pore_pressure: np.ndarray | None
    deepest: dict[str, float]

    @property
    def touching(self) -> np.ndarray:
        """(n,) True where a node touches any body."""
        out = np.zeros(self.positions.shape[0], dtype=bool)
        for body in self.bodies:
            out |= body.depth > 0.0
        return out

    def body_forces(self) -> dict[str, np.ndarray]:
        """Force of each body on the soil, summed over the nodes (N/m or N/rad).

        A body with ``zones`` also gets ``<name>_<zone>`` entries: the force of the nodes
        whose height relative to the body lies in each zone.
        """
        out = {}
        for body in self.bodies:
            out[body.name] = body.force.sum(axis=0)
            levels, names = body.zones
            if names:
                zone = np.searchsorted(levels + body.offset[1], self.positions[:, 1])
                for z, zone_name in enumerate(names):
                    out[f"{body.name}_{zone_name}"] = body.force[zone == z].sum(axis=0)
        return out

    def interface(self, k: int) -> dict[str, np.ndarray]:
        """The nodes touching body k: position, height above its lowest point, stresses, pw."""
        body = self.bodies[k]
        on = body.depth > 0.0
        pw = self.pore_pressure[on] if self.pore_pressure is not None else np.full(on.sum(), np.nan)
        return {
            "x": self.positions[on, 0],
            "y": self.positions[on, 1],
            "height": self.positions[on, 1] - body.lowest,
            "normal_stress": body.normal_stress[on],
            "tangential_stress": body.tangential_stress[on],
            "pore_pressure": pw,
        }

    def tool_probe_sums(self, k: int, point, radius: float) -> tuple[int, float, float]:
        """(count, sum of pw, sum of sigma_n) of the nodes touching body k near a point.

        Nodes within ``radius`` of the point (given in the body's original coordinates).
        """
        if self.positions.shape[0] == 0:
            return 0, 0.0, 0.0
        body = self.bodies[k]
        target = np.asarray(point, dtype=float) + body.offset
        near = (np.hypot(*(self.positions - target).T) <= radius) & (body.depth > 0.0)
        pw = float(self.pore_pressure[near].sum()) if self.pore_pressure is not None else 0.0
        return int(near.sum()), pw, float(body.normal_stress[near].sum())

    def tool_probe(self, k: int, point) -> tuple[float, float, float]:
        """(distance, pw, sigma_n) of the candidate node nearest to a point of body k.

        pw is NaN without pore pressure; sigma_n is 0 off contact.
        """
        if self.positions.shape[0] == 0:
            return np.inf, np.nan, 0.0
        body = self.bodies[k]
        target = np.asarray(point, dtype=float) + body.offset
        j = int(np.argmin(np.hypot(*(self.positions - target).T)))
        distance = float(np.hypot(*(self.positions[j] - target)))
        pw = float(self.pore_pressure[j]) if self.pore_pressure is not None else np.nan
        return distance, pw, float(body.normal_stress[j])
