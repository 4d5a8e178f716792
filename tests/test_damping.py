"""Damping for quasi-static runs (gdem_fracture.damping): local (Cundall), stiffness-proportional
(Rayleigh beta) and kinetic damping (dynamic relaxation).

Most tests run a small bar of particles (1 x 1 x 5 cells of 10 mm, linear bonds, small strain:
a linear system whose static solution and modes come from its assembled stiffness) straight
through the integrator; the scenario-level tests use the thesis rod for a few microseconds.
"""
from __future__ import annotations

import math
from pathlib import Path

import h5py
import numba
import numpy as np
import pytest
import scipy.linalg as sl

import constitutive
import gdem_fracture as gf
from gdem_fracture.damping import stable_step_limit
from gdem_fracture.errors import InputError
from gdem_fracture.integrator import ExplicitIntegrator
from gdem_fracture.kernels import damping as dk
from gdem_fracture.loads.nodal import resolve_loads
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.run import run_scenario
from gdem_fracture.scene import BoxSelector, Constant, MaterialSpec, SmoothRamp, TractionLoad, VelocityLoad
from gdem_fracture.stable_dt import _stiffness_product, stable_time_step
from gdem_fracture.systems import ContinuumSystem, ParticleSystem

ROOT = Path(__file__).resolve().parents[1]
ROD = ROOT / "scenarios" / "thesis_rod_longitudinal.toml"
ALU = MaterialSpec(2789.0, 72.8e9, 0.33)
H, NZ = 0.01, 5
LENGTH = NZ * H
LOAD = 1.0e6  # Pa on the free end


@pytest.fixture(autouse=True)
def one_thread():
    """A small scene runs on one thread, as a run would (gdem_fracture.kernels.threads_for)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def bar(corotational=False, kind="particles"):
    mesh = structured_box((1, 1, NZ), (H, H, LENGTH))
    if kind == "continuum":
        return ContinuumSystem(mesh, ALU, corotational=corotational)
    if kind == "adaptive":  # shared nodes, no face inserted: its tets are damped as the continuum's
        from gdem_fracture.adaptive.system import AdaptiveSystem
        params = dict(sigma_c=3.0e8, G_c=1.0e4, beta=1.0, penalty=1.0e16)
        return AdaptiveSystem(mesh, ALU, constitutive.get_law("camacho_ortiz"), params, corotational=corotational)
    law = constitutive.get_law("linear_elastic")
    return ParticleSystem(mesh, ALU, law, {"stiffness": 100 * ALU.young_modulus / H}, corotational=corotational)


def clamped_bar_loads(system, traction=True):
    """The end z = 0 held (zero velocity), a traction ramped smoothly from 0 to LOAD on z = L."""
    loads = [VelocityLoad(BoxSelector((-1, -1, -1e-6), (1, 1, 1e-6)), (0.0, 0.0, 0.0), Constant(0.0))]
    if traction:
        loads.insert(0, TractionLoad(BoxSelector((-1, -1, LENGTH - 1e-6), (1, 1, LENGTH + 1e-6)), (0.0, 0.0, 1.0),
                                     SmoothRamp(LOAD, 2e-5)))
    return resolve_loads(system, loads)


def stiffness_matrix(system):
    """The dense K of the small system (the stable-step estimate's product on unit vectors)."""
    apply = _stiffness_product(system)
    n = system.n_nodes
    K = np.zeros((3 * n, 3 * n))
    e, out = np.zeros((3, n)), np.zeros((3, n))
    for j in range(3 * n):
        e.ravel()[j] = 1.0
        apply(e, out)
        K[:, j] = out.ravel()
        e.ravel()[j] = 0.0
    return K


def free_dofs(system, velocities):
    fixed = np.zeros((3, system.n_nodes), bool)
    for bc in velocities:
        fixed[np.ix_(bc.components, bc.nodes)] = True
    return ~fixed.ravel()


def static_solution(system, tractions, velocities):
    K = stiffness_matrix(system)
    F = np.zeros((3, system.n_nodes))
    F[:, tractions[0].nodes] += LOAD * tractions[0].unit_force
    free = free_dofs(system, velocities)
    u = np.zeros(3 * system.n_nodes)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], F.ravel()[free])
    return u.reshape(3, -1)


