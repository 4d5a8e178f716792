"""Explicit time integration (velocity Verlet) with an energy ledger and a stability guard.

One step, in order (the stages read like the physics):

1. half kick and drift: v += dt/2 a(t), u += dt v        (prescribed velocities imposed)
2. internal forces of tets and bonds at u(t + dt)         (compiled kernel)
3. external nodal forces at t + dt                         (traction loads)
4. half kick: v += dt/2 a(t + dt)                          (prescribed velocities imposed)
5. ledger: external work by the trapezoidal rule on the displacement increment,
   the work of prescribed velocities, the applied impulse.

After step 2, when the bond law is composed with a failure criterion, all bonds are
checked at once and those that fail are deleted (never revived); the energy they
dissipated and the elastic energy they still held when deleted stay in the ledger.

The ledger's balance residual is
kinetic + tet strain + bond recoverable + bond dissipated (bonds in place and deleted)
+ released at deletion + contact (the deleted bonds' faces and general contact) + damping work - external work (- the energy inserted faces start
with, - the kinetic energy of the initial velocities: ``Ledger.initial_kinetic``). Local, stiffness-proportional
and kinetic damping (``gdem_fracture.damping``) are stages of their own: in the force stage
after the loads and mass damping, and at the end of the step (kinetic damping); the
ledger's ``damping`` is the work of all of them, ``damping_<kind>`` its parts.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from gdem_fracture.errors import UnstableRunError
from gdem_fracture.law_faults import (LawFaultError, keep_for_diagnosis, law_fault_at_nan,  # noqa: F401
                                      law_fault_from_exception)
from gdem_fracture.kernels.verlet import (add_mass_damping, add_nodal_load, constraint_work_terms, drift,
                                          gather_constrained, kick, kick_drift, kinetic_energy_momentum,
                                          load_power, set_components)


_sum = np.add.reduce  # what np.sum(a) calls (axis None), without its Python wrapper


@dataclass
class Ledger:
    kinetic: float = 0.0
    tet_strain: float = 0.0
    bond: float = 0.0  # recoverable energy of the bonds in place
    bond_dissipated: float = 0.0  # dissipated by the bonds in place
    deleted_dissipated: float = 0.0  # dissipated by bonds since deleted
    released: float = 0.0  # elastic energy the bonds held when deleted
    contact: float = 0.0
    damping: float = 0.0  # work done against all damping (the sum of the four parts below)
    damping_mass: float = 0.0  # ... against mass-proportional damping
    damping_local: float = 0.0  # ... against local (Cundall) damping
    damping_stiffness: float = 0.0  # ... against stiffness-proportional damping
    damping_kinetic: float = 0.0  # kinetic energy removed by kinetic damping (and its correction)
    external_work: float = 0.0
    inserted: float = 0.0  # energy the inserted faces start with (adaptive: t_start^2 / 2K of an extrinsic law)
    initial_kinetic: float = 0.0  # kinetic energy of the initial velocities ([[initial]], gdem_fracture.initial)
    impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))
    momentum: np.ndarray = field(default_factory=lambda: np.zeros(3))
    largest: float = 0.0  # largest energy term seen so far

    @property
    def dissipated(self) -> float:
        return self.bond_dissipated + self.deleted_dissipated

    @property
    def residual(self) -> float:
        return (self.kinetic + self.tet_strain + self.bond + self.dissipated + self.released + self.contact
                + self.damping - self.external_work - self.inserted - self.initial_kinetic)


@dataclass
class State:
    u: np.ndarray  # (3, N) displacement
    v: np.ndarray  # (3, N) velocity
    f: np.ndarray  # (3, N) total force at the current time
    time: float = 0.0
    step: int = 0


class ExplicitIntegrator:
    """Advance a system (see ``gdem_fracture.systems``) in time."""

    def __init__(self, system, tractions, velocities, dt: float, energy_tolerance: float = 0.05,
                 damping: float = 0.0, fused: bool | None = None, local_damping: float = 0.0,
                 stiffness_damping: float = 0.0, kinetic_damping: bool = False,
                 kinetic_damping_correction: bool = False):
        """``fused``: advance with the fused compiled step (``kernels.fused``) when the scene
        qualifies (None: whenever it does; False: never -- always the staged step below).
        ``damping``: mass-proportional alpha (1/s); ``local_damping`` c in [0, 1),
        ``stiffness_damping`` beta (s), ``kinetic_damping`` (and its correction): see
        ``gdem_fracture.damping`` (dt must respect ``damping.stable_step_limit``)."""
        self.system = system
        self.damping = float(damping)
        self.tractions = tractions
        self.velocities = velocities
        self.dt = float(dt)
        self.energy_tolerance = energy_tolerance
        n = system.n_nodes
        self.inv_m = 1.0 / system.mass
        # the masses the mass damping and the ledger's kinetic energy count: every node's; a rank of
        # a distributed run (gdem_fracture.parallel) zeroes its ghost nodes' (counted by their owner)
        self.counted_mass = system.mass
        self._contact = getattr(system, "general_contact", None)  # [contact] (gdem_fracture.contact)
        self._fused = None
        from gdem_fracture.stages import fusable, step_stages

        # the declared stages of this scene's step; the fused sweep runs it when all are fusable
        self.stages = step_stages(system, tractions, velocities, self.damping, local_damping=local_damping,
                                  stiffness_damping=stiffness_damping, kinetic_damping=kinetic_damping)
        self._damper = None
        if local_damping or stiffness_damping or kinetic_damping:
            from gdem_fracture.damping import Damper

            self._damper = Damper(system, velocities, self.dt, self.inv_m, local_damping, stiffness_damping,
                                  kinetic_damping, kinetic_damping_correction)
        tm = getattr(system, "tet_material", None)
        several = tm is not None and not tm.uniform  # [[bodies]]: the staged step (gdem_fracture.materials)
        if fused is not False and not several and fusable(self.stages):
            from gdem_fracture.kernels.fused import FusedStepper

            self._fused = FusedStepper(system, self.inv_m)
        # the fused step may lay u, v and f (its second u buffer) out with padded rows in place
        zeros = self._fused.zeros if self._fused is not None else (lambda: np.zeros((3, n)))
        self.state = State(zeros(), zeros(), zeros())
        self.ledger = Ledger()
        self.deletions: list[tuple] = []  # rows of systems.DELETION_FIELDS
        self._violations = 0
        self._last_violation = 0.0
        self._amp = [0.0 for _ in tractions]  # current value of each traction's time function
        self._unit_total = [t.unit_force.sum(axis=1) for t in tractions]
        self._bc_force = [np.zeros((v.components.size, v.nodes.size)) for v in velocities]
        # per prescribed-velocity set: its (components, nodes) index and the nodes' masses, built
        # once (np.ix_ and the fancy index of the masses cost more than the step's kernels)
        self._bc_ix = [np.ix_(bc.components, bc.nodes) for bc in velocities]
        self._bc_mass = [system.mass[bc.nodes] for bc in velocities]
        self._bc_comp = [np.ascontiguousarray(bc.components, dtype=np.int64) for bc in velocities]
        self._bc_nodes = [np.ascontiguousarray(bc.nodes, dtype=np.int64) for bc in velocities]
        # per set: u and f on its dofs at the step's start, work and kinetic-energy terms (c, k)
        self._bc_buf = [tuple(np.zeros((bc.components.size, bc.nodes.size)) for _ in range(4))
                        for bc in velocities]
        self.compute_forces(with_energy=True)
        # prescribed velocities that start non-zero inject their kinetic energy at t = 0
        ke0 = sum(self._bc_kinetic(j) for j in range(len(velocities)))
        self.apply_velocities(self.state.time)
        self.ledger.external_work += sum(self._bc_kinetic(j) for j in range(len(velocities))) - ke0
        keep_for_diagnosis(self)

    def use_fused(self, stepper) -> None:
        """Advance with ``stepper`` (a ``kernels.fused.FusedStepper``) from now on, its arrays laid
        out as it needs them (``zeros``); the scene's stages must be fusable. A rank of a
        distributed run gives its own (split around the halo exchange, ghosts' masses zero)."""
        from gdem_fracture.stages import fusable

        if not fusable(self.stages):
            raise ValueError("the fused step does not implement this scene's stages")
        self._fused = stepper
        s = self.state
        for name in ("u", "v", "f"):
            a = stepper.zeros()
            a[...] = getattr(s, name)
            setattr(s, name, a)

    # --------------------------------------------------------------- stages
    def compute_forces(self, with_energy: bool = False, amplitudes=None, book_damping: bool = True):
        """Internal + external (+ damping) forces at the current state; ``amplitudes``: the
        traction time functions' values now (computed here if not given); ``book_damping``
        False: a re-evaluation that is no step (kinetic damping's correction) books no damping work."""
        s = self.state
        try:
            e = self.system.forces(s.u, s.f, with_energy)
        except Exception as exc:  # a bond law that raises (or cannot compile): name it (law_fault_from_exception)
            law_fault_from_exception(self, exc)
            raise
        if e is not None:
            led = self.ledger
            led.tet_strain, led.bond, led.bond_dissipated, led.contact = (
                e.tet_strain, e.bond_recoverable, e.bond_dissipated, e.contact)
        if self._contact is not None:  # general contact among free surfaces: its energy in the contact row
            ec = self._contact.forces(s.u, s.f)
            if e is not None:
                self.ledger.contact += ec
        for k, tr in enumerate(self.tractions):
            a = float(tr.time_function(np.array([s.time]))[0]) if amplitudes is None else amplitudes[k]
            add_nodal_load(s.f, tr.nodes, tr.unit_force, a)
            self._amp[k] = a
        if self.damping > 0.0:  # -alpha m v at the half-step velocity; its work over the step
            w = self.damping * add_mass_damping(s.f, s.v, self.counted_mass, self.damping) * self.dt
            if book_damping:
                self.ledger.damping += w
                self.ledger.damping_mass += w
        if self._damper is not None:  # stiffness and local damping (gdem_fracture.damping)
            self._damper.forces(self, book_damping)

    def apply_velocities(self, t, values=None):
        """Impose the prescribed velocities at time t; ``values``: each set's (c,) velocity at t
        (from ``velocity_at``; computed here if not given)."""
        v = self.state.v
        for k, bc in enumerate(self.velocities):
            set_components(v, self._bc_comp[k], self._bc_nodes[k], bc.velocity_at(t) if values is None else values[k])

    def _velocity_tables(self, times):
        """Per prescribed-velocity set, (n, c) velocities at the n ``times``: row i equals
        velocity_at(times[i]) bitwise (same elementwise float operations, vectorised)."""
        return [bc.time_function(times)[:, None] * bc.direction[bc.components][None, :]
                for bc in self.velocities]

    def step(self, with_energy: bool = False, amplitudes=None, velocities=None):
        """One step; ``amplitudes``: the tractions' time-function values at the new time,
        ``velocities``: (values at t + dt/2, values at t + dt) of the prescribed velocities, as
        ``apply_velocities`` takes them (both computed here if not given)."""
        s, dt, h = self.state, self.dt, 0.5 * self.dt
        led = self.ledger
        amp_old = list(self._amp)
        ke_bc_old = []
        for j, (u_old, f_old, _, ke_terms) in enumerate(self._bc_buf):
            gather_constrained(s.u, s.f, s.v, self._bc_comp[j], self._bc_nodes[j], self._bc_mass[j],
                               u_old, f_old, ke_terms)
            ke_bc_old.append(float(0.5 * _sum(ke_terms, None)))
        if self.velocities:
            kick(s.v, s.f, self.inv_m, h)
            self.apply_velocities(s.time + h, None if velocities is None else velocities[0])
            drift(s.u, s.v, dt)
        else:
            kick_drift(s.u, s.v, s.f, self.inv_m, h, dt)
        # displacement increment of the loaded nodes, dt v(t + dt/2), projected on each unit load
        unit_work = [dt * load_power(s.v, tr.nodes, tr.unit_force) for tr in self.tractions]
        s.time += dt
        s.step += 1
        self.compute_forces(with_energy, amplitudes)
        self.delete_failed_bonds()
        kick(s.v, s.f, self.inv_m, h)
        self.apply_velocities(s.time, None if velocities is None else velocities[1])
        # ledger
        for k in range(len(self.tractions)):
            a_mid = 0.5 * (amp_old[k] + self._amp[k])  # trapezoidal rule
            led.external_work += a_mid * unit_work[k]
            led.impulse += (dt * a_mid) * self._unit_total[k]
        for j, (u_old, f_old, work_terms, ke_terms) in enumerate(self._bc_buf):
            # work the constraint does: against the other forces on the constrained dofs,
            # plus the kinetic energy it imposes on them (the terms of
            # 0.5 (f_old + f) (u - u_old) and of m v^2, summed by numpy as before)
            constraint_work_terms(s.u, s.f, s.v, self._bc_comp[j], self._bc_nodes[j], self._bc_mass[j],
                                  u_old, f_old, work_terms, ke_terms)
            led.external_work += float(-_sum(work_terms, None))
            led.external_work += float(0.5 * _sum(ke_terms, None)) - ke_bc_old[j]
        if self._damper is not None:  # kinetic damping (free dofs only), once the step's ledger is done
            self._damper.after_step(self)

    def _advance_fused(self, n: int, times, table):
        """n steps (n >= 2) with the fused sweep: the same steps as ``step`` to round-off.

        The first step's kick-drift and the last step's force evaluation (with the energies)
        and closing half kick are the staged ones; the n - 1 steps between are fused sweeps,
        each of which closes one step and opens the next (v is at half steps meanwhile)."""
        s, dt, h = self.state, self.dt, 0.5 * self.dt
        led = self.ledger
        nl = len(self.tractions)
        amps = np.empty((nl, n + 1))
        for k in range(nl):
            amps[k, 0] = self._amp[k]
            amps[k, 1:] = table[k]
        kick_drift(s.u, s.v, s.f, self.inv_m, h, dt)
        for k, tr in enumerate(self.tractions):
            a_mid = 0.5 * (amps[k, 0] + amps[k, 1])
            led.external_work += a_mid * dt * load_power(s.v, tr.nodes, tr.unit_force)
            led.impulse += (dt * a_mid) * self._unit_total[k]
        # s.f is free until the last step recomputes it: it is the sweeps' second u buffer
        work, asum = self._fused.advance(n - 1, s.u, s.v, h, dt, self.tractions, amps[:, 1:], spare=s.f)
        for k in range(nl):
            led.external_work += float(work[k])
            led.impulse += asum[k] * self._unit_total[k]
        s.time = float(times[n - 1])
        s.step += n
        self.compute_forces(True, [float(col[n - 1]) for col in table])
        kick(s.v, s.f, self.inv_m, h)

    def delete_failed_bonds(self):
        rows = self.system.fail_bonds(self.state.u, self.state.time)
        if self.system.n_nodes != self.state.u.shape[1]:  # an adaptive system split nodes
            contact_before = None
            if self._contact is not None:  # this step's contact forces, on the surface before the split
                parent = self.system.new_parent.copy()
                contact_before = np.zeros_like(self.state.f)
                self._contact.peek(self.state.u, contact_before)
            self.sync_nodes(resync_forces=True)
            if contact_before is not None:  # ... replaced by those on the new surface
                self.state.f += self._contact.nodes_split(self.state.u, contact_before, parent)
        inserted = getattr(self.system, "insertion_energy", 0.0) - self.ledger.inserted
        if inserted:  # the new faces' energy at insertion: a source, held by the faces until the next evaluation
            self.ledger.inserted += inserted
            self.ledger.bond += inserted
        if rows:
            led = self.ledger
            dis = sum(r[-2] for r in rows)
            rel = sum(r[-1] for r in rows)
            led.deleted_dissipated += dis
            led.released += rel
            # until the next energy evaluation, the deleted bonds' share leaves the bonds in place
            led.bond_dissipated -= dis
            led.bond -= rel
            self.deletions.extend(rows)
            if self._contact is not None:  # the deleted bonds' faces are free surface now
                self._contact.surface_changed()

    def sync_nodes(self, resync_forces: bool = False):
        """Follow a system whose node count grew (``adaptive``: a vertex split): each new node
        starts with the displacement and velocity of the node it was split from (``new_parent``),
        the masses are the system's new ones; with ``resync_forces`` the force array is corrected
        to the new topology (the system's ``resync_forces``)."""
        s, sy = self.state, self.system
        parent = sy.new_parent
        n = sy.n_nodes
        if s.u.shape[1] + parent.size != n:
            raise RuntimeError(f"system has {n} nodes, the state {s.u.shape[1]} + {parent.size} new")
        s.u = np.ascontiguousarray(np.concatenate([s.u, s.u[:, parent]], axis=1))
        s.v = np.ascontiguousarray(np.concatenate([s.v, s.v[:, parent]], axis=1))
        s.f = np.ascontiguousarray(np.concatenate([s.f, np.zeros((3, parent.size))], axis=1))
        sy.new_parent = np.zeros(0, dtype=np.int64)
        self.inv_m = 1.0 / sy.mass
        self.counted_mass = sy.mass
        if resync_forces:
            sy.resync_forces(s.u, s.f)

    def reactions(self) -> np.ndarray:
        """(n_velocity_loads, 3) force each prescribed-velocity set exerts on the body (N):
        minus the internal and external forces on its constrained components."""
        out = np.zeros((len(self.velocities), 3))
        for j, bc in enumerate(self.velocities):
            for c in bc.components:
                out[j, c] = -float(self.state.f[c, bc.nodes].sum())
        return out

    def _bc_kinetic(self, j: int) -> float:
        """Kinetic energy of the constrained components of prescribed-velocity set j."""
        v = self.state.v[self._bc_ix[j]]
        return float(0.5 * np.sum(self._bc_mass[j] * v * v))

    def measure(self) -> Ledger:
        """Update kinetic energy and momentum; check the run is still sane.

        Strain and bond energies are those of the last step taken with ``with_energy``.
        """
        s, led = self.state, self.ledger
        ke, px, py, pz = kinetic_energy_momentum(s.v, self.counted_mass)
        led.kinetic = ke
        led.momentum = np.array([px, py, pz])
        terms = (led.kinetic, led.tet_strain, led.bond, led.dissipated, led.released, led.contact, led.damping,
                 abs(led.external_work))
        if not np.all(np.isfinite(terms)):
            law_fault_at_nan(self)  # a user law that returned NaN: its fault, named (else the message below)
            bad = np.nonzero(~np.isfinite(s.u).all(axis=0))[0]
            where = f" first at node {bad[0]} (tet {bad[0] % self.system.n_tets if self.system.kind == 'particles' else '?'})" if bad.size else ""
            raise UnstableRunError(
                f"the run went unstable at t = {s.time:.6g} s (step {s.step}): NaN/inf in the state{where}",
                "lower time.dt or time.safety_factor (or let dt be automatic); check the mesh quality report",
                time=s.time, step=s.step,
            )
        led.largest = max(led.largest, *terms)
        # energy growth: the residual breaks the tolerance at three consecutive checks and has grown
        # tenfold since the first of them. An unstable step grows exponentially; a start-up
        # transient (a load switched on at t = 0 while all energies are tiny) does not.
        r = abs(led.residual)
        if led.largest > 0 and r > self.energy_tolerance * led.largest:
            if self._violations == 0:
                self._last_violation = r  # the residual at the first violation
            self._violations += 1
        else:
            self._violations = 0
            self._last_violation = 0.0
        if self._violations >= 3 and r > 10.0 * self._last_violation:
            fix = "lower time.dt or time.safety_factor (or let dt be automatic)"
            if led.dissipated > 0.0:  # bonds are softening: their law's bookkeeping is a suspect too
                fix += (f"; bonds have dissipated {led.dissipated:.3g} J, so if a smaller step does not help, the "
                        "bond law's dissipation may not close on this loading path (e.g. non-proportional "
                        "mixed mode): check it with constitutive.point_driver.drive on such a path")
            raise UnstableRunError(
                f"the energy balance broke at t = {s.time:.6g} s (step {s.step}): residual "
                f"{led.residual:.3g} J is {abs(led.residual) / led.largest:.1%} of the largest energy "
                f"{led.largest:.3g} J (energy is growing: the step is unstable)",
                fix, time=s.time, step=s.step,
            )
        keep_for_diagnosis(self)  # a sane state to replay from, should a user law return NaN later
        return led

    def advance_to(self, t_target: float):
        """Step until time >= t_target - dt/2; the last step also computes the energies."""
        n = int(np.floor((t_target - self.state.time) / self.dt + 0.5))
        if n <= 0:
            return 0
        # the loads' time functions for all steps at once (vectorised), not once per step
        # the same float sums as the steps' own `time += dt` (bitwise: resumed runs must match)
        times = np.cumsum(np.concatenate([[self.state.time], np.full(n, self.dt)]))[1:]
        table = [tr.time_function(times) for tr in self.tractions]
        if self._fused is not None and n >= 2:
            self._advance_fused(n, times, table)
            return n
        if self.velocities:  # the same for the prescribed velocities, at the half and the full steps
            starts = np.concatenate([[self.state.time], times[:-1]])
            half = self._velocity_tables(starts + 0.5 * self.dt)
            full = self._velocity_tables(times)
            for i in range(n):
                self.step(with_energy=(i == n - 1), amplitudes=[col[i] for col in table],
                          velocities=([v[i] for v in half], [v[i] for v in full]))
            return n
        for i in range(n):
            self.step(with_energy=(i == n - 1), amplitudes=[col[i] for col in table])
        return n

