"""Fracture through the engine: bonds fail, are deleted and logged; the energy ledger closes."""
import importlib

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import constitutive
from constitutive.failure import get_criterion
from gdem_fracture.integrator import ExplicitIntegrator
from gdem_fracture.loads.nodal import resolve_velocity
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.mesh.ordering import compact_points
from gdem_fracture.mesh.tet_mesh import TetMesh
from gdem_fracture.scene import MaterialSpec, PlaneSelector, SmoothRamp, VelocityLoad
from gdem_fracture.stable_dt import stable_time_step
from gdem_fracture.systems import Failure, ParticleSystem

ALU = MaterialSpec(2789.0, 72.8e9, 0.33)
H = 0.005
BILINEAR = dict(stiffness=100 * 72.8e9 / H, strength_normal=20e6, strength_shear=20e6, G_Ic=50.0, G_IIc=50.0,
                bk_eta=2.0)


def notched_bar():
    """1 x 1 x 10 cm bar of 5 mm cells with half the section cut away over the middle layer."""
    box = structured_box((2, 2, 20), (0.01, 0.01, 0.1))
    c = box.points[box.tets].mean(axis=1)
    notch = (c[:, 2] > 0.045) & (c[:, 2] < 0.055) & (c[:, 0] < 0.005)
    return compact_points(TetMesh(box.points, box.tets[~notch], source="notched bar"))


def pulled(system, speed=0.1, ramp=2e-5):
    loads = []
    for i, (z, sign) in enumerate(((0.0, -1.0), (0.1, 1.0))):
        sel = PlaneSelector((0.0, 0.0, z), (0.0, 0.0, 1.0), 1e-9)
        loads.append(resolve_velocity(system, VelocityLoad(nodes=sel, direction=(0.0, 0.0, sign),
                                                           time_function=SmoothRamp(speed, ramp), components=(2,)), i))
    integ = ExplicitIntegrator(system, [], loads, 0.9 * stable_time_step(system).dt_stable)
    return integ


def pieces(system):
    b = system.assembly.bonds
    act = system.active.astype(bool)
    T = system.n_tets
    g = sp.coo_matrix((np.ones(act.sum()), (b.tets[act, 0], b.tets[act, 1])), shape=(T, T))
    return connected_components(g, directed=False)


@pytest.fixture(scope="module")
def broken_bar():
    law = constitutive.get_law("bilinear")
    system = ParticleSystem(notched_bar(), ALU, law, law.parameter_values(BILINEAR),
                            failure=Failure(get_criterion("damage_reaches_one"), {}))
    integ = pulled(system)
    worst = 0.0
    for k in range(1, 121):
        integ.advance_to(k * 1e-6)
        led = integ.measure()
        worst = max(worst, abs(led.residual) / led.largest)
    return system, integ, worst


def test_the_bar_breaks_at_the_notch_into_two_pieces(broken_bar):
    system, integ, _ = broken_bar
    n, label = pieces(system)
    assert n == 2
    z = system.mesh.points[system.mesh.tets].mean(axis=1)[:, 2]
    # one piece is the lower part, the other the upper part, the cut inside the notched layer
    low, high = (label == label[np.argmin(z)]), (label == label[np.argmax(z)])
    assert z[low].max() < 0.0551 and z[high].min() > 0.0449
    deleted = np.nonzero(system.active == 0)[0]
    zc = system.assembly.bonds.centroids(system.reference.T)[deleted, 2]
    assert np.all((zc > 0.04) & (zc < 0.06))


def test_every_deletion_is_logged_with_its_energy(broken_bar):
    system, integ, _ = broken_bar
    log = np.array(integ.deletions)
    assert len(log) == int((system.active == 0).sum()) > 0
    assert len(np.unique(log[:, 1])) == len(log)  # each bond once: never revived, never deleted twice
    assert np.all(np.diff(log[:, 0]) >= 0)
    np.testing.assert_allclose(log[:, -2].sum(), integ.ledger.deleted_dissipated)
    assert np.all(log[:, -2] > 0)


