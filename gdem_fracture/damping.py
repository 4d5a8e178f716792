"""Damping for quasi-static runs that does not fight the load (issue 14, item 2).

Besides mass-proportional damping (``[model] damping`` = alpha, f = -alpha m v, in the
integrator itself), three kinds, each its own stage of the step (``gdem_fracture.stages``):

* **local** (``[model] local_damping`` = c, 0 <= c < 1): Cundall's local non-viscous damping
  (PFC, YADE's NewtonIntegrator): on every free dof, f <- f - c |f| sign(v), f the total force
  of the step (internal, loads, the other damping forces) and v the velocity of the step's
  drift, v(t + dt/2). It resists acceleration, not velocity: a steady motion under a steady
  load (a quasi-static loading) is not damped at all.
* **stiffness-proportional** (``[model] stiffness_damping`` = beta, s): f = -beta K v (Rayleigh
  beta), K the linearised stiffness: each tet's constant-strain element stiffness, co-rotated
  with the tet's rotation at the current u (R K0 R^T: rigid rotations are not damped) in the
  co-rotated kinematics, the small-strain one otherwise; each bond in place with the law's
  elastic stiffness (isotropic, max(k_n, k_t), the law's quadrature), scaled by 1 - D at each
  integration point of a law that declares a damage variable (a softening bond's damping fades
  with its stiffness; deleted bonds and contacts have none). A mode omega is damped at
  xi = beta omega / 2. In the adaptive mode the tets are damped, not the inserted cohesive
  faces (a softening face's damping would fade with it anyway).
* **kinetic** (``[model] kinetic_damping = true``): adaptive dynamic relaxation. When the
  kinetic energy of the free dofs passes a peak (it is lower than at the step before), all
  their velocities are set to zero. ``kinetic_damping_correction = true`` also moves the free
  dofs back to the position of the peak (a parabola through the last three kinetic energies
  places it; u -= (1 - s) dt v(t - dt/2)) and evaluates the forces there.

**The stable step.** Both local and stiffness damping shorten it (``damped_stable_step``):
local damping scales a decelerating dof's force by up to 1 + c, which for the highest mode is a
stiffness (1 + c) K (a single dof at omega dt = 1.8 and c = 0.3 grows without bound), so
omega_max -> omega_max sqrt(1 + c); stiffness damping evaluated at v(t + dt/2) is the lagged
central difference, stable for omega dt <= 2 (sqrt(1 + xi^2) - xi), xi = beta omega / 2. Together
dt <= (2 / W)(sqrt(1 + xi^2) - xi), W = omega_max sqrt(1 + c), xi = beta W / 2. For local
damping this bound is necessary, not sufficient: where a dof's steady velocity exceeds its
vibration (a body driven at the loading speed) sign(v) locks, the damping becomes a bilinear
(1 -+ c) spring that Verlet resonates at, and the energy it pumps in is turned into a drag
against the motion (docs/method.md, benchmarks/bench_damping.py).

**The ledger.** The work of each damping force is booked by the trapezoidal rule on the
displacement increment of the step, dt/2 (f_d(t) + f_d(t + dt)) . v(t + dt/2), the rule of the
external work: velocity Verlet then satisfies KE + internal - work = h^2/2 sum f^2/m + const
(h = dt/2) exactly for a linear system, so the residual returns to round-off whenever the body
is at rest under a load that started from zero. Kinetic damping books the kinetic energy it
removes; with the correction also the change of internal energy and of the loads' work by the
shift, and of the h^2/2 sum f^2/m term, so the same identity holds across a reset. Ledger rows:
``damping`` is the total work of all damping; ``damping_mass``, ``damping_local``,
``damping_stiffness``, ``damping_kinetic`` its parts (results.h5 ``/series/damping_parts``).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.kernels import damping as dk
from gdem_fracture.kernels import kernel_index

PARTS = ("mass", "local", "stiffness", "kinetic")  # the breakdown of the ledger's damping row


# ----------------------------------------------------------------------------- settings
def validate(model) -> None:
    """Bad damping values of a ModelSpec given from Python: one InputError line each (the loader
    gives the same checks their [model] messages)."""
    def number(name, value):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"model {name} must be a finite number, got {value!r}", f"give e.g. {name}=0.0")
        return float(value)

    alpha = number("damping", model.damping)
    if alpha < 0.0:
        raise InputError(f"model damping = {alpha:g} 1/s is out of range: it must be >= 0",
                         "give a mass-proportional damping alpha >= 0 (1/s)")
    c = number("local_damping", model.local_damping)
    if not 0.0 <= c < 1.0:
        raise InputError(f"model local_damping = {c:g} is out of range: it must be >= 0 and < 1",
                         "give a local damping coefficient in [0, 1), e.g. 0.7")
    beta = number("stiffness_damping", model.stiffness_damping)
    if beta < 0.0:
        raise InputError(f"model stiffness_damping = {beta:g} s is out of range: it must be >= 0",
                         "give a stiffness-proportional damping beta >= 0 (s)")
    for name in ("kinetic_damping", "kinetic_damping_correction"):
        if not isinstance(getattr(model, name), bool):
            raise InputError(f"model {name} must be True or False, got {getattr(model, name)!r}",
                             f"pass {name}=True or {name}=False")
    if model.kinetic_damping_correction and not model.kinetic_damping:
        raise InputError("model kinetic_damping_correction = True needs kinetic_damping = True",
                         "set kinetic_damping=True too, or drop the correction")


def settings(model) -> dict:
    """The damping of a ModelSpec as the integrator takes it (keyword arguments)."""
    return {"damping": model.damping, "local_damping": model.local_damping,
            "stiffness_damping": model.stiffness_damping, "kinetic_damping": model.kinetic_damping,
            "kinetic_damping_correction": model.kinetic_damping_correction}


def summary(model, integ) -> dict:
    """summary.json's ``damping`` block: what the run had and the work of each kind (J)."""
    led = integ.ledger
    return {"mass_alpha": model.damping, "local": model.local_damping, "stiffness_beta": model.stiffness_damping,
            "kinetic": model.kinetic_damping, "kinetic_correction": model.kinetic_damping_correction,
            "kinetic_resets": integ._damper.resets if integ._damper is not None else 0,
            "work_J": {p: float(getattr(led, f"damping_{p}")) for p in PARTS}}


