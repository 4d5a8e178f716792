"""General contact among free surfaces ([contact], gdem_fracture/contact.py).

Two aluminium blocks (3 x 3 x 3 cells of 10 mm, 162 tets each) in one mesh, 0.1 mm apart along z,
the upper one shifted sideways by a fraction of a cell (its nodes land inside the lower block's
triangles), given opposite velocities with initial velocities: they collide and rebound, in the
continuum and the particle modes. Without [contact] they pass through each other.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gdem_fracture as gf
from gdem_fracture.errors import InputError
from gdem_fracture.kernels import contact as kc
from gdem_fracture.mesh.box import structured_box

ROOT = Path(__file__).resolve().parents[1]
A, N, GAP, OFFSET = 0.03, 3, 1.0e-4, (0.0031, 0.0022)
ALU = gf.Material(density=2789.0, young_modulus=72.8e9, poisson_ratio=0.0)
BOND = gf.Bond("linear_elastic", {"stiffness": {"multiple_of_E": 100.0, "per_length": 0.01}})
LOWER = gf.Box((-1.0, -1.0, -1.0), (1.0, 1.0, A + GAP / 2))
UPPER = gf.Box((-1.0, -1.0, A + GAP / 2), (1.0, 1.0, 1.0))


def two_blocks(offset=OFFSET):
    m1 = structured_box((N, N, N), (A, A, A), (0.0, 0.0, 0.0))
    m2 = structured_box((N, N, N), (A, A, A), (offset[0], offset[1], A + GAP))
    return np.vstack([m1.points, m2.points]), np.vstack([m1.tets, m2.tets + m1.points.shape[0]])


class LowerMomentum(gf.SeriesRecorder):
    """z momentum of the lower block (N s)."""
    name, units = "lower_momentum", "N s"

    def prepare(self, system):
        self.m = system.mass * (system.reference[2] < A + GAP / 2)
        return ()

    def sample(self, integ):
        return np.array(float(np.sum(self.m * integ.state.v[2])))


def collide(kind, contact=gf.Contact(), v_lower=5.0, v_upper=-5.0, end=4.0e-5, dt=None, offset=OFFSET):
    sim = gf.Simulation(
        mesh=two_blocks(offset), material=ALU, model=gf.Model(kind=kind), bond=BOND if kind == "particles" else None,
        time=gf.Time(end=end, output_interval=2.0e-6, dt=dt), contact=contact,
        initial=[gf.InitialVelocity((0.0, 0.0, v_lower), nodes=LOWER),
                 gf.InitialVelocity((0.0, 0.0, v_upper), nodes=UPPER)])
    sim.recorders = [LowerMomentum()]
    return sim.run(progress=False)


@pytest.mark.parametrize("kind", ["continuum", "particles"])
def test_two_blocks_collide_and_rebound(kind):
    res = collide(kind)
    s, series = res.summary, res.series
    ke0 = series["kinetic"][0]
    mass_v = 2789.0 * A ** 3 * 5.0  # one block's momentum (N s)
    # the total momentum stays zero to round-off; the lower block's is reversed (rebound)
    assert np.abs(series["momentum"]).max() < 1e-12 * mass_v
    p = series["lower_momentum"]
    assert p[0] == pytest.approx(mass_v, rel=1e-12)
    restitution = -p[-1] / p[0]
    assert restitution > 0.9, restitution  # seen: 0.933 continuum, 0.934 particles (the rest: vibration)
    # separated at the end, no energy left in contact; no energy created or lost beyond the step's error
    assert series["contact"][-1] == 0.0 and s["general_contact"]["active_pairs_last"] == 0
    assert series["contact"].max() > 0.2 * ke0  # the contact held a good part of the energy at its peak
    after = series["kinetic"][-1] + series["tet_strain"][-1] + series["bond"][-1]
    # seen: |after - KE0| 4.2e-3 KE0 continuum, 3.5e-5 KE0 particles (its dt is set by the stiff bonds);
    # the largest residual 6.6e-3 KE0 and 4.9e-5 KE0
    tol = 0.015 if kind == "continuum" else 5e-4
    assert abs(after - ke0) < tol * ke0, (after, ke0)
    assert np.abs(series["balance_residual"]).max() < tol * ke0
    assert s["initial_kinetic_J"] == pytest.approx(ke0)
    names = [st["name"] for st in s["stages"]]
    assert "general_contact" in names and not s["fused_step"]
    assert s["general_contact"]["max_penetration_rel"] < 0.01


@pytest.mark.parametrize("offset", [OFFSET, (0.0, 0.0)], ids=["shifted", "aligned"])
def test_energy_error_is_the_steps_discretisation_error(offset):
    """The continuum collision's residual shrinks as dt^2 (a smaller step, the same scene), also when
    the blocks' grids match (every node lands on a vertex or an edge of the other block's surface)."""
    r1 = collide("continuum", dt=2.5e-7, offset=offset)
    r2 = collide("continuum", dt=1.25e-7, offset=offset)
    e1 = np.abs(r1.series["balance_residual"]).max()
    e2 = np.abs(r2.series["balance_residual"]).max()
    # seen (KE 1.88 J): shifted 1.72e-3 J -> 4.3e-4 J, aligned 2.3e-3 J -> 5.6e-4 J
    assert e1 > 3.0 * e2 and e1 < 2e-3 * r1.series["kinetic"][0], (e1, e2)


class UpperMomentum(gf.SeriesRecorder):
    """(3,) momentum of the upper block (N s)."""
    name, units = "upper_momentum", "N s"

    def prepare(self, system):
        self.m = system.mass * (system.reference[2] > A + GAP / 2)
        return (3,)

    def sample(self, integ):
        return (self.m * integ.state.v).sum(axis=1)


def oblique(kind, friction, vx=20.0, vz=10.0, end=4.0e-5, dt=None):
    """The upper block thrown at the lower one (at rest) at (vx, 0, -vz) m/s, sliding over it."""
    sim = gf.Simulation(
        mesh=two_blocks(), material=ALU, model=gf.Model(kind=kind), bond=BOND if kind == "particles" else None,
        time=gf.Time(end=end, output_interval=2.0e-6, dt=dt), contact=gf.Contact(friction=friction),
        initial=[gf.InitialVelocity((vx, 0.0, -vz), nodes=UPPER)])
    sim.recorders = [UpperMomentum()]
    return sim.run(progress=False)


@pytest.mark.parametrize("kind", ["continuum", "particles"])
def test_a_block_sliding_over_another_takes_mu_times_the_normal_impulse(kind):
    """Coulomb: while the blocks slide, the tangential impulse is mu times the normal one; the
    energy the slip takes is the ledger's friction dissipation (the ledger closes)."""
    mu = 0.3
    res = oblique(kind, mu)
    s, series = res.summary, res.series
    p = series["upper_momentum"]
    jn, jt = p[-1, 2] - p[0, 2], p[-1, 0] - p[0, 0]
    assert jn > 0.5 * abs(p[0, 2])  # it bounced off (its -z momentum turned)
    assert jt < 0.0  # friction slows its sliding
    # seen: -jt / jn = 0.2993 continuum, 0.2996 particles (the spring's stick phase at the start)
    assert -jt / jn == pytest.approx(mu, rel=0.01), -jt / jn
    assert abs(p[-1, 0] / p[0, 0]) > 0.5  # still sliding when it leaves (so sliding throughout)
    assert np.abs(series["momentum"] - series["momentum"][0]).max() < 1e-12 * np.abs(p[0]).max()
    gc = s["general_contact"]
    ke0 = series["kinetic"][0]
    assert gc["friction"] == mu and gc["friction_dissipated_J"] > 0.05 * ke0
    # the slip's work is at most mu |J_n| times the initial sliding speed (the contact points slow
    # down: friction turns the blocks; seen 2.60 J against 4.19 J)
    m = 2789.0 * A ** 3
    assert gc["friction_dissipated_J"] < mu * jn * p[0, 0] / m
    # the ledger closes with it (without it the residual would be > 5 % of KE0)
    tol = 0.015 if kind == "continuum" else 5e-4
    assert np.abs(series["balance_residual"]).max() < tol * ke0
    assert series["contact"][-1] == pytest.approx(gc["friction_dissipated_J"] + gc["energy_lost_J"], rel=1e-9)


