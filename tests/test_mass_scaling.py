"""[time] mass_scaling_dt: mass only where the step needs it, the share of nodes reported, and a
scaled DCB with an unbonded pre-crack in contact that keeps its energy balance (issue 17: the
pre-crack's contact, switching at the scaled mesh's highest frequencies, pumped energy in)."""
import numpy as np
import pytest

from gdem_fracture.api import Simulation
from gdem_fracture.loads.nodal import resolve_loads
from gdem_fracture.model_builder import build_model
from gdem_fracture.scenario import load_scenario
import gdem_fracture.stable_dt as sd
from helpers_scenarios import velocity_load
from helpers_systems import box_mesh, particles

# a steel DCB slab (3 mm arms, 1 mm tets, one layer through the width), pre-crack unbonded with
# contact on, opened by its arms' ends: 3132 tets. Scaled to 1.4e-8 s (about twice its step:
# 112 % mass on 97 % of the nodes) the unbonded faces chatter at the limit: before the contact
# margin the run went unstable at 0.14 ms (energy balance broken, bonds softening from the noise),
# as the full 3-D DCB of the issue did; with it the balance stays at 4e-7
_OPENING = '{ kind = "smooth_ramp", value = 0.5, duration = 0.0005 }'  # the arms' ends, opened
DCB = ("""
[scenario]
name = "scaled_steel_dcb"
[mesh]
generator = "dcb"
length = {length}
arm_thickness = 0.003
width = 0.003
crack_length = {crack}
layers_through_width = 1
element_size = 0.001
[material]
density = 7850.0
young_modulus = 2.1e11
poisson_ratio = 0.3
[model]
damping = 100.0
[bond]
law = "bilinear"
stiffness = { multiple_of_E = 50.0, per_length = 0.001 }
strength_normal = 400.0e6
strength_shear = 800.0e6
G_Ic = 20000.0
G_IIc = 80000.0
bk_eta = 2.0
unbonded = { group = "crack" }
[[bond.regions]]
name = "arms"
faces = { group = "interface" }
outside = true
parameters = { strength_normal = 1.6e9, strength_shear = 3.2e9, G_Ic = 80000.0, G_IIc = 320000.0 }
[failure]
criterion = "damage_reaches_one"
contact = true
""" + velocity_load("load_top", '{ group = "load_top" }', ["y"], (0.0, 1.0, 0.0), _OPENING)
       + velocity_load("load_bottom", '{ group = "load_bottom" }', ["y"], (0.0, -1.0, 0.0), _OPENING)
       + velocity_load("far_end", "{ box = { min = [{x0}, 0.0029, -1.0], max = [{x1}, 0.0031, 1.0] } }", ["x", "z"])
       + """
[time]
end = 2.0e-4
output_interval = 1.0e-5
mass_scaling_dt = 1.4e-8
[output]
plots = false
progress = false
""")




def _dcb(folder, length=0.065, crack=0.03):
    path = folder / f"scaled_steel_dcb_{length * 1e3:g}mm.toml"
    text = DCB.replace("{length}", repr(length)).replace("{crack}", repr(crack))
    path.write_text(text.replace("{x0}", repr(length - 1e-4)).replace("{x1}", repr(length + 1e-4)))
    return path


@pytest.fixture(scope="module")
def dcb_file(tmp_path_factory):
    return _dcb(tmp_path_factory.mktemp("dcb"))


def test_a_scaled_dcb_with_a_contact_pre_crack_keeps_its_energy_balance(dcb_file, tmp_path):
    res = Simulation.from_toml(dcb_file).run(out=tmp_path / "run", progress=False, log=lambda *a: None)
    s = res.summary
    assert s["status"] == "finished"
    assert s["energy_balance_error"] < 1e-3  # unstable at 0.14 ms before the contact margin; 4e-7 with it
    ms = s["mass_scaling"]
    assert ms["added_fraction"] > 1.0  # a real test of scaling: the mass more than doubled
    assert 0.9 < ms["nodes_scaled_fraction"] <= 1.0
    assert ms["nodes_scaled"] == round(ms["nodes_scaled_fraction"] * s["n_nodes"])
    assert ms["contact_nodes"] > 0 and ms["contact_nodes_scaled"] == ms["contact_nodes"]
    assert s["dt"] >= 0.99 * ms["dt_target"] and s["dt"] <= ms["dt_contact"]  # the step the margin was set for