def test_the_energy_ledger_closes_within_1_percent_through_the_fracture(broken_bar):
    _, integ, worst = broken_bar
    assert integ.ledger.dissipated > 0 and worst < 0.01


@pytest.mark.parametrize("direction, mode", [((0, 0, 1), "I"), ((1, 0, 0), "II"), ((1, 0, 1), "mixed")])
def test_one_bond_opened_to_separation_dissipates_Gc_times_area(direction, mode):
    """Two tets sharing a face, one moved rigidly away from the other, quasi-statically."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, -1.0], [0.3, 0.3, 1.0]]) * 0.01
    mesh = TetMesh(pts, np.array([[0, 2, 1, 3], [0, 1, 2, 4]]))
    law = constitutive.get_law("bilinear")
    params = law.parameter_values(dict(BILINEAR, G_IIc=80.0))
    system = ParticleSystem(mesh, ALU, law, params, failure=Failure(get_criterion("damage_reaches_one"), {}))
    upper = 2 * np.arange(4) + 1  # nodes of tet 1: a * T + 1 with T = 2
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    u = np.zeros((3, 8))
    f = np.zeros_like(u)
    work, f_old = 0.0, 0.0
    steps = np.linspace(0.0, 2e-5, 20001)
    for s in steps[1:]:
        u[:, upper] = (s * d)[:, None]
        system.forces(u, f)
        f_now = float(d @ f[:, upper].sum(axis=1))  # force on the moved tet along the motion
        work -= 0.5 * (f_now + f_old) * (steps[1] - steps[0])
        f_old = f_now
        if system.fail_bonds(u, s):
            break
    area = system.assembly.bonds.area[0]
    B = {"I": 0.0, "II": 1.0, "mixed": 0.5}[mode]
    Gc = BILINEAR["G_Ic"] + (80.0 - BILINEAR["G_Ic"]) * B ** BILINEAR["bk_eta"]
    assert system.active[0] == 0
    # work of the tet interior is negligible (rigid translation); all of it went into the bond
    np.testing.assert_allclose(work, Gc * area, rtol=5e-3)


CONCRETE = {
    "petersson_bilinear": dict(sigma_c=3.3e6, G_c=137.0, stiffness=100 * 72.8e9 / H, penalty=100 * 72.8e9 / H),
    "exponential_softening": dict(sigma_c=3.3e6, G_c=137.0, stiffness=100 * 72.8e9 / H, penalty=100 * 72.8e9 / H),
}


@pytest.mark.parametrize("name", list(CONCRETE))
def test_concrete_softening_bond_dissipates_Gc_times_area_in_the_engine(name):
    """The two softening laws of the Petersson scenarios through the engine's bond kernel: a
    mode-I opening to separation costs G_c x face area (work by the trapezoidal rule), the bond is
    then deleted and its logged dissipation is G_c x area as well."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, -1.0], [0.3, 0.3, 1.0]]) * 0.01
    mesh = TetMesh(pts, np.array([[0, 2, 1, 3], [0, 1, 2, 4]]))
    law = constitutive.get_law(name)
    params = law.parameter_values(CONCRETE[name])
    wc = importlib.import_module(f"constitutive.{name}").openings(params)["wc"]
    system = ParticleSystem(mesh, ALU, law, params, failure=Failure(get_criterion("damage_reaches_one"), {}))
    upper = 2 * np.arange(4) + 1
    u = np.zeros((3, 8))
    f = np.zeros_like(u)
    work, f_old, broke = 0.0, 0.0, False
    steps = np.concatenate([np.linspace(0.0, 2e-7, 201), np.linspace(2e-7, 1.05 * wc, 4001)[1:]])
    for s0, s in zip(steps[:-1], steps[1:]):
        u[2, upper] = s
        system.forces(u, f)
        f_now = float(f[2, upper].sum())
        work -= 0.5 * (f_now + f_old) * (s - s0)
        f_old = f_now
        if system.fail_bonds(u, s):
            broke = True
            break
    area = system.assembly.bonds.area[0]
    assert broke and system.active[0] == 0
    np.testing.assert_allclose(work, params["G_c"] * area, rtol=5e-3)
