"""The compression-only contact of unbonded and deleted faces ([failure] contact = true) is the
gradient of its energy: the forces include the term through the faces' turning normal, so that
faces that slide and turn while they touch neither create energy nor a spurious couple."""
import numpy as np
import pytest

import constitutive
from constitutive.failure import get_criterion
from gdem_fracture.systems import Failure, ParticleSystem

from helpers_systems import ALU, box_mesh, rotation


def _energy_and_forces(system, u):
    f = np.zeros_like(u)
    e = system.forces(u, f, True)
    return e.tet_strain + e.bond_recoverable + e.contact, e.contact, f


def test_face_contact_forces_are_the_gradient_of_its_energy():
    from gdem_fracture.mesh.checks import face_adjacency

    mesh = box_mesh((2, 2, 2), h=0.01)
    n_bonds = face_adjacency(mesh.tets)[0].shape[0]
    law = constitutive.get_law("linear_elastic")
    crit = get_criterion("critical_opening")
    system = ParticleSystem(mesh, ALU, law, {"stiffness": 100.0 * ALU.young_modulus / 0.01},
                            failure=Failure(crit, {"delta_c": 1.0}, contact=True), unbonded=np.ones(n_bonds, bool))
    rng = np.random.default_rng(5)
    X = system.reference
    c = X.mean(axis=1, keepdims=True)
    # every particle turned by its own rigid rotation of up to 0.1 rad about its centroid, pushed
    # towards the box's centre by 20 um and jittered by 2 um: faces that press, slide and turn
    T = system.n_tets
    u = np.zeros_like(X)
    for t in range(T):
        nodes = np.arange(4) * T + t
        R = rotation(rng.normal(size=3), rng.uniform(0.02, 0.1))
        xc = X[:, nodes].mean(axis=1, keepdims=True)
        u[:, nodes] = R @ (X[:, nodes] - xc) + xc - X[:, nodes]
        u[:, nodes] += -2.0e-3 * (xc - c)
    u += rng.normal(0.0, 2.0e-6, u.shape)
    e, e_con, f = _energy_and_forces(system, u)
    assert e_con > 0.01 * e  # the faces' contact holds a good part of the energy
    h = 1e-10
    worst = 0.0
    for node in rng.choice(system.n_nodes, 24, replace=False):
        for k in range(3):
            up, dn = u.copy(), u.copy()
            up[k, node] += h
            dn[k, node] -= h
            de = (_energy_and_forces(system, up)[0] - _energy_and_forces(system, dn)[0]) / (2 * h)
            worst = max(worst, abs(f[k, node] + de) / np.abs(f).max())
    assert worst < 1e-5, worst


def test_a_bond_deleted_in_compression_hands_its_compression_energy_to_the_contact():
    """One particle pushed into its neighbours and slid along them: its bonds fail by their shear
    opening while compressed. The energy they held is what the deletion rows release plus what
    their faces' contact holds at once (nothing counted twice, nothing lost)."""
    mesh = box_mesh((2, 2, 2), h=0.01)
    law = constitutive.get_law("linear_elastic")
    system = ParticleSystem(mesh, ALU, law, {"stiffness": 100.0 * ALU.young_modulus / 0.01},
                            failure=Failure(get_criterion("critical_opening"), {"delta_c": 1.0e-6}, contact=True))
    T = system.n_tets
    t0 = 7
    nodes = np.arange(4) * T + t0
    u = np.zeros((3, system.n_nodes))
    c = system.reference.mean(axis=1)
    xc = system.reference[:, nodes].mean(axis=1)
    inward = (c - xc) / np.linalg.norm(c - xc)
    side = np.cross(inward, [0.3, 0.5, 0.8])
    u[:, nodes] = (2.0e-6 * inward + 3.0e-6 * side / np.linalg.norm(side))[:, None]
    before = system.forces(u, np.zeros_like(u), True)
    rows = system.fail_bonds(u, 0.0)
    assert len(rows) >= 3
    b = system.assembly.bonds
    gone = np.array([r[1] for r in rows])
    assert np.isin(b.tets[gone], t0).any(axis=1).all()
    dn = np.array([r[7] for r in rows])
    assert (dn < 0).any() and (dn > 0).any()  # some compressed when deleted, some open
    released = sum(r[-1] for r in rows)
    after = system.forces(u, np.zeros_like(u), True)
    assert after.contact > 0.05 * before.bond_recoverable
    assert after.bond_recoverable + after.contact + released == pytest.approx(before.bond_recoverable, rel=1e-12)