def stable_step_limit(omega_max: float, local: float = 0.0, beta: float = 0.0) -> float:
    """The central-difference limit with local damping c and stiffness damping beta:
    (2 / W)(sqrt(1 + xi^2) - xi), W = omega_max sqrt(1 + c), xi = beta W / 2 (2 / omega_max without)."""
    w = omega_max * math.sqrt(1.0 + local)
    xi = 0.5 * beta * w
    return (2.0 / w) * (math.sqrt(1.0 + xi * xi) - xi)


def damped_stable_step(stable, local: float = 0.0, beta: float = 0.0):
    """The StableStep with its limit (and the Gershgorin bound) shortened for local and
    stiffness damping; the same object when neither is on."""
    if not local and not beta:
        return stable
    w_g = 2.0 / stable.dt_gershgorin
    return dataclasses.replace(stable, dt_stable=stable_step_limit(stable.omega_max, local, beta),
                               dt_gershgorin=stable_step_limit(w_g, local, beta),
                               dt_undamped=2.0 / stable.omega_max, local_damping=float(local),
                               stiffness_damping=float(beta),
                               damping_ratio_max=0.5 * beta * stable.omega_max * math.sqrt(1.0 + local))


# ----------------------------------------------------------------------------- the stages
class Damper:
    """Local, stiffness and kinetic damping of one integrator (``ExplicitIntegrator._damper``).

    ``forces`` runs in the integrator's force stage after the loads and mass damping (stiffness
    damping, then local damping on the total force); ``after_step`` at the end of the step, after
    the closing half kick, the prescribed velocities and the step's ledger (kinetic damping: its
    correction changes the forces, which the constraint work of the step must not see)."""

    def __init__(self, system, velocities, dt: float, inv_m: np.ndarray, local: float = 0.0,
                 stiffness: float = 0.0, kinetic: bool = False, correction: bool = False):
        self.system, self.dt = system, float(dt)
        self.local, self.beta = float(local), float(stiffness)
        self.kinetic, self.correction = bool(kinetic), bool(correction)
        if system.kind not in ("particles", "continuum") and self.correction:
            raise InputError(f"[model] kinetic_damping_correction is not available for model.kind = '{system.kind}'",
                             "use kinetic_damping without the correction, local_damping, stiffness_damping or mass damping")
        self.ke_last = 0.0    # kinetic energy of the free dofs at the end of the last step
        self.ke_before = 0.0  # ... and of the step before it
        self.resets = 0
        self._allocate(velocities, inv_m)
        if self.beta > 0.0:
            tm = getattr(system, "tet_material", None)
            if tm is not None and not tm.uniform:
                raise InputError("[model] stiffness_damping does not work with [[bodies]] of other materials yet",
                                 "use local_damping, kinetic_damping or mass damping, or one material")
            self._prepare_stiffness()

    def _allocate(self, velocities, inv_m):
        """The per-dof arrays for the system's current nodes (again when an adaptive system's nodes
        split: the last damping forces then restart from zero)."""
        n = self.system.n_nodes
        self.n, self.inv_m = n, inv_m
        self.free = np.zeros((3, 0), dtype=np.uint8)
        if velocities:  # prescribed components are moved by their loads, not damped
            self.free = np.ones((3, n), dtype=np.uint8)
            for bc in velocities:
                self.free[np.ix_(bc.components, bc.nodes)] = 0
        # the damping force of the last step (the trapezoidal rule needs it) and this step's
        self.fd = {k: (np.zeros((3, n)), np.zeros((3, n)))
                   for k, on in (("local", self.local > 0.0), ("stiffness", self.beta > 0.0)) if on}
        if self.beta > 0.0 and self.system.kind != "particles":
            self._g = np.zeros((3, n))  # K v on the shared nodes
        self._du = np.zeros((3, n)) if self.correction else None
        self._scratch = np.zeros((3, n)) if self.correction else None

    def _sync(self, integ):
        if integ.state.f.shape[1] != self.n:
            self._allocate(integ.velocities, integ.inv_m)

    # ------------------------------------------------------------------ stiffness damping
    def _prepare_stiffness(self):
        s = self.system
        if s.kind != "particles":  # continuum, adaptive (its tets; node_of, indptr read at each call: splits)
            if not s.corotational and getattr(s, "_bsr", None) is not None:
                self._product = lambda u, v, out: _bsr(s, v, out)
            else:
                n_exp = s.node_of.shape[0]
                ue, ve, fe = np.zeros((3, n_exp)), np.zeros((3, n_exp)), np.zeros((3, n_exp))
                from gdem_fracture.kernels import continuum as ck

                def product(u, v, out):
                    ck.gather(u, s.node_of, ue)
                    ck.gather(v, s.node_of, ve)
                    dk.tet_rate_forces(ue, ve, fe, s.geometry.grad, s.geometry.volume, s.lam, s.mu, s.corotational)
                    ck.scatter_sum(fe, s.indptr, s.members, out)
                self._product = product
            return
        law = s.law
        ft = s.assembly.face_table
        k_bond = _bond_stiffness(s)
        kface = np.zeros(ft.coef.shape)
        has = ft.bond >= 0
        kface[has] = k_bond[ft.bond[has]]
        self._kface = kface
        self._own = ft.own
        self._partner = kernel_index(ft.partner)
        self._bond = kernel_index(np.ascontiguousarray(ft.bond.clip(0)))
        self._lumped = law.quadrature == "lumped"
        self._damage = law.state_names.index(law.damage_state) if law.damage_state else -1

    def _stiffness_forces(self, u, v, f, fd, fd_prev):
        s = self.system
        if s.kind != "particles":
            self._product(u, v, self._g)
            return dk.add_scaled_force(f, v, self._g, self.beta, fd, fd_prev)
        g = s.geometry
        state = s.state_old if self._damage >= 0 else _NO_STATE
        return dk.stiffness_damping_particles(u, v, f, fd, fd_prev, self.beta, g.grad, g.volume, s.lam, s.mu,
                                              s.corotational, s.assembly.face_table.coef, self._own, self._partner,
                                              self._bond, self._kface, self._lumped, state, self._damage)

    # ------------------------------------------------------------------ the force stage
    def forces(self, integ, book: bool = True):
        """Add the stiffness and local damping forces to the step's force (state.f at v(t + dt/2));
        book their work over the step (unless ``book`` is False: a re-evaluation that is no step)."""
        self._sync(integ)
        s, led = integ.state, integ.ledger
        h = 0.5 * self.dt
        if self.beta > 0.0:
            fd, fd_prev = self.fd["stiffness"]
            p0, p1 = self._stiffness_forces(s.u, s.v, s.f, fd, fd_prev)
            self.fd["stiffness"] = (fd_prev, fd)  # this step's force is the next step's old one
            if book:
                w = -h * (p0 + p1)
                led.damping_stiffness += w
                led.damping += w
        if self.local > 0.0:
            fd, fd_prev = self.fd["local"]
            p0, p1 = dk.local_damping(s.f, s.v, self.local, self.free, fd, fd_prev)
            self.fd["local"] = (fd_prev, fd)
            if book:
                w = -h * (p0 + p1)
                led.damping_local += w
                led.damping += w

    # ------------------------------------------------------------------ kinetic damping
    def after_step(self, integ):
        """Kinetic damping at the end of a step: at a kinetic-energy peak, zero the free velocities
        (and, with the correction, move back to the peak); book the energy removed."""
        if not self.kinetic:
            return
        self._sync(integ)
        s, led = integ.state, integ.ledger
        mine = self.kinetic_energy(s.v)
        ke = self.whole_run(mine)  # the peak test's energy (a rank's damper: summed over the ranks)
        if not ke < self.ke_last:  # still rising (or at rest)
            self.ke_before, self.ke_last = self.ke_last, ke
            return
        removed = mine  # what this integrator's dofs lose (booked in its ledger)
        if self.correction:
            removed += self._back_to_peak(integ, ke)
        else:
            dk.zero_free_velocity(s.v, self.free)
        led.damping_kinetic += removed
        led.damping += removed
        self.resets += 1
        self.ke_before, self.ke_last = 0.0, 0.0

    def kinetic_energy(self, v) -> float:
        """The kinetic energy of the free dofs."""
        return dk.free_kinetic_energy(v, self.system.mass, self.free)

    def whole_run(self, energy: float) -> float:
        """``energy`` of this integrator's dofs -> the whole run's (one process: the same)."""
        return energy

    def _back_to_peak(self, integ, ke: float) -> float:
        """Move the free dofs back to the kinetic-energy peak, zero their velocities, evaluate the
        forces there; the energy this removes beyond ``ke`` (see the module docstring)."""
        from gdem_fracture.kernels.verlet import load_power

        s, led, system = integ.state, integ.ledger, self.system
        h = 0.5 * self.dt
        k0, k1, k2 = self.ke_before, self.ke_last, ke
        den = k0 - 2.0 * k1 + k2  # < 0: k1 >= k0 and k2 < k1
        frac = 0.5 * (k0 - k2) / den if den < 0.0 else 0.0  # the peak at step n-1 + frac
        frac = min(0.5, max(-0.5, frac))
        e1 = system.forces(s.u, self._scratch, True)
        shadow1 = h * h * 0.5 * dk.free_force_square(s.f, self.inv_m, self.free)
        dk.shift_to_peak(s.u, s.v, s.f, self.inv_m, self.free, h, (1.0 - frac) * self.dt, self._du)
        dw = 0.0
        for k, tr in enumerate(integ.tractions):
            dw += integ._amp[k] * load_power(self._du, tr.nodes, tr.unit_force)
        led.external_work += dw
        dk.zero_free_velocity(s.v, self.free)
        integ.compute_forces(True, list(integ._amp), book_damping=False)
        shadow2 = h * h * 0.5 * dk.free_force_square(s.f, self.inv_m, self.free)
        internal1 = e1.tet_strain + e1.bond_recoverable + e1.bond_dissipated + e1.contact
        internal2 = led.tet_strain + led.bond + led.bond_dissipated + led.contact
        return (internal1 - internal2) + dw - (shadow1 - shadow2)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint(self) -> dict:
        return {"f_damping": np.stack([self.fd[k][1] for k in ("local", "stiffness") if k in self.fd])
                if self.fd else np.zeros((0, 3, self.system.n_nodes)),
                "kinetic_ke_last": self.ke_last, "kinetic_ke_before": self.ke_before, "kinetic_resets": self.resets}

    def restore(self, integ, data: dict) -> None:
        self._sync(integ)  # an adaptive system restored with more nodes than it was built with
        saved = data.get("f_damping")
        for j, k in enumerate(k for k in ("local", "stiffness") if k in self.fd):
            self.fd[k][1][...] = saved[j]
        self.ke_last = float(data.get("kinetic_ke_last", 0.0))
        self.ke_before = float(data.get("kinetic_ke_before", 0.0))
        self.resets = int(data.get("kinetic_resets", 0))