def integrator(system, tractions, velocities, **damping):
    dt = 0.9 * stable_step_limit(stable_time_step(system).omega_max, damping.get("local_damping", 0.0),
                                 damping.get("stiffness_damping", 0.0))
    return ExplicitIntegrator(system, tractions, velocities, dt, **damping)


def run_to(integ, t_end, records=20):
    for k in range(1, records + 1):
        integ.advance_to(k * t_end / records)
        led = integ.measure()
    return led


# ----------------------------------------------------------------------------- local damping
def test_local_damping_takes_a_bar_to_its_static_solution_and_the_ledger_closes():
    system = bar()
    tractions, velocities = clamped_bar_loads(system)
    u_static = static_solution(system, tractions, velocities)
    scale = np.abs(u_static).max()
    damped = integrator(system, tractions, velocities, local_damping=0.7)
    led = run_to(damped, 2e-3)
    err = np.abs(damped.state.u - u_static).max() / scale
    assert err < 1e-4, err
    assert abs(led.residual) < 1e-6 * led.external_work, (led.residual, led.external_work)
    assert led.damping_local > 0.0 and led.damping == led.damping_local and led.damping_mass == 0.0
    # the held end carries the whole load: local damping leaves the prescribed dofs' forces alone
    total = LOAD * H * H
    assert damped.reactions()[0, 2] == pytest.approx(-total, rel=1e-6)
    # without damping the bar still rings at the same time
    system2 = bar()
    t2, v2 = clamped_bar_loads(system2)
    undamped = integrator(system2, t2, v2)
    run_to(undamped, 2e-3)
    assert np.abs(undamped.state.u - u_static).max() / scale > 100 * err


def test_zero_local_damping_is_bitwise_the_undamped_run():
    a_sys, b_sys = bar(), bar()
    a = integrator(a_sys, *clamped_bar_loads(a_sys))
    b = integrator(b_sys, *clamped_bar_loads(b_sys), local_damping=0.0, stiffness_damping=0.0, kinetic_damping=False)
    assert b._damper is None and [s.name for s in a.stages] == [s.name for s in b.stages]
    run_to(a, 2e-4, 4)
    run_to(b, 2e-4, 4)
    for name in ("u", "v", "f"):
        np.testing.assert_array_equal(getattr(a.state, name), getattr(b.state, name))
    for name, value in vars(a.ledger).items():
        np.testing.assert_array_equal(value, getattr(b.ledger, name), err_msg=name)


def test_zero_local_damping_in_a_scenario_is_bitwise_the_undamped_run(tmp_path):
    short = ["time.end=1e-5", "output.plots=false", "output.checkpoint_interval=0"]
    s_a = run_scenario(ROD, short, out=tmp_path / "a", progress=False, log=None)
    s_b = run_scenario(ROD, short + ["model.local_damping=0.0"], out=tmp_path / "b", progress=False, log=None)
    assert s_a["fused_step"] and s_b["fused_step"] and s_a["dt"] == s_b["dt"]
    with h5py.File(tmp_path / "a" / "results.h5") as fa, h5py.File(tmp_path / "b" / "results.h5") as fb:
        for key in fa["series"]:
            np.testing.assert_array_equal(fa["series"][key][...], fb["series"][key][...], err_msg=key)
        np.testing.assert_array_equal(fa["sections/velocity"][...], fb["sections/velocity"][...])


def test_local_damping_shortens_the_step_as_a_stiffer_highest_mode_would():
    # one dof, omega = 1: local damping makes a decelerating dof's force up to (1 + c) x larger
    assert stable_step_limit(1.0) == 2.0
    assert stable_step_limit(1.0, local=0.7) == pytest.approx(2.0 / math.sqrt(1.7))

    def grows(omega_dt, c):
        u, v, h = 1.0, 0.0, 0.5 * omega_dt
        f = -u
        for _ in range(400):
            v += h * f
            u += omega_dt * v
            f = -u
            f -= c * abs(f) * np.sign(v)
            v += h * f
        return abs(u) > 1e3

    assert grows(1.8, 0.3) and not grows(0.95 * stable_step_limit(1.0, local=0.3), 0.3)
    assert not grows(0.95 * stable_step_limit(1.0, local=0.9), 0.9)