def test_a_high_friction_coefficient_makes_the_block_stick():
    """mu = 5 against a tangential speed of a fifth of the normal one: the tangential impulse stays
    far inside the Coulomb cone (the contact sticks, and the tangential springs give back what they
    took, as a rough elastic ball does), the ledger closes; mu = 0 takes nothing."""
    res = oblique("continuum", 5.0, vx=2.0)
    p = res.series["upper_momentum"]
    jn, jt = p[-1, 2] - p[0, 2], p[-1, 0] - p[0, 0]
    assert jn > 0.0 and abs(jt) < 0.1 * jn  # seen jt / jn = 0.0028 (mu jn would be 5 jn)
    ke0 = res.series["kinetic"][0]
    assert np.abs(res.series["balance_residual"]).max() < 0.015 * ke0
    free = oblique("continuum", 0.0, vx=2.0)
    assert free.summary["general_contact"]["friction_dissipated_J"] == 0.0
    # frictionless: only the tilt of the deformed faces' normals gives an x impulse (seen 0.08 of the
    # sticking one)
    assert abs(free.series["upper_momentum"][-1, 0] - free.series["upper_momentum"][0, 0]) < 0.2 * abs(jt)


@pytest.mark.parametrize("kind", ["continuum", "particles"])
def test_penetration_at_10_m_per_s_below_one_percent_of_the_tet_size(kind):
    res = collide(kind, v_lower=10.0, v_upper=0.0, end=3.0e-5, offset=(0.0, 0.0))
    gc = res.summary["general_contact"]
    assert gc["penalty_default"] and gc["penalty_multiple_of_E_per_h"] == pytest.approx(0.25)
    assert 0.0 < gc["max_penetration_rel"] < 0.01, gc  # seen 0.24 % continuum, 0.20 % particles


