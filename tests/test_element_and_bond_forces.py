"""Forces of the compiled kernels: invariance, consistency with the assembled stiffness, thesis bond formula."""
import numpy as np
import pytest

from gdem_fracture.linear_stiffness import stiffness_matrix
from helpers_systems import ALU, box_mesh, continuum, particles, rotation


@pytest.mark.parametrize("make", [particles, continuum])
def test_rigid_rotation_creates_no_strain_energy(make):
    system = make(box_mesh((2, 2, 2)))
    X = system.reference
    R = rotation([1.0, 2.0, 0.5], 0.9)
    u = R @ X - X + np.array([[0.3], [-0.2], [0.1]])
    f = np.zeros_like(u)
    e = system.forces(u, f, with_energy=True)
    e_tet, e_bond = e.tet_strain, e.bond_recoverable
    scale = 72.8e9 * 1e-4 * 8e-6  # energy of a 1e-4 strain in this box, for scale
    assert e_tet < 1e-18 * scale + 1e-20 and abs(e_bond) < 1e-18 * scale + 1e-20
    f_scale = 72.8e9 * 1e-4 * 1e-4  # force of 1e-4 strain on a 1 cm^2 face
    assert np.abs(f).max() < 1e-9 * f_scale


def test_small_strain_mode_is_not_rotation_invariant():
    # the option the user may choose: a large rotation then produces spurious stress
    system = continuum(box_mesh((1, 1, 1)), corotational=False)
    X = system.reference
    u = rotation([0, 0, 1], 0.5) @ X - X
    e = system.forces(u, np.zeros_like(u), with_energy=True).tet_strain
    assert e > 1.0


@pytest.mark.parametrize("make", [particles, continuum])
def test_small_displacement_forces_match_the_assembled_stiffness(make):
    system = make(box_mesh((2, 2, 1)), corotational=False) if make is continuum else \
        make(box_mesh((2, 2, 1)), corotational=False)
    rng = np.random.default_rng(0)
    u = rng.standard_normal((3, system.n_nodes)) * 1e-6
    f = np.zeros_like(u)
    system.forces(u, f)
    K = stiffness_matrix(system)
    expected = -(K @ u.T.ravel()).reshape(-1, 3).T
    np.testing.assert_allclose(f, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_corotational_equals_small_strain_for_tiny_displacements():
    mesh = box_mesh((2, 2, 1))
    a, b = particles(mesh, corotational=True), particles(mesh, corotational=False)
    u = np.random.default_rng(1).standard_normal((3, a.n_nodes)) * 1e-9
    fa, fb = np.zeros_like(u), np.zeros_like(u)
    a.forces(u, fa)
    b.forces(u, fb)
    np.testing.assert_allclose(fa, fb, rtol=0, atol=1e-5 * np.abs(fb).max())


def test_thesis_bond_force_formula_on_one_bond():
    """F_1 = K A / 12 (2 dr_1 + dr_2 + dr_3) on the owner node of pair 1, minus that on its partner."""
    mesh = box_mesh((1, 1, 1))
    system = particles(mesh, alpha=10.0)
    bonds = system.assembly.bonds
    b = 0
    K = system.law_parameters["stiffness"]
    dr = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.5, 0.5, -1.0]]) * 1e-9
    u = np.zeros((3, system.n_nodes))
    u[:, bonds.nodes[b, 1, :]] = dr.T  # move the other side's three nodes by dr_i
    system.corotational = False
    f = np.zeros_like(u)
    system.forces(u, f)
    # isolate the bond forces: subtract the element forces of the same displacement
    from gdem_fracture.kernels.tet_element import NO_STRESS, element_forces

    f_el = np.zeros_like(u)
    g = system.geometry
    element_forces(u, f_el, g.grad, g.volume, system.lam, system.mu, False, np.zeros(0), NO_STRESS)
    fb = f - f_el
    A = bonds.area[b]
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        expected = K * A / 12 * (2 * dr[i] + dr[j] + dr[k])
        # the owner's nodes feel only this bond (their other bonds link to tets that did not move)
        np.testing.assert_allclose(fb[:, bonds.nodes[b, 0, i]], expected, rtol=1e-12)
    # bonds act and react: the bond forces of all bonds add up to zero
    np.testing.assert_allclose(fb.sum(axis=1), 0.0, atol=1e-12 * np.abs(fb).max())


def _t_stiffening(dn, ds1, ds2, stiffness):
    g = stiffness * (1.0 + 1e14 * (dn * dn + ds1 * ds1 + ds2 * ds2))
    return g * dn, g * ds1, g * ds2


def _e_stiffening(dn, ds1, ds2, stiffness):
    d2 = dn * dn + ds1 * ds1 + ds2 * ds2
    return 0.5 * stiffness * d2 + 0.25 * stiffness * 1e14 * d2 * d2, 0.0


@pytest.mark.parametrize("quadrature", ["consistent", "lumped"])
def test_the_per_tet_bond_kernel_matches_the_per_side_kernel_for_a_nonlinear_law(quadrature):
    """The fast (per-tet, branch-free) bond kernel generated for a non-linear frame-free law gives
    the forces of the general per-side kernel generated for the same law, and books its declared
    energy() the same way (A/3 per pair, each side half)."""
    from constitutive.law import Parameter, TractionSeparationLaw
    from gdem_fracture.kernels import kernel_index
    from gdem_fracture.systems import ParticleSystem

    law = TractionSeparationLaw(name=f"stiffening_{quadrature}", description="test law", state=(),
                                traction=_t_stiffening, energy=_e_stiffening, quadrature=quadrature,
                                parameters=(Parameter("stiffness", "N/m^3", "K", minimum=0.0),),
                                elastic_stiffness=lambda p: (p["stiffness"], p["stiffness"]), frame_free=True)
    system = ParticleSystem(box_mesh((2, 2, 2)), ALU, law, {"stiffness": 7.28e15})
    assert system._fast is not None
    u = np.random.default_rng(2).standard_normal((3, system.n_nodes)) * 1e-7  # 1e14 |d|^2 ~ 1
    f_fast, f_side = np.zeros_like(u), np.zeros_like(u)
    e_fast, e_side = np.zeros((4, system.n_tets)), np.zeros((4, system.n_tets))
    system._fast(u, f_fast, system._pfix, system._cabs, system._params, e_fast)
    ft = system.assembly.face_table
    system._module.bond_forces(system.reference, u, f_side, ft.coef, ft.own, kernel_index(ft.partner), ft.bond,
                               system.contact, 0.0, system._params, system._pfield, system.state_old,
                               system.state_new, e_side)
    np.testing.assert_allclose(f_fast, f_side, rtol=0, atol=1e-12 * np.abs(f_side).max())
    assert e_side[1].sum() > 0
    np.testing.assert_allclose(e_fast[1:].sum(axis=1), e_side[1:].sum(axis=1), rtol=1e-12, atol=0)