# ----------------------------------------------------------------------------- stiffness damping
def test_stiffness_damping_decays_a_free_mode_by_exp_minus_xi_omega_t():
    system = bar()
    _, velocities = clamped_bar_loads(system, traction=False)
    K = stiffness_matrix(system)
    free = free_dofs(system, velocities)
    m = np.tile(system.mass, 3)
    w2, phi = sl.eigh(K[np.ix_(free, free)], np.diag(m[free]))
    mode = 3  # the bar's lowest axial-like mode above the two bending pairs
    omega = math.sqrt(w2[mode])
    xi = 0.02
    beta = 2.0 * xi / omega
    omega_max = stable_time_step(system).omega_max
    integ = integrator(system, [], velocities, stiffness_damping=beta)
    assert integ.dt == pytest.approx(0.9 * stable_step_limit(omega_max, beta=beta))
    assert integ.dt < 0.9 * 2.0 / omega_max / 2  # xi_max = beta omega_max / 2 > 3: the step is 3.4x shorter
    u0 = np.zeros(3 * system.n_nodes)
    u0[free] = 1e-9 * phi[:, mode] / np.abs(phi[:, mode]).max()
    integ.state.u[...] = u0.reshape(3, -1)
    integ.compute_forces(True)
    e0 = integ.ledger.tet_strain + integ.ledger.bond
    weights = phi[:, mode] * m[free]

    def q():
        return float(weights @ integ.state.u.ravel()[free])

    n_steps = int(5 * 2 * math.pi / omega / integ.dt)
    qs = np.array([q()] + [integ.step() or q() for _ in range(n_steps)])
    a = np.abs(qs)
    peaks = [i for i in range(1, a.size - 1) if a[i] >= a[i - 1] and a[i] > a[i + 1]]
    assert len(peaks) >= 9
    for i in (peaks[0], peaks[len(peaks) // 2], peaks[-1]):
        y0, y1, y2 = a[i - 1], a[i], a[i + 1]
        s = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        amplitude, t = y1 - 0.25 * (y0 - y2) * s, (i + s) * integ.dt
        assert amplitude / qs[0] == pytest.approx(math.exp(-xi * omega * t), rel=0.01), t
    assert math.exp(-xi * omega * peaks[-1] * integ.dt) < 0.6  # the decay measured is a real one
    # the ledger: the work booked is the energy the mode lost
    e = system.forces(integ.state.u, np.zeros_like(integ.state.f), True)
    left = integ.measure().kinetic + e.tet_strain + e.bond_recoverable
    assert integ.ledger.damping_stiffness == pytest.approx(e0 - left, rel=1e-4)


def test_stiffness_damping_at_the_undamped_step_blows_up():
    system = bar()
    _, velocities = clamped_bar_loads(system, traction=False)
    omega_max = stable_time_step(system).omega_max
    beta = 3.0 / omega_max  # xi_max = 1.5: the limit is 0.30 x 2 / omega_max
    integ = ExplicitIntegrator(system, [], velocities, 0.9 * 2.0 / omega_max, stiffness_damping=beta)
    rng = np.random.default_rng(0)
    integ.state.u[...] = 1e-9 * rng.standard_normal(integ.state.u.shape)
    integ.compute_forces(True)
    for _ in range(300):
        integ.step()
    assert not np.all(np.isfinite(integ.state.u)) or np.abs(integ.state.u).max() > 1e-3


def test_a_run_with_stiffness_damping_takes_the_reduced_step_and_says_so():
    plain = gf.Simulation.from_toml(ROD).check()
    beta = 2e-9
    damped = gf.Simulation.from_toml(ROD, {"model.stiffness_damping": beta}).check()
    omega_max = 2.0 / plain["dt_stable"]
    assert damped["dt_stable"] == pytest.approx(stable_step_limit(omega_max, beta=beta), rel=1e-9)
    assert damped["dt"] <= 0.9 * damped["dt_stable"] * (1 + 1e-12) < plain["dt"]
    assert "reduced from 2/omega_max" in damped["limited_by"] and "beta = 2e-09" in damped["limited_by"]


@pytest.mark.parametrize("kind, corotational", [("particles", False), ("particles", True), ("continuum", False),
                                                ("continuum", True), ("adaptive", False), ("adaptive", True)])
def test_stiffness_damping_force_is_minus_beta_k_v(kind, corotational):
    system = bar(corotational, kind)
    K = stiffness_matrix(system)
    beta = 1e-8
    integ = ExplicitIntegrator(system, [], [], 1e-9, stiffness_damping=beta)
    v = np.random.default_rng(1).standard_normal((3, system.n_nodes))
    integ.state.v[...] = v
    integ.state.f[...] = 0.0
    integ._damper.forces(integ)
    fd = integ._damper.fd["stiffness"][1]
    np.testing.assert_allclose(fd.ravel(), -beta * K @ v.ravel(), rtol=1e-10, atol=1e-10 * np.abs(fd).max())
    np.testing.assert_array_equal(integ.state.f, fd)


def test_co_rotated_stiffness_damping_does_not_damp_a_rigid_rotation():
    system = bar(corotational=True)
    angle = 0.5  # rad about x, through the origin
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    W = np.array([[0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # the rate: 1 rad/s about x
    X = system.reference
    integ = ExplicitIntegrator(system, [], [], 1e-9, stiffness_damping=1e-8)
    integ.state.u[...] = R @ X - X
    integ.state.v[...] = W @ R @ X
    integ.state.f[...] = 0.0
    integ._damper.forces(integ)
    fd = integ._damper.fd["stiffness"][1]
    small = -1e-8 * (stiffness_matrix(system) @ integ.state.v.ravel())  # the unrotated stiffness damps it
    assert np.abs(fd).max() < 1e-9 * np.abs(small).max()


# ----------------------------------------------------------------------------- kinetic damping
def test_kinetic_damping_zeroes_velocities_at_kinetic_energy_peaks():
    system = bar()
    tractions, velocities = clamped_bar_loads(system)
    integ = integrator(system, tractions, velocities, kinetic_damping=True)
    damper, led = integ._damper, integ.ledger
    free = damper.free
    ke = [dk.free_kinetic_energy(integ.state.v, system.mass, free)]
    resets = 0
    for _ in range(3000):
        removed_before = led.damping_kinetic
        integ.step()
        now = dk.free_kinetic_energy(integ.state.v, system.mass, free)
        if damper.resets > resets:  # a reset: the kinetic energy had just passed a peak
            resets = damper.resets
            removed = led.damping_kinetic - removed_before
            assert now == 0.0 and 0.0 < removed < ke[-1]
            assert len(ke) < 2 or ke[-1] >= ke[-2]  # ... the last energy kept was the peak
        else:
            assert now >= ke[-1]  # between resets the kinetic energy only rises
        ke.append(now)
    assert resets > 10
    assert led.damping == led.damping_kinetic > 0.0


@pytest.mark.parametrize("correction", [False, True])
def test_kinetic_damping_reaches_the_static_solution_and_the_ledger_closes(correction):
    system = bar()
    tractions, velocities = clamped_bar_loads(system)
    u_static = static_solution(system, tractions, velocities)
    integ = integrator(system, tractions, velocities, kinetic_damping=True, kinetic_damping_correction=correction)
    led = run_to(integ, 1.5e-3)
    assert np.abs(integ.state.u - u_static).max() / np.abs(u_static).max() < 1e-8
    assert abs(led.residual) < 1e-6 * led.external_work, (led.residual, led.external_work)
    assert led.damping_kinetic > 0.0 and integ._damper.resets > 0


@pytest.mark.parametrize("damping", [dict(kinetic_damping=True), dict(kinetic_damping=True, kinetic_damping_correction=True),
                                     dict(local_damping=0.5), dict(stiffness_damping=1e-8)])
def test_the_ledger_closes_with_a_velocity_driven_end(damping):
    """The far end pulled at a prescribed velocity: the constraint's work is booked with the
    step's own forces (kinetic damping's correction changes them only after the step's ledger)."""
    system = bar(corotational=True)
    loads = [VelocityLoad(BoxSelector((-1, -1, -1e-6), (1, 1, 1e-6)), (0.0, 0.0, 0.0), Constant(0.0)),
             VelocityLoad(BoxSelector((-1, -1, LENGTH - 1e-6), (1, 1, LENGTH + 1e-6)), (0.0, 0.0, 1.0),
                          SmoothRamp(0.1, 1e-4), components=(2,))]
    tractions, velocities = resolve_loads(system, loads)
    integ = integrator(system, tractions, velocities, **damping)
    led = run_to(integ, 6e-4, 6)
    assert abs(led.residual) < 1e-6 * led.external_work, (led.residual, led.external_work)
    assert led.damping > 0.0


# ----------------------------------------------------------------------------- inputs, runs, resume
@pytest.mark.parametrize("key, value, message", [
    ("local_damping", 1.5, "[model] local_damping = 1.5 is out of range: it must be < 1"),
    ("local_damping", -0.1, "[model] local_damping = -0.1 is out of range: it must be >= 0"),
    ("stiffness_damping", -1e-7, "[model] stiffness_damping = -1e-07 s is out of range: it must be >= 0"),
    ("kinetic_damping", "yes", "[model] kinetic_damping must be a boolean"),
])
def test_bad_damping_values_are_refused_in_one_line(key, value, message):
    with pytest.raises(InputError) as info:
        gf.Simulation.from_toml(ROD, {f"model.{key}": value})
    assert message in info.value.one_line() and "\n" not in info.value.one_line()


@pytest.mark.parametrize("model, message", [
    (dict(local_damping=1.5), "local_damping = 1.5 is out of range"),
    (dict(local_damping=-0.5), "local_damping = -0.5 is out of range"),
    (dict(stiffness_damping=-1.0), "stiffness_damping = -1 s is out of range"),
    (dict(kinetic_damping_correction=True), "needs kinetic_damping = True"),
])
def test_bad_damping_values_from_python_are_one_input_error(model, message):
    with pytest.raises(InputError, match=message) as info:
        gf.Simulation(gf.rod(n_tets=200), gf.Material(2789.0, 72.8e9, 0.33), time=gf.Time(end=1e-5),
                      model=gf.Model(**model))
    assert "\n" not in info.value.one_line()


DAMPED = ["time.end=3e-5", "output.field_interval=1e-5", "output.plots=false", "model.local_damping=0.5",
          "model.stiffness_damping=1e-9", "model.kinetic_damping=true", "model.kinetic_damping_correction=true"]


def test_a_damped_run_records_its_damping_and_resumes_bitwise(tmp_path):
    full = run_scenario(ROD, DAMPED, out=tmp_path / "full", progress=False, log=None)
    assert full["status"] == "finished"
    assert [s["name"] for s in full["stages"] if "damping" in s["name"]] == \
        ["stiffness_damping", "local_damping", "kinetic_damping"]
    assert all(not s["fusable"] and s["why_not"] for s in full["stages"] if "damping" in s["name"])
    work = full["damping"]["work_J"]
    assert work["local"] > 0 and work["stiffness"] > 0 and work["kinetic"] > 0 and work["mass"] == 0
    assert full["damping"]["kinetic_resets"] > 0
    assert full["stable_step"]["dt_undamped"] > full["dt_stable"]
    assert full["energy_balance_error"] < 1e-3
    res = gf.Results.open(tmp_path / "full")
    parts = res.series["damping_parts"]
    assert res.names["damping_parts"] == ["mass", "local", "stiffness", "kinetic"]
    np.testing.assert_allclose(parts.sum(axis=1), res.series["damping"], rtol=1e-12, atol=1e-30)

    stopped = run_scenario(ROD, DAMPED, out=tmp_path / "resumed", progress=False, log=None, stop_after_outputs=13)
    assert stopped["status"] == "stopped"
    resumed = run_scenario(resume=tmp_path / "resumed", progress=False, log=None)
    assert resumed["status"] == "finished" and resumed["resumed"]
    assert resumed["damping"] == full["damping"]
    with h5py.File(tmp_path / "full" / "results.h5") as fa, h5py.File(tmp_path / "resumed" / "results.h5") as fb:
        for key in fa["series"]:
            np.testing.assert_array_equal(fa["series"][key][...], fb["series"][key][...], err_msg=key)
