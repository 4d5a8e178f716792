"""Initial conditions: a velocity field given to the nodes before the first step.

A scene's ``initial`` entries (``[[initial]]`` tables of a scenario, or
:class:`~gdem_fracture.scene.InitialVelocity`, :class:`~gdem_fracture.scene.InitialVelocityField`,
:class:`~gdem_fracture.scene.InitialRigidMotion` from Python) each give the nodes their selector
picks (default: all) a velocity, in m/s, evaluated at each node's reference position x (m):

* constant: v = velocity
* linear:   v = velocity + gradient (x - center)      (gradient in 1/s: expansion, shear, ...)
* rigid:    v = velocity + angular_velocity x (x - center)   (angular velocity in rad/s)

**Several entries add up** (superposition, order-independent): a translation plus a spin plus an
expansion are three entries; a region given another velocity than the rest is the rest's entry
plus the region's difference. Every mode takes the same rule: in particle mode each tet's own copy
of a vertex gets the velocity of its reference position (so the copies of one vertex start
together), in continuum and adaptive modes the shared nodes do. The (component, node) pairs a
velocity load prescribes keep the load's value at t = 0; the other components of those nodes get
the initial velocity.

Applied once, when a run starts at t = 0 (:func:`apply_initial`, after the integrator is built);
a resumed run continues from its checkpoint's velocities and never re-applies it. The kinetic
energy the initial velocities add is the ledger's ``initial_kinetic``: a source, subtracted in the
balance residual (``gdem_fracture.integrator.Ledger``), so the residual stays ~0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.scene import (BoxSelector, GroupSelector, InitialRigidMotion, InitialVelocity,
                                 InitialVelocityField, PlaneSelector)
from gdem_fracture.selectors import describe, point_mask

KINDS = {InitialVelocity: "constant", InitialVelocityField: "linear", InitialRigidMotion: "rigid"}


# ----------------------------------------------------------------------------- validation (Python objects)
def _vector(label: str, key: str, value, unit: str, example: str) -> tuple:
    ok = isinstance(value, (tuple, list, np.ndarray)) and len(value) == 3 and all(
        isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(float(x))
        for x in np.asarray(value, dtype=object).ravel()) and np.ndim(np.asarray(value, dtype=object)) == 1
    if not ok:
        raise InputError(f"{label} {key} must be 3 finite numbers in {unit}, got {value!r}", f"pass {key}={example}")
    return tuple(float(x) for x in value)


def _matrix(label: str, key: str, value) -> tuple:
    try:
        a = np.asarray(value, dtype=object)
        ok = a.shape == (3, 3) and all(isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
                                       and math.isfinite(float(x)) for x in a.ravel())
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"{label} {key} must be a 3 x 3 matrix (3 rows of 3 finite numbers) in 1/s, got {value!r}",
                         f"pass {key}=((e, 0, 0), (0, e, 0), (0, 0, e)) for a uniform expansion at rate e (1/s)")
    return tuple(tuple(float(x) for x in row) for row in value)


def validate(initial) -> tuple:
    """The scene's initial entries, checked (types, shapes, finite numbers): one InputError line each."""
    if isinstance(initial, (InitialVelocity, InitialVelocityField, InitialRigidMotion)):
        initial = (initial,)
    if not isinstance(initial, (tuple, list)):
        raise InputError(f"initial must be a list of initial velocities, got {type(initial).__name__}",
                         "pass initial=[InitialVelocity(...), InitialVelocityField(...), InitialRigidMotion(...)]")
    out = []
    for i, item in enumerate(initial):
        label = f"initial[{i}]"
        if type(item) not in KINDS:
            raise InputError(f"{label} must be an InitialVelocity, InitialVelocityField or InitialRigidMotion, "
                             f"got {type(item).__name__}", "pass e.g. InitialVelocity((1.0, 0.0, 0.0))")
        label = f"{label} ({type(item).__name__})"
        if item.nodes is not None and not isinstance(item.nodes, (BoxSelector, PlaneSelector, GroupSelector)):
            raise InputError(f"{label} nodes must be a Box, Plane or Group (or None: all nodes), got "
                             f"{type(item.nodes).__name__}", "pass nodes=Box(lo, hi), or leave it out for all nodes")
        if not isinstance(item.name, str):
            raise InputError(f"{label} name must be text, got {type(item.name).__name__}", "pass name=\"...\"")
        if isinstance(item, InitialVelocity):
            _vector(label, "velocity", item.velocity, "m/s", "(1.0, 0.0, 0.0)")
        elif isinstance(item, InitialVelocityField):
            _matrix(label, "gradient", item.gradient)
            _vector(label, "velocity", item.velocity, "m/s", "(0.0, 0.0, 0.0)")
            _vector(label, "center", item.center, "m", "(0.0, 0.0, 0.0)")
        else:
            _vector(label, "angular_velocity", item.angular_velocity, "rad/s", "(0.0, 0.0, 100.0)")
            _vector(label, "velocity", item.velocity, "m/s", "(0.0, 0.0, 0.0)")
            _vector(label, "center", item.center, "m", "(0.0, 0.0, 0.0)")
        out.append(item)
    return tuple(out)


