"""Initial conditions ([[initial]], gdem_fracture.initial): an initial velocity field applied once
at t = 0 to every node of every mode, counted by the energy ledger (``initial_kinetic``), never
re-applied on a resume; the loader's and the API's one-line errors.

Runs are small (6 to 60 tets) and short: the whole file takes a few seconds once the kernels
are compiled.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import gdem_fracture as gf
from gdem_fracture import cli
from gdem_fracture.errors import InputError
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.scenario.loader import parse_scenario
from gdem_fracture.scene import InitialRigidMotion, InitialVelocity, InitialVelocityField

ALU = gf.Material(density=2700.0, young_modulus=70.0e9, poisson_ratio=0.3)
QUIET = gf.Output(plots=False, progress=False, checkpoint_interval=0.0)


def _cube(n: int = 1, size: float = 0.1):
    """A cube of side ``size`` (m) centred at the origin, n^3 cells of 6 tets: (points, tets)."""
    m = structured_box((n, n, n), (size,) * 3, (-size / 2,) * 3)
    return m.points, m.tets


class NodeVelocity(gf.SeriesRecorder):
    """The velocity of every node (n_nodes, 3) at each output step."""

    name, units = "node_velocity", "m/s"

    def prepare(self, system):
        return (system.n_nodes, 3)

    def sample(self, integ):
        return np.ascontiguousarray(integ.state.v.T)


class PieceKinetic(gf.SeriesRecorder):
    """Kinetic energy of the tets' centroid motion, sum_t M_t |v_centroid,t|^2 / 2 (J): the pieces
    of an unbonded body, each a free tet whose centroid moves at a constant velocity."""

    name, units = "piece_kinetic", "J"

    def prepare(self, system):
        self.cells = np.asarray(system.cells)
        self.m_corner = system.mass[self.cells]  # (T, 4)
        return ()

    def sample(self, integ):
        v = integ.state.v[:, self.cells]  # (3, T, 4)
        mt = self.m_corner.sum(axis=1)
        vc = (v * self.m_corner[None]).sum(axis=2) / mt[None]
        return np.array(0.5 * np.sum(mt * np.sum(vc * vc, axis=0)))


# ----------------------------------------------------------------------------- a free spinning body
OMEGA = 35.0  # rad/s: the cube's corners (0.08 m from the axis) at 2.9 m/s, 1/2000 of the wave speed,
# so the centrifugal strain energy ~ (omega r / c)^2 KE stays below 1e-6 KE; 10 revolutions are
# 1.8 s simulated, 180k to 260k steps at the stable step (~7e-6 to 1e-5 s)
AXIS = np.ones(3) / np.sqrt(3.0)  # the cube's body diagonal: a principal axis of its lumped masses (all
# 6 tets of the Kuhn split share the diagonal, whose end nodes are heavier: the lumped inertia is not
# isotropic, and a spin about z would precess, as a free asymmetric top does)


def _inertia(system):
    """Inertia tensor (kg m^2) of the lumped nodal masses about the origin (the cube's centre)."""
    x, m = system.reference, system.mass
    return np.sum(m * np.sum(x * x, axis=0)) * np.eye(3) - (m * x) @ x.T


@pytest.mark.parametrize("kind", ["continuum", "particles"])
def test_a_free_cube_given_a_rigid_rotation_spins_10_revolutions_with_constant_kinetic_energy(kind):
    period = 2.0 * np.pi / OMEGA
    omega = OMEGA * AXIS
    sim = gf.Simulation(_cube(), ALU, model=gf.Model(kind=kind),
                        bond=gf.Bond("linear_elastic", {"stiffness": {"multiple_of_E": 1.0, "per_length": 0.1}}),
                        time=gf.Time(end=10 * period, output_interval=period / 20), output=QUIET,
                        initial=[gf.InitialRigidMotion(tuple(omega))])
    sim.recorders = [NodeVelocity()]
    res = sim.run(progress=False)
    s = res.series
    system = sim.build().system
    inertia = _inertia(system)
    assert np.allclose(inertia @ AXIS, (AXIS @ inertia @ AXIS) * AXIS, rtol=1e-12, atol=0)  # principal
    ke_exact = 0.5 * float(omega @ inertia @ omega)
    assert res.status == "finished" and res.summary["t_end"] >= 10 * period * (1 - 1e-9)
    assert s["kinetic"][0] == pytest.approx(ke_exact, rel=1e-12)
    assert res.summary["initial_kinetic_J"] == pytest.approx(ke_exact, rel=1e-12)
    ke_rel = np.max(np.abs(s["kinetic"] / ke_exact - 1.0))
    strain = np.max(s["tet_strain"] + s["bond"]) / ke_exact
    assert ke_rel < 1e-4, ke_rel
    assert strain < 1e-6, strain
    assert np.max(np.abs(s["momentum"])) < 1e-12 * np.sqrt(2.0 * ke_exact * system.mass.sum())
    assert res.summary["energy_balance_error"] < 1e-6
    # it did turn, about its axis: at every record the velocities are the initial ones turned by
    # omega t about the axis (Rodrigues), and after 10 revolutions they are back where they started
    v = s["node_velocity"]  # (n_out, n_nodes, 3)
    speed = np.sqrt(2.0 * ke_exact / system.mass.sum())
    k = np.array([[0, -AXIS[2], AXIS[1]], [AXIS[2], 0, -AXIS[0]], [-AXIS[1], AXIS[0], 0]])
    errors = []
    for t, vk in zip(s["time"], v):
        a = OMEGA * t
        rot = np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)
        errors.append(np.max(np.abs(vk - v[0] @ rot.T)) / speed)
    turn_err = max(errors)
    assert turn_err < 1e-3, turn_err
    print(f"{kind}: {res.summary['n_steps']} steps, KE {ke_exact:.4g} J, max |KE/KE0 - 1| = {ke_rel:.2e}, "
          f"max strain/KE0 = {strain:.2e}, balance {res.summary['energy_balance_error']:.2e}, "
          f"velocities off the rigid turn by {turn_err:.1e} of the rms speed")