def test_without_contact_the_blocks_pass_through_each_other():
    res = collide("continuum", contact=None)
    p = res.series["lower_momentum"]
    assert res.summary["general_contact"] is None
    assert np.allclose(p, p[0], rtol=1e-12)  # no force between the blocks, ever
    assert np.all(res.series["contact"] == 0.0)
    # by the end the lower block's top has moved 0.2 mm up, through the upper block's bottom
    with_contact = collide("continuum").series["lower_momentum"]
    assert with_contact[-1] < 0.0 < p[-1]


def _brute(gc, u):
    return kc.brute_force_pairs(gc._ref, u, gc.snodes, gc.svert, gc.faces, gc.floc, gc.fvert, 2.0 * gc.skin)


@pytest.mark.parametrize("kind", ["continuum", "particles"])
def test_broad_phase_finds_the_brute_force_pairs(kind):
    rng = np.random.default_rng(7)
    sim = gf.Simulation(mesh=two_blocks(), material=ALU, model=gf.Model(kind=kind),
                        bond=BOND if kind == "particles" else None, time=gf.Time(end=1e-6),
                        contact=gf.Contact(skin=2.0e-3))
    system = sim.build().system
    gc = system.general_contact
    if kind == "particles":  # some bonds deleted: their faces join the free surface
        ft = system.assembly.face_table
        b = system.assembly.bonds
        gone = rng.choice(b.n, b.n // 4, replace=False)
        for side in (0, 1):
            ft.coef[b.faces[gone, side], b.tets[gone, side]] = 0.0
        n_before = gc.faces.shape[0]
        gc.surface_changed()
        assert gc.faces.shape[0] == n_before + 2 * gone.size
    u = rng.normal(0.0, 3.0e-3, (3, system.n_nodes))  # a random deformed configuration, 0.3 h
    gc._build(u)
    fast = np.stack([np.repeat(np.arange(gc.snodes.size), np.diff(gc.ptr)), gc.cand], axis=1)
    brute = _brute(gc, u)
    assert brute.shape[0] > 100
    assert np.array_equal(fast, brute)  # the same pairs, in the same (node-major) order
    assert gc.cell >= 4.0 * gc.skin


def test_contact_forces_conserve_momentum_and_match_the_energy_gradient():
    """Pairs begun 2 um deep, then the upper block 20 um into the lower one (a random configuration
    around it): sum of forces 0, f = -dE/du on the penetrating nodes (the pairs' history fixed)."""
    sim = gf.Simulation(mesh=two_blocks(), material=ALU, model=gf.Model(kind="continuum"), time=gf.Time(end=1e-6),
                        contact=gf.Contact())
    system = sim.build().system
    gc = system.general_contact
    rng = np.random.default_rng(3)
    upper = system.reference[2] > A + GAP / 2
    u0 = np.zeros((3, system.n_nodes))
    u0[2, upper] -= GAP + 2.0e-6
    f = np.zeros_like(u0)
    assert gc.forces(u0, f) == 0.0 and not f.any()  # pairs begin with no force and no energy
    begun = int((gc._pairs[0][0] >= 0).sum())
    assert begun > 10 and gc.active == 0 and gc.summary()["max_onset_depth_m"] == pytest.approx(2.0e-6, rel=1e-6)
    u = u0 + rng.normal(0.0, 1.0e-6, (3, system.n_nodes))
    u[2, upper] -= 1.8e-5
    f = np.zeros_like(u)
    e = gc.peek(u, f)
    assert gc.active == 0  # peek moves nothing on
    f2 = np.zeros_like(u)
    assert gc.forces(u, f2) == e and np.array_equal(f, f2)  # the same forces as the step's
    assert gc.active > 10 and e > 0.0 and gc.lost == 0.0
    # evaluating again at the same u with the history the first evaluation left: the same forces
    f3 = np.zeros_like(u)
    assert gc.forces(u, f3) == e and np.array_equal(f, f3) and gc.lost == 0.0
    assert np.abs(f.sum(axis=1)).max() < 1e-10 * np.abs(f).max()
    node = gc.snodes[np.argmax(np.abs(f[2, gc.snodes]))]
    h = 1e-9
    for c in range(3):
        up, dn = u.copy(), u.copy()
        up[c, node] += h
        dn[c, node] -= h
        de = (gc.peek(up, np.zeros_like(u)) - gc.peek(dn, np.zeros_like(u))) / (2 * h)
        assert f[c, node] == pytest.approx(-de, rel=1e-4, abs=1e-6 * np.abs(f).max())
    # energy: 1/2 k (g - g0)^2 per pair, g0 the 2 um it began at (to the random part)
    assert e == pytest.approx(0.5 * gc.ka[gc._pairs[0][0] >= 0].sum() * 1.8e-5 ** 2, rel=0.2)


def test_a_pair_that_ends_at_depth_counts_its_energy_as_lost():
    """The upper block pulled sideways off the lower one while pressed into it: the pairs of the
    nodes that leave the lower block's top end; the potential they held is the contact's loss,
    and the ledger's contact energy (potential + lost) does not jump."""
    sim = gf.Simulation(mesh=two_blocks((0.0, 0.0)), material=ALU, model=gf.Model(kind="continuum"),
                        time=gf.Time(end=1e-6), contact=gf.Contact())
    system = sim.build().system
    gc = system.general_contact
    upper = system.reference[2] > A + GAP / 2
    u = np.zeros((3, system.n_nodes))
    u[2, upper] -= GAP + 1.0e-6
    gc.forces(u, np.zeros_like(u))  # pairs begin 1 um deep
    u[2, upper] -= 4.0e-6
    held = gc.forces(u, np.zeros_like(u))
    assert held > 0.0 and gc.lost == 0.0
    u[0, upper] += 0.6 * A  # a rigid slide: 60 % of the upper block's nodes now off the lower top
    total = gc.forces(u, np.zeros_like(u))
    assert 0.0 < gc.lost < held and gc.energy < held
    assert total == pytest.approx(gc.energy + gc.lost, rel=1e-15)
    # a flat face slid over another keeps the penetration of the pairs that stay: nothing else lost
    assert total == pytest.approx(held, rel=1e-9)


def test_contact_shortens_the_stable_step_by_its_stiffness():
    from gdem_fracture.stable_dt import stable_time_step

    base = dict(mesh=two_blocks(), material=ALU, model=gf.Model(kind="continuum"), time=gf.Time(end=1e-6))
    dt0 = stable_time_step(gf.Simulation(**base).build().system).dt_stable
    dt_soft = stable_time_step(gf.Simulation(**base, contact=gf.Contact()).build().system).dt_stable
    dt_stiff = stable_time_step(gf.Simulation(**base, contact=gf.Contact(
        penalty={"multiple_of_E": 20.0, "per_length": 0.012})).build().system).dt_stable
    assert dt_stiff < dt_soft < dt0
    assert dt_soft > 0.7 * dt0  # the default penalty costs little of the step


@pytest.mark.parametrize("contact, expect", [
    (gf.Contact(penalty=-1.0), "contact penalty must be a finite number > 0 in N/m^3"),
    (gf.Contact(skin=0.0), "contact skin must be a finite number > 0 in m"),
    (gf.Contact(friction=-0.3), "contact friction must be a finite number >= 0"),
    (gf.Contact(penalty={"multiple_of_E": 1.0}), "contact penalty table must have the keys"),
    ("yes", "contact must be a gdem_fracture.Contact"),
])
def test_bad_contact_from_python_is_one_input_error(contact, expect):
    with pytest.raises(InputError) as err:
        gf.Simulation(mesh=two_blocks(), material=ALU, model=gf.Model(kind="continuum"), time=gf.Time(end=1e-6),
                      contact=contact)
    assert expect in err.value.one_line() and "\n" not in err.value.one_line()


@pytest.mark.parametrize("section, expect", [
    ({"penalty": -1.0}, "[contact] penalty = -1 N/m^3 is out of range: it must be > 0"),
    ({"penalty": "stiff"}, "[contact] penalty must be a number in N/m^3"),
    ({"penalty": {"multiple_of_E": 1.0, "per_lenght": 1e-3}}, "unknown key 'per_lenght'"),
    ({"skin": -1e-4}, "[contact] skin = -0.0001 m is out of range: it must be > 0"),
    ({"friction": -0.4}, "[contact] friction = -0.4 is out of range: it must be >= 0"),
    ({"penalti": 1e15}, "unknown key 'penalti' in [contact]; did you mean 'penalty'?"),
])
def test_bad_contact_section_is_one_line(section, expect):
    import tomllib

    from gdem_fracture.error_catalogue import DEFAULT_SCENARIO
    from gdem_fracture.scenario.loader import parse_scenario

    doc = tomllib.loads(DEFAULT_SCENARIO.read_text())
    doc["contact"] = section
    with pytest.raises(InputError) as err:
        parse_scenario(doc, DEFAULT_SCENARIO.parent)
    assert expect in err.value.one_line(), err.value.one_line()


def test_contact_section_reads_also_in_adaptive_mode():
    import tomllib

    from gdem_fracture.error_catalogue import DEFAULT_SCENARIO
    from gdem_fracture.scenario.loader import parse_scenario

    doc = tomllib.loads(DEFAULT_SCENARIO.read_text())
    doc["contact"] = {"penalty": {"multiple_of_E": 2.0, "per_length": 1e-3}, "skin": 2e-4}
    sc = parse_scenario(doc, DEFAULT_SCENARIO.parent)
    assert sc.contact.penalty == pytest.approx(2.0 * sc.material.young_modulus / 1e-3) and sc.contact.skin == 2e-4
    doc["contact"] = {}
    assert parse_scenario(doc, DEFAULT_SCENARIO.parent).contact == gf.Contact()
    adaptive = DEFAULT_SCENARIO.parent / "petersson_beam_adaptive_coarse.toml"
    doc = tomllib.loads(adaptive.read_text())
    doc["contact"] = {"friction": 0.2}
    sc = parse_scenario(doc, adaptive.parent)
    assert sc.model.kind == "adaptive" and sc.contact.friction == 0.2


# ----------------------------------------------------------------------------- adaptive mode
# strong enough not to crack at 2 m/s (the wave's stress is about rho c v = 28 MPa), soft enough in
# contact (penalty ~ E / h) that the faces leave the tets' step alone
CAMACHO = gf.Bond("camacho_ortiz", {"sigma_c": 8.0e7, "G_c": 1.0e5, "penalty": 7.0e12})


def test_adaptive_blocks_collide_as_the_continuum_ones_when_nothing_cracks():
    """Faces that do not crack: the adaptive run is the continuum's at the same step (shared nodes)
    and its general contact has the same pairs: the series agree to round-off."""
    sim = gf.Simulation(
        mesh=two_blocks(), material=ALU, model=gf.Model(kind="adaptive"), bond=CAMACHO,
        time=gf.Time(end=6.0e-5, output_interval=2.0e-6), contact=gf.Contact(),
        initial=[gf.InitialVelocity((0.0, 0.0, 2.0), nodes=LOWER), gf.InitialVelocity((0.0, 0.0, -2.0), nodes=UPPER)])
    sim.recorders = [LowerMomentum()]
    res = sim.run(progress=False)
    assert res.summary["adaptive"]["inserted_faces"] == 0
    cont = collide("continuum", v_lower=2.0, v_upper=-2.0, end=6.0e-5, dt=res.summary["dt"])
    assert cont.series["contact"].max() > 0.1 * cont.series["kinetic"][0]  # they did collide
    for key in ("kinetic", "tet_strain", "contact", "lower_momentum"):
        a, b = cont.series[key], res.series[key]
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max(), key
    assert res.summary["general_contact"]["max_penetration_m"] == pytest.approx(
        cont.summary["general_contact"]["max_penetration_m"], rel=1e-9)


def test_adaptive_blocks_crack_and_their_fragments_keep_apart():
    """Weak faces (sigma_c 20 MPa): the collision breaks the blocks into pieces, vertices split, and
    the new surfaces join general contact; a pair of a split node is shared by its copies: the
    ledger closes, momentum is conserved (seen at 20 m/s: 507 faces inserted, 1071 splits, residual
    5.4e-3 of KE0, 0.018 J lost by the contact of 30 J; with the pairs of split nodes ended instead
    of shared, 10 J were lost; with the pairs left on one copy, the residual was 1.6e-2)."""
    weak = gf.Bond("camacho_ortiz", {"sigma_c": 2.0e7, "G_c": 20.0, "penalty": 1.0e15})
    sim = gf.Simulation(
        mesh=two_blocks(), material=ALU, model=gf.Model(kind="adaptive"), bond=weak,
        time=gf.Time(end=4.0e-5, output_interval=2.0e-6), contact=gf.Contact(),
        initial=[gf.InitialVelocity((0.0, 0.0, 20.0), nodes=LOWER), gf.InitialVelocity((0.0, 0.0, -20.0), nodes=UPPER)])
    res = sim.run(progress=False)
    s, series = res.summary, res.series
    assert s["status"] == "finished"
    ad, gc = s["adaptive"], s["general_contact"]
    assert ad["inserted_faces"] > 10 and ad["node_splits"] > 0, ad
    assert gc["surface_faces"] > 2 * 108  # the blocks' outer faces (2 x 6 x 9 x 2) and the cracks' sides
    ke0 = series["kinetic"][0]
    assert np.abs(series["balance_residual"]).max() < 0.01 * ke0
    assert np.abs(series["momentum"]).max() < 1e-9 * 2789.0 * A ** 3 * 20.0
    assert gc["energy_lost_J"] < 0.005 * ke0 and gc["pairs_dropped"] == 0




def test_adaptive_run_with_contact_resumes_bitwise(tmp_path):
    """The coarse adaptive Petersson beam with [contact] (friction 0.2): stopped after its first
    faces were inserted and their vertices split (9.3 ms), resumed: the free surface is rebuilt on
    the restored topology and the run goes on bit for bit."""
    from gdem_fracture.run import run_scenario

    scenario = ROOT / "scenarios" / "petersson_beam_adaptive_coarse.toml"
    sets = ["contact.friction=0.2", "time.end=0.0099", "output.plots=false", "output.field_interval=0"]
    full = gf.Simulation.from_toml(scenario, sets).run(progress=False, out=tmp_path / "full")
    cut = gf.Simulation.from_toml(scenario, sets).run(progress=False, out=tmp_path / "cut", stop_after_outputs=192)
    assert cut.summary["status"] == "stopped" and cut.summary["adaptive"]["node_splits"] > 0
    again = run_scenario(resume=tmp_path / "cut", progress=False, log=lambda *a: None)
    assert again["status"] == "finished" and again["general_contact"]["surface_faces"] > 0
    res = gf.Results.open(tmp_path / "cut")
    for key in ("kinetic", "tet_strain", "bond", "contact", "balance_residual"):
        np.testing.assert_array_equal(full.series[key], res.series[key], err_msg=key)
    np.testing.assert_array_equal(full.series["reactions"], res.series["reactions"])
    assert again["general_contact"]["surface_faces"] == full.summary["general_contact"]["surface_faces"]