def test_free_vibration_of_a_scaled_pre_cracked_dcb_does_not_gain_energy(tmp_path):
    """No loads: random velocities on a shorter slab, the pre-crack faces at zero gap chatter. The
    energy of the scaled system stays put (before the contact margin it grew 1000-fold in 3000 steps)."""
    from gdem_fracture.integrator import ExplicitIntegrator

    sc = load_scenario(_dcb(tmp_path, length=0.032, crack=0.024))
    system = build_model(sc).system
    sd.mass_scaling(system, sc.time.mass_scaling_dt, sc.time.safety_factor)
    dt = sc.time.safety_factor * sd.stable_time_step(system).dt_stable
    integ = ExplicitIntegrator(system, [], [], dt, energy_tolerance=np.inf)
    integ.state.v[:] = np.random.default_rng(1).standard_normal(integ.state.v.shape) * 1e-3

    def energy():
        led = integ.measure()
        return led.kinetic + led.tet_strain + led.bond + led.contact + led.dissipated

    integ.advance_to(300 * dt)  # past the start (the random field settles into the mesh's modes)
    e300 = energy()
    for _ in range(9):
        integ.advance_to(integ.state.time + 300 * dt)
        assert energy() < 1.05 * e300


def test_the_contact_nodes_get_the_margin_at_the_step_the_run_takes(dcb_file):
    sc = load_scenario(dcb_file)
    system = build_model(sc).system
    resolve_loads(system, sc.loads)
    m0 = system.mass.copy()
    info = sd.mass_scaling(system, sc.time.mass_scaling_dt, sc.time.safety_factor)
    dt = sc.time.safety_factor * sd.stable_time_step(system).dt_stable
    tet = sd._shared_row_sums(system, sd._tet_row_sums(system))
    rows = (tet + sd._bond_row_sums(system)[None, :]).max(axis=0)
    crow = sd._contact_rows(system)
    on = crow > 0
    assert np.count_nonzero(on) == info["contact_nodes"]
    s = dt ** 2 * rows / (4.0 * system.mass)
    rho = (crow / rows) * s / (1.0 - s)  # relative jump of the step's conserved energy at a switch
    assert rho[on].max() <= sd.CONTACT_KICK_MAX * (1 + 1e-9)
    # the other nodes: the Gershgorin target, no more
    off = ~on & (system.mass > m0)
    target = rows * (sc.time.mass_scaling_dt / sc.time.safety_factor) ** 2 / 4.0
    np.testing.assert_allclose(system.mass[off], target[off], rtol=1e-12)


def _graded_box():
    """A 4 x 2 x 2 box whose first column of cells is 5 x thinner: its nodes limit the step."""
    mesh = box_mesh((4, 2, 2))
    x = mesh.points[:, 0]
    h = 0.01
    mesh.points[:, 0] = np.where(x < 0.5 * h, x, x - 0.8 * h)  # x = h -> 0.2 h
    mesh.points[np.abs(x - h) < 1e-9, 0] = 0.2 * h
    return mesh


def test_mass_goes_only_to_the_nodes_that_hold_the_step_below_the_target():
    system = particles(_graded_box(), alpha=10.0)
    m0 = system.mass.copy()
    tet = sd._shared_row_sums(system, sd._tet_row_sums(system))
    rows = (tet + sd._bond_row_sums(system)[None, :]).max(axis=0)
    own_limit = 2.0 * np.sqrt(m0 / rows)  # each node's own Gershgorin step
    sf = 0.9
    dt_target = sf * np.quantile(own_limit, 0.3)  # 30 % of the nodes are below it
    before = sd.stable_time_step(system)
    info = sd.mass_scaling(system, dt_target, sf)
    need = own_limit < dt_target / sf
    assert 0.0 < need.mean() < 0.5
    np.testing.assert_array_equal(system.mass > m0, need)  # exactly those nodes, no other
    np.testing.assert_array_equal(system.mass[~need], m0[~need])
    assert info["nodes_scaled"] == int(need.sum())
    assert info["nodes_scaled_fraction"] == pytest.approx(need.mean())
    assert info["added_fraction"] == pytest.approx((system.mass.sum() - m0.sum()) / m0.sum())
    assert info["contact_nodes"] == 0 and info["dt_contact"] is None  # no pre-crack: no margin
    after = sd.stable_time_step(system)
    assert after.dt_gershgorin >= dt_target / sf * (1 - 1e-12)  # the target is reached, safely
    assert after.dt_stable > before.dt_stable


def test_a_target_the_mesh_already_meets_adds_nothing():
    system = particles(box_mesh((3, 2, 2)), alpha=10.0)
    m0 = system.mass.copy()
    info = sd.mass_scaling(system, 0.5 * sd.stable_time_step(system).dt_gershgorin, 0.9)
    assert info["nodes_scaled"] == 0 and info["added_mass_kg"] == 0.0 and info["nodes_scaled_fraction"] == 0.0
    np.testing.assert_array_equal(system.mass, m0)


def test_the_stable_step_is_recomputed_when_the_masses_change():
    system = particles(box_mesh((3, 2, 2)), alpha=10.0)
    a = sd.stable_time_step(system)
    assert sd.stable_time_step(system) == a  # the same masses: the same estimate
    system.mass *= 4.0
    b = sd.stable_time_step(system)
    assert b.dt_stable == pytest.approx(2.0 * a.dt_stable, rel=1e-4)