# ----------------------------------------------------------------------------- an unbonded bar expanding
def test_an_unbonded_bar_given_a_uniform_expansion_has_the_analytic_momentum_and_kinetic_energy():
    """v = eps_dot x on a particle bar whose interior faces all have no bond: every tet is a free
    body, so the momentum sum m v = eps_dot M x_centroid and the kinetic energy of the pieces'
    motion stay what they started with; the kinetic energy of the nodes starts at
    sum m_i |B x_i|^2 / 2 (the lumped-mass form of rho |B x|^2 / 2 over the bar's volume) and only
    trades with the tets' own strain energy (each tet is stretched by the field it is given)."""
    a, length, eps_dot = 0.02, 0.2, 10.0
    bar = structured_box((1, 1, 10), (a, a, length), (-a / 2, -a / 2, 0.0))
    # safety factor 0.3: the field stretches every tet, so ~2 % of the energy sits in the tets' own
    # (highest) modes, where velocity Verlet's measured energy exceeds its conserved one by up to
    # (omega dt / 2)^2 of their strain energy (0.3 % of KE0 at 0.9 x the limit, 0.03 % at 0.3 x)
    sim = gf.Simulation((bar.points, bar.tets), ALU, output=QUIET,
                        time=gf.Time(end=1.0e-3, output_interval=1.0e-5, safety_factor=0.3),
                        bond=gf.Bond("linear_elastic", {"stiffness": 1.0e13},
                                     unbonded=gf.Box((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))),
                        initial=[gf.InitialVelocityField(((eps_dot, 0, 0), (0, eps_dot, 0), (0, 0, eps_dot)))],
                        recorders=[PieceKinetic()])
    res = sim.run(progress=False)
    s = res.series
    system = sim.build().system
    assert res.summary["n_bonds_unbonded"] == system.n_bonds > 0
    m, x = system.mass, system.reference
    mass = float(m.sum())
    assert mass == pytest.approx(ALU.density * a * a * length, rel=1e-12)
    # momentum: eps_dot M x_c, x_c = (0, 0, L/2)
    p_exact = np.array([0.0, 0.0, eps_dot * mass * length / 2])
    p_err = np.max(np.abs(s["momentum"] - p_exact)) / p_exact[2]
    assert p_err < 1e-12, p_err
    # kinetic energy: exactly sum m_i |B x_i|^2 / 2, and the closed form of the volume integral
    # rho eps_dot^2 / 2 (a^3 a L / 12 x 2 + a^2 L^3 / 3) within the lumped-mass quadrature's O(h^2)
    ke_nodes = 0.5 * eps_dot ** 2 * float(np.sum(m * np.sum(x * x, axis=0)))
    ke_volume = 0.5 * ALU.density * eps_dot ** 2 * (2 * a ** 4 * length / 12 + a * a * length ** 3 / 3)
    assert s["kinetic"][0] == pytest.approx(ke_nodes, rel=1e-12)
    assert res.summary["initial_kinetic_J"] == pytest.approx(ke_nodes, rel=1e-12)
    quad = ke_nodes / ke_volume - 1.0
    assert 0.0 < quad < 0.02, quad  # the vertex rule over-integrates |x|^2; h = a: (a / L)^2 scale
    # the pieces' (tets' centroid) kinetic energy is constant; the nodes' only trades with tet strain
    pieces = s["piece_kinetic"]
    pieces_drift = np.max(np.abs(pieces / pieces[0] - 1.0))
    assert pieces_drift < 1e-12, pieces_drift
    assert np.all(s["kinetic"] >= pieces * (1 - 1e-12)) and np.all(s["kinetic"] <= ke_nodes * (1 + 1e-9))
    total = s["kinetic"] + s["tet_strain"]
    total_drift = np.max(np.abs(total / ke_nodes - 1.0))
    assert total_drift < 1e-3, total_drift
    assert np.max(np.abs(s["bond"])) == 0.0
    print(f"momentum err {p_err:.1e}, KE0 {ke_nodes:.6g} J vs volume integral {ke_volume:.6g} J ({quad:.2e}), "
          f"pieces' KE drift {pieces_drift:.1e}, KE range {s['kinetic'].min() / ke_nodes:.6f}..1, "
          f"KE + strain drift {total_drift:.1e}")