# ----------------------------------------------------------------------------- the field on the nodes
def field_at(item, x: np.ndarray) -> np.ndarray:
    """(3, k) velocity (m/s) of entry ``item`` at the (3, k) positions ``x`` (m)."""
    v0 = np.asarray(item.velocity, dtype=np.float64)[:, None]
    if isinstance(item, InitialVelocity):
        return np.broadcast_to(v0, x.shape).copy()
    r = x - np.asarray(item.center, dtype=np.float64)[:, None]
    if isinstance(item, InitialVelocityField):
        return v0 + np.asarray(item.gradient, dtype=np.float64) @ r
    return v0 + np.cross(np.asarray(item.angular_velocity, dtype=np.float64), r, axis=0)


@dataclass
class ResolvedInitial:
    velocity: np.ndarray  # (3, n_nodes) the summed initial velocity of every system node (m/s)
    entries: list  # (name, kind, number of nodes) per entry


def resolve_initial(system, initial) -> ResolvedInitial | None:
    """The summed initial velocity on the system's nodes (None without entries); an entry whose
    selector picks no node is an InputError (as a velocity load's)."""
    if not initial:
        return None
    x = np.asarray(system.reference, dtype=np.float64)
    v = np.zeros((3, system.n_nodes))
    entries = []
    for i, item in enumerate(initial):
        name = item.name or f"initial.{i}"
        if item.nodes is None:
            nodes = np.arange(system.n_nodes)
        else:
            nodes = np.nonzero(point_mask(system.mesh, item.nodes)[system.mesh_node])[0]
            if nodes.size == 0:
                lo, hi = system.mesh.points.min(axis=0), system.mesh.points.max(axis=0)
                raise InputError(f"initial velocity '{name}' ({describe(item.nodes)}) selects no node",
                                 f"widen the selection, or leave nodes out for all nodes; the mesh spans "
                                 f"min={np.round(lo, 6).tolist()} max={np.round(hi, 6).tolist()} m")
        v[:, nodes] += field_at(item, x[:, nodes])
        entries.append((name, KINDS[type(item)], int(nodes.size)))
    return ResolvedInitial(v, entries)


def apply_initial(integ, resolved: ResolvedInitial | None, log=None) -> float:
    """Give the integrator's state the initial velocities (once, at t = 0, after the integrator is
    built): every free (component, node) takes the initial value, those a velocity load prescribes
    keep it. Books the kinetic energy added in ``ledger.initial_kinetic``; returns it (J)."""
    if resolved is None:
        return 0.0
    from gdem_fracture.kernels.verlet import kinetic_energy_momentum

    s = integ.state
    free = np.ones(s.v.shape, dtype=bool)
    for bc in integ.velocities:
        free[np.ix_(bc.components, bc.nodes)] = False
    ke0 = kinetic_energy_momentum(s.v, integ.counted_mass)[0]
    s.v[free] = resolved.velocity[free]  # in place: s.v may be a view of the fused step's storage
    ke1, px, py, pz = kinetic_energy_momentum(s.v, integ.counted_mass)
    integ.ledger.initial_kinetic += ke1 - ke0
    if integ.damping > 0.0 or getattr(integ, "_damper", None) is not None:
        # the damping forces at t = 0 depend on v: the first step's force, re-evaluated (no work booked)
        integ.compute_forces(with_energy=True, book_damping=False)
    if log:
        names = ", ".join(f"{n} ({k}, {c} nodes)" for n, k, c in resolved.entries)
        log(f"  initial velocity: {names}; kinetic energy {ke1 - ke0:.4g} J, momentum "
            f"[{px:.4g}, {py:.4g}, {pz:.4g}] N s")
    return ke1 - ke0


__all__ = ["KINDS", "ResolvedInitial", "apply_initial", "field_at", "resolve_initial", "validate"]
