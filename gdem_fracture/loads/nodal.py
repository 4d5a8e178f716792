"""Scenario loads resolved onto the nodes of a system.

A traction load becomes fixed nodal force vectors for a unit value of its time
function (force = traction x face area, one third to each face node); a velocity
load becomes a node set, components and a direction.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.loads.time_functions import TimeFunction, make_time_function
from gdem_fracture.scene import TractionLoad, VelocityLoad
from gdem_fracture.selectors import describe, face_mask, point_mask


@dataclass
class NodalTraction:
    name: str
    nodes: np.ndarray  # (k,) system nodes
    unit_force: np.ndarray  # (3, k) N per unit time-function value (Pa)
    time_function: TimeFunction
    area: float  # loaded area (m^2)
    n_faces: int

    def force_at(self, t: float) -> np.ndarray:
        """(3, k) nodal forces (N) at time t."""
        return float(self.time_function(np.array([t]))[0]) * self.unit_force


@dataclass
class NodalVelocity:
    name: str
    nodes: np.ndarray  # (k,) system nodes
    components: np.ndarray  # (c,) 0..2
    direction: np.ndarray  # (3,)
    time_function: TimeFunction

    def velocity_at(self, t: float) -> np.ndarray:
        """(c,) prescribed velocity components (m/s) at time t."""
        return float(self.time_function(np.array([t]))[0]) * self.direction[self.components]


def _bounds_hint(mesh) -> str:
    lo, hi = mesh.points.min(axis=0), mesh.points.max(axis=0)
    return f"the mesh spans min={np.round(lo, 6).tolist()} max={np.round(hi, 6).tolist()} m"


def resolve_traction(system, load: TractionLoad, index: int) -> NodalTraction:
    name = load.name or f"loads[{index}]"
    mask = face_mask(system.mesh, system.surface_faces, load.faces)
    if not mask.any():
        raise InputError(
            f"traction load '{name}' ({describe(load.faces)}) selects no surface face",
            f"a face is loaded when all 3 of its nodes are selected; {_bounds_hint(system.mesh)}",
        )
    area = system.surface_area[mask]
    if isinstance(load.direction, str):  # inward_normal: a pressure
        direction = -system.surface_normal[mask]
    else:
        direction = np.broadcast_to(np.asarray(load.direction, dtype=float), (mask.sum(), 3))
    per_node = direction * (area / 3.0)[:, None]  # (nf, 3)
    nodes = system.surface_nodes[mask]  # (nf, 3)
    uniq, inv = np.unique(nodes.ravel(), return_inverse=True)
    force = np.zeros((3, uniq.size))
    for d in range(3):
        force[d] = np.bincount(inv, weights=np.repeat(per_node[:, d], 3), minlength=uniq.size)
    return NodalTraction(name, uniq.astype(np.int64), force, make_time_function(load.time_function),
                         float(area.sum()), int(mask.sum()))


def resolve_velocity(system, load: VelocityLoad, index: int) -> NodalVelocity:
    name = load.name or f"loads[{index}]"
    picked = point_mask(system.mesh, load.nodes)
    nodes = np.nonzero(picked[system.mesh_node])[0]
    if nodes.size == 0:
        raise InputError(
            f"velocity load '{name}' ({describe(load.nodes)}) selects no node",
            f"widen the selection; {_bounds_hint(system.mesh)}",
        )
    return NodalVelocity(name, nodes.astype(np.int64), np.asarray(load.components, dtype=np.int64),
                         np.asarray(load.direction, dtype=float), make_time_function(load.time_function))


def resolve_loads(system, loads) -> tuple[list[NodalTraction], list[NodalVelocity]]:
    tractions, velocities = [], []
    for i, load in enumerate(loads):
        if isinstance(load, TractionLoad):
            tractions.append(resolve_traction(system, load, i))
        else:
            velocities.append(resolve_velocity(system, load, i))
    return tractions, velocities