# ----------------------------------------------------------------------------- the ledger, through gdem run
def _write_vtu(path, points, tets):
    import meshio

    meshio.write(str(path), meshio.Mesh(points, [("tetra", tets)]))


SCENARIO = """
[scenario]
name = "initial_ledger"
[mesh]
generator = "file"
file = "bar.vtu"
[material]
density = 2700.0
young_modulus = 70.0e9
poisson_ratio = 0.3
[model]
kind = "{kind}"
damping = {damping}
[bond]
law = "linear_elastic"
stiffness = {{ multiple_of_E = 2.0, per_length = 0.02 }}
[[loads]]
name = "held end"
kind = "velocity"
nodes = {{ box = {{ min = [-1.0, -1.0, -1.0e-6], max = [1.0, 1.0, 1.0e-6] }} }}
direction = [0.0, 0.0, 0.0]
time_function = {{ kind = "constant", value = 0.0 }}
[[initial]]
kind = "constant"
velocity = [0.0, 0.0, 1.5]
[[initial]]
name = "shear"
kind = "linear"
gradient = [[0.0, 0.0, 20.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
[[initial]]
name = "spin of the tip"
kind = "rigid"
nodes = {{ box = {{ min = [-1.0, -1.0, 0.06], max = [1.0, 1.0, 1.0] }} }}
angular_velocity = [0.0, 0.0, 30.0]
center = [0.0, 0.0, 0.1]
[time]
end = 2.0e-4
output_interval = 2.0e-6
[output]
plots = false
progress = false
"""