_NO_STATE = np.zeros((1, 3, 1))


def _bsr(system, v, out):
    from gdem_fracture.kernels import continuum as ck

    ck.bsr_forces(*system._bsr, v, out)


def _bond_stiffness(system) -> np.ndarray:
    """(n_bonds,) elastic bond stiffness max(k_n, k_t) of each bond (per-bond parameter fields,
    regions and random fields included)."""
    nb = system.n_bonds
    params = {k: (np.asarray(v, dtype=np.float64) if np.ndim(v) else float(v))
              for k, v in system.law_parameters.items()}
    try:
        kn, kt = system.law.elastic_stiffness(params)
        k = np.broadcast_to(np.maximum(np.asarray(kn, dtype=np.float64), np.asarray(kt, dtype=np.float64)), (nb,))
        return np.ascontiguousarray(k, dtype=np.float64)
    except Exception:  # a law whose stiffness is not written for arrays: bond by bond
        out = np.empty(nb)
        for b in range(nb):
            kn, kt = system.law.elastic_stiffness({k: (float(v[b]) if np.ndim(v) else v) for k, v in params.items()})
            out[b] = max(kn, kt)
        return out


def checkpoint_state(integ) -> dict:
    """What a checkpoint carries of the damping (always written, empty without these kinds)."""
    if integ._damper is None:
        return {"f_damping": np.zeros((0, 3, integ.system.n_nodes)), "kinetic_ke_last": 0.0,
                "kinetic_ke_before": 0.0, "kinetic_resets": 0}
    return integ._damper.checkpoint()


def restore_state(integ, data: dict) -> None:
    if integ._damper is not None:
        integ._damper.restore(integ, data)