def _expected_initial(system):
    """The summed initial velocity of SCENARIO on the system's nodes, the held end at rest."""
    x = system.reference
    v = np.zeros_like(x)
    v[2] += 1.5
    v[0] += 20.0 * x[2]
    tip = x[2] >= 0.06 - 1e-9
    r = x[:, tip] - np.array([[0.0], [0.0], [0.1]])
    v[:, tip] += np.cross([0.0, 0.0, 30.0], r, axis=0)
    v[:, np.abs(x[2]) <= 1e-6] = 0.0
    return v


@pytest.mark.parametrize("kind, damping", [("particles", 0.0), ("continuum", 0.0), ("continuum", 2000.0)])
def test_gdem_run_applies_the_initial_velocities_and_the_ledger_balances(tmp_path, kind, damping):
    bar = structured_box((1, 1, 5), (0.02, 0.02, 0.1), (-0.01, -0.01, 0.0))
    _write_vtu(tmp_path / "bar.vtu", bar.points, bar.tets)
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(kind=kind, damping=damping))
    out = tmp_path / "out"
    # safety factor 0.1: the held end and the spun tip start next to nodes at other velocities, so
    # the tets' highest modes are excited, and velocity Verlet's measured energy differs from the
    # energy it conserves by (omega dt / 2)^2 of theirs: a residual of ~2e-3 of KE0 at 0.9 x the
    # stable step, ~2e-4 at 0.3, ~3e-5 to 1e-4 at 0.1 (it converges as dt^2; without the ledger's
    # initial_kinetic the residual would be KE0 itself, whatever the step)
    assert cli.main(["run", str(path), "--out", str(out), "--no-progress", "--set", "time.safety_factor=0.1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    res = gf.Results.open(out)
    system = gf.Simulation.from_toml(path).build().system
    v = _expected_initial(system)
    ke = 0.5 * float(np.sum(system.mass * np.sum(v * v, axis=0)))
    assert summary["initial_kinetic_J"] == pytest.approx(ke, rel=1e-12)
    assert res.series["kinetic"][0] == pytest.approx(ke, rel=1e-12)
    p0 = (system.mass * v).sum(axis=1)
    assert np.max(np.abs(res.series["momentum"][0] - p0)) < 1e-12 * float(np.sum(system.mass * np.abs(v)))
    led = summary["energy_ledger_J"]
    assert summary["energy_balance_error"] < 3e-4, summary["energy_balance_error"]
    assert abs(res.series["balance_residual"][0]) < 1e-12 * ke
    if damping:
        assert led["damping"] > 0.1 * ke  # the damping took a good part of it: still balanced
    print(f"{kind} damping {damping}: KE0 {ke:.6g} J, balance error {summary['energy_balance_error']:.2e}, "
          f"final ledger {led}")


def test_prescribed_velocities_keep_their_value_and_the_other_components_take_the_initial_one():
    """From Python: a velocity load's components keep the load's value at t = 0 (here z of the
    pushed end) while its other components take the initial velocity (entries summed); the ledger
    books the kinetic energy the initial velocities add, the load's own is its work."""
    bar = structured_box((1, 1, 5), (0.02, 0.02, 0.1), (-0.01, -0.01, 0.0))
    end = gf.Box((-1.0, -1.0, -1.0e-6), (1.0, 1.0, 1.0e-6))
    sim = gf.Simulation((bar.points, bar.tets), ALU, model=gf.Model(kind="continuum"),
                        loads=[gf.Velocity(end, (0.0, 0.0, -0.7), gf.Constant(1.0), components=(2,), name="push")],
                        initial=[gf.InitialVelocity((0.3, 0.0, 1.5)),
                                 gf.InitialRigidMotion((0.0, 0.0, 30.0), center=(0.0, 0.0, 0.1))],
                        time=gf.Time(end=2.0e-5, output_interval=2.0e-6, safety_factor=0.1), output=QUIET)
    sim.recorders = [NodeVelocity()]
    res = sim.run(progress=False)
    system = sim.build().system
    x = system.reference
    v0 = res.series["node_velocity"][0].T  # (3, n) at t = 0
    expected = np.array([0.3, 0.0, 1.5])[:, None] + np.cross([0.0, 0.0, 30.0], x - [[0.0], [0.0], [0.1]], axis=0)
    held = np.abs(x[2]) <= 1e-6
    expected[2, held] = -0.7
    assert np.allclose(v0, expected, rtol=0, atol=1e-14)
    free_ke = 0.5 * float(np.sum(system.mass * np.sum(expected * expected, axis=0)))
    pushed_ke = 0.5 * 0.49 * float(system.mass[held].sum())
    assert res.summary["initial_kinetic_J"] == pytest.approx(free_ke - pushed_ke, rel=1e-12)
    assert res.series["balance_residual"][0] == pytest.approx(0.0, abs=1e-12 * free_ke)
    assert res.summary["energy_balance_error"] < 3e-4, res.summary["energy_balance_error"]
    print(f"KE0 {free_ke:.4g} J (the load's {pushed_ke:.3g} J), balance error {res.summary['energy_balance_error']:.2e}")


# ----------------------------------------------------------------------------- every mode
BONDS = {"particles": gf.Bond("linear_elastic", {"stiffness": {"multiple_of_E": 1.0, "per_length": 0.05}}),
         "continuum": None,
         "adaptive": gf.Bond("camacho_ortiz", dict(sigma_c=3.0e6, G_c=50.0, beta=1.0, penalty=6.0e12))}


@pytest.mark.parametrize("kind", ["particles", "continuum", "adaptive"])
def test_every_node_of_every_mode_starts_with_the_field_at_its_reference_position(kind):
    """A translation plus a slow spin (entries summed) on a 48-tet cube: each node (every particle
    copy of a vertex, the shared nodes of continuum and adaptive mode) starts with the field at its
    reference position; the momentum M v stays; nothing cracks; the ledger balances."""
    omega, v = np.array([3.0, -2.0, 5.0]), np.array([0.4, 0.0, -1.2])
    sim = gf.Simulation(_cube(2), ALU, model=gf.Model(kind=kind), bond=BONDS[kind], output=QUIET,
                        time=gf.Time(end=1.0e-4, output_interval=5.0e-6),
                        initial=[gf.InitialVelocity(tuple(v)), gf.InitialRigidMotion(tuple(omega))])
    sim.recorders = [NodeVelocity()]
    res = sim.run(progress=False)
    system = sim.build().system
    x, m = system.reference, system.mass
    expected = v[:, None] + np.cross(omega, x, axis=0)
    assert np.allclose(res.series["node_velocity"][0].T, expected, rtol=0, atol=1e-14)
    ke = 0.5 * float(np.sum(m * np.sum(expected ** 2, axis=0)))
    assert res.summary["initial_kinetic_J"] == pytest.approx(ke, rel=1e-12)
    p = res.series["momentum"]
    assert np.max(np.abs(p - m.sum() * v)) < 1e-12 * m.sum() * np.linalg.norm(v)
    assert res.summary["n_bonds_deleted"] == 0
    if kind == "adaptive":
        assert res.summary["adaptive"]["inserted_faces"] == 0 and res.summary["adaptive"]["node_splits"] == 0
    assert res.summary["energy_balance_error"] < 1e-5, res.summary["energy_balance_error"]
    print(f"{kind}: {system.n_nodes} nodes, KE0 {ke:.4g} J, balance error {res.summary['energy_balance_error']:.2e}")


# ----------------------------------------------------------------------------- not on resume
def test_a_resumed_run_continues_from_the_checkpoint_and_does_not_apply_them_again(tmp_path):
    bar = structured_box((1, 1, 4), (0.02, 0.02, 0.08), (-0.01, -0.01, 0.0))
    sim = gf.Simulation((bar.points, bar.tets), ALU, model=gf.Model(kind="continuum"),
                        initial=[gf.InitialVelocityField(((0, 0, 0), (0, 0, 0), (0, 0, 50.0)), center=(0, 0, 0.04))],
                        time=gf.Time(end=4.0e-5, output_interval=2.0e-6), output=QUIET)
    whole = sim.run(progress=False, out=tmp_path / "whole")
    part = tmp_path / "part"
    stopped = sim.run(progress=False, out=part, stop_after_outputs=7)
    assert stopped.status == "stopped"
    resumed = sim.run(progress=False, out=part, resume=True)
    assert resumed.status == "finished" and resumed.summary["resumed"]
    for name in ("kinetic", "tet_strain", "balance_residual", "momentum"):
        assert np.array_equal(resumed.series[name], whole.series[name]), name
    assert resumed.summary["initial_kinetic_J"] == whole.summary["initial_kinetic_J"] > 0


# ----------------------------------------------------------------------------- errors
BASE = {
    "scenario": {"name": "x"},
    "mesh": {"generator": "rod", "length": 1.0, "diameter": 0.02, "n_tets": 100},
    "material": {"density": 2789.0, "young_modulus": 72.8e9, "poisson_ratio": 0.33},
    "model": {"kind": "continuum"},
    "time": {"end": 1.0e-4},
}


def _doc(initial):
    return {**BASE, "initial": initial}


def test_the_loader_builds_the_three_kinds(tmp_path):
    s = parse_scenario(_doc([
        {"kind": "constant", "velocity": [1, 0, 0]},
        {"kind": "linear", "name": "e", "gradient": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "center": [0, 0, 1]},
        {"kind": "rigid", "angular_velocity": [0, 0, 5], "velocity": [0, 1, 0],
         "nodes": {"box": {"min": [-1, -1, 0], "max": [1, 1, 1]}}},
    ]), tmp_path)
    a, b, c = s.initial
    assert a == InitialVelocity((1.0, 0.0, 0.0))
    assert b == InitialVelocityField(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), center=(0.0, 0.0, 1.0),
                                     name="e")
    assert isinstance(c, InitialRigidMotion) and c.nodes.lo == (-1.0, -1.0, 0.0) and c.velocity == (0.0, 1.0, 0.0)
    assert parse_scenario(BASE, tmp_path).initial == ()


LOADER_ERRORS = [
    ("a table, not an array", {"kind": "constant", "velocity": [1, 0, 0]},
     r"^initial must be an array of tables, got \{ kind = \"constant\""),
    ("unknown kind", [{"kind": "spin", "angular_velocity": [0, 0, 1]}],
     r"\[initial\.0\] kind = \"spin\" is not one of 'constant', 'linear', 'rigid'"),
    ("no kind", [{"velocity": [1, 0, 0]}], r"\[initial\.0\] kind is missing"),
    ("unknown key", [{"kind": "rigid", "omega": [0, 0, 1]}], r"unknown key 'omega' in \[initial\.0\]"),
    ("key of another kind", [{"kind": "rigid", "angular_velocity": [0, 0, 1], "gradient": [[0] * 3] * 3}],
     r"\[initial\.0\] gradient: key 'gradient' is only used with kind = 'linear', not kind = 'rigid'"),
    ("center of a constant", [{"kind": "constant", "velocity": [1, 0, 0], "center": [0, 0, 0]}],
     r"key 'center' is only used with kind = 'linear' or 'rigid', not kind = 'constant'"),
    ("missing velocity", [{"kind": "constant"}], r"\[initial\.0\] velocity is missing \(3 numbers in m/s\)"),
    ("missing gradient", [{"kind": "linear"}], r"\[initial\.0\] gradient is missing"),
    ("missing angular velocity", [{"kind": "rigid"}], r"\[initial\.0\] angular_velocity is missing"),
    ("velocity of 2", [{"kind": "constant", "velocity": [1, 0]}],
     r"\[initial\.0\] velocity must be a list of 3 numbers in m/s, got \[1, 0\] \(2 entries\)"),
    ("velocity as text", [{"kind": "constant", "velocity": "fast"}], r"velocity must be a list of 3 numbers in m/s"),
    ("gradient of 2 rows", [{"kind": "linear", "gradient": [[1, 0, 0], [0, 1, 0]]}],
     r"\[initial\.0\] gradient must be a 3 x 3 matrix in 1/s \(3 rows of 3 numbers\), got .* \(2 rows\)"),
    ("gradient row short", [{"kind": "linear", "gradient": [[1, 0, 0], [0, 1], [0, 0, 1]]}],
     r"gradient must be a 3 x 3 matrix .*\(row 1 is 2 entries\)"),
    ("gradient a vector", [{"kind": "linear", "gradient": [1, 1, 1]}], r"\(row 0 is integer\)"),
    ("gradient entry text", [{"kind": "linear", "gradient": [[1, 0, 0], [0, "a", 0], [0, 0, 1]]}],
     r"\[initial\.0\] gradient\[1\]\[1\] must be a number in 1/s, got \"a\" \(string\)"),
    ("nan", [{"kind": "rigid", "angular_velocity": [0, 0, float("nan")]}],
     r"\[initial\.0\] angular_velocity\[2\] = nan is not a finite number"),
    ("entry not a table", [{"kind": "constant", "velocity": [1, 0, 0]}, 3], r"\[initial\.1\] must be a table"),
    ("empty selector", [{"kind": "constant", "velocity": [1, 0, 0], "nodes": {}}], r"\[initial\.0\] nodes selects nothing"),
    ("name not text", [{"kind": "constant", "velocity": [1, 0, 0], "name": 3}], r"\[initial\.0\] name must be a string"),
]


@pytest.mark.parametrize("initial, pattern", [pytest.param(i, p, id=k) for k, i, p in LOADER_ERRORS])
def test_loader_errors_are_one_line(tmp_path, initial, pattern):
    with pytest.raises(InputError, match=pattern) as info:
        parse_scenario(_doc(initial), tmp_path)
    assert "\n" not in info.value.one_line() and info.value.fix


API_ERRORS = [
    (gf.InitialVelocityField(((1, 0), (0, 1))), r"initial\[0\] \(InitialVelocityField\) gradient must be a 3 x 3"),
    (gf.InitialVelocity((1, 0, float("inf"))), r"initial\[0\] \(InitialVelocity\) velocity must be 3 finite numbers"),
    (gf.InitialRigidMotion((0, 0, 1), center=(0, 0)), r"center must be 3 finite numbers in m"),
    (gf.InitialVelocity((1, 0, 0), nodes="top"), r"nodes must be a Box, Plane or Group"),
    ((1, 0, 0), r"initial\[0\] must be an InitialVelocity, InitialVelocityField or InitialRigidMotion, got int"),
]


@pytest.mark.parametrize("item, pattern", API_ERRORS)
def test_api_errors_are_one_line(item, pattern):
    initial = item if isinstance(item, tuple) else [item]
    with pytest.raises(InputError, match=pattern) as info:
        gf.Simulation(_cube(), ALU, model=gf.Model(kind="continuum"), time=gf.Time(end=1e-5), initial=initial)
    assert "\n" not in info.value.one_line() and info.value.fix


def test_an_initial_velocity_that_selects_no_node_is_refused_before_the_run(tmp_path):
    sim = gf.Simulation(_cube(), ALU, model=gf.Model(kind="continuum"), time=gf.Time(end=1e-5), output=QUIET,
                        initial=[gf.InitialVelocity((1, 0, 0), nodes=gf.Box((1, 1, 1), (2, 2, 2)), name="nothing")])
    with pytest.raises(InputError, match=r"initial velocity 'nothing' \(box min=\[1, 1, 1\] max=\[2, 2, 2\]\) "
                                         r"selects no node"):
        sim.check()
    with pytest.raises(InputError, match="selects no node"):
        sim.run(out=tmp_path / "o", progress=False)
    assert not (tmp_path / "o" / "results.h5").exists()
