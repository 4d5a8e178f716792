"""Constant-strain linear tetrahedron: element forces and strain energy (scalar, inlined).

The element works on displacements u (not positions): F = I + grad(u). In the
co-rotated mode the rotation R of the polar decomposition F = R U is removed,
the small strain is taken in the rotated frame, eps = U - I, and the first
Piola stress is P = R sigma(eps); for an isotropic material this is the exact
gradient of the strain energy, so a rigid rotation creates no stress and no
torque. In small-strain mode eps = sym(grad u) and P = sigma.
"""
from __future__ import annotations

import numba as nb
import numpy as np

# Newton iterations of the polar decomposition: a fixed count keeps the loop branch-free
# (vectorisable across tets). The iteration is rotation-equivariant and converges
# quadratically in the stretch U - I: after 4 iterations the error is ~|U - I|^16,
# below round-off for any strain a linear element should carry (|U - I| < 0.1).
POLAR_ITERATIONS = 4


@nb.njit(inline="always", cache=True)
def polar_rotation(f00, f01, f02, f10, f11, f12, f20, f21, f22):
    """Rotation of the polar decomposition by Newton's iteration R <- (R + R^-T)/2.

    Converges quadratically in the stretch (it is rotation-equivariant), so a few
    iterations suffice for any rotation and moderate strain.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = f00, f01, f02, f10, f11, f12, f20, f21, f22
    for _ in range(POLAR_ITERATIONS):
        # cofactor matrix = det * R^-T
        c00 = r11 * r22 - r12 * r21
        c01 = r12 * r20 - r10 * r22
        c02 = r10 * r21 - r11 * r20
        c10 = r02 * r21 - r01 * r22
        c11 = r00 * r22 - r02 * r20
        c12 = r01 * r20 - r00 * r21
        c20 = r01 * r12 - r02 * r11
        c21 = r02 * r10 - r00 * r12
        c22 = r00 * r11 - r01 * r10
        det = r00 * c00 + r01 * c01 + r02 * c02
        h = 0.5 / det
        n00 = 0.5 * r00 + h * c00
        n01 = 0.5 * r01 + h * c01
        n02 = 0.5 * r02 + h * c02
        n10 = 0.5 * r10 + h * c10
        n11 = 0.5 * r11 + h * c11
        n12 = 0.5 * r12 + h * c12
        n20 = 0.5 * r20 + h * c20
        n21 = 0.5 * r21 + h * c21
        n22 = 0.5 * r22 + h * c22
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
    return r00, r01, r02, r10, r11, r12, r20, r21, r22


@nb.njit(inline="always", cache=True)
def hooke(e00, e11, e22, e01, e02, e12, lam, mu):
    """Isotropic linear elasticity: (s00, s11, s22, s01, s02, s12) = lam tr(e) I + 2 mu e."""
    tr = lam * (e00 + e11 + e22)
    return (tr + 2.0 * mu * e00, tr + 2.0 * mu * e11, tr + 2.0 * mu * e22, 2.0 * mu * e01, 2.0 * mu * e02,
            2.0 * mu * e12)


@nb.njit(inline="always", cache=True)
def product3(a00, a01, a02, a10, a11, a12, a20, a21, a22, b00, b01, b02, b10, b11, b12, b20, b21, b22, s):
    """s (A B) of two 3x3 matrices given row by row, as 9 values row by row (s = 1.0: A B, exactly):
    c_ij = s ((a_i0 b_0j + a_i1 b_1j) + a_i2 b_2j)."""
    return (s * (a00 * b00 + a01 * b10 + a02 * b20), s * (a00 * b01 + a01 * b11 + a02 * b21),
            s * (a00 * b02 + a01 * b12 + a02 * b22), s * (a10 * b00 + a11 * b10 + a12 * b20),
            s * (a10 * b01 + a11 * b11 + a12 * b21), s * (a10 * b02 + a11 * b12 + a12 * b22),
            s * (a20 * b00 + a21 * b10 + a22 * b20), s * (a20 * b01 + a21 * b11 + a22 * b21),
            s * (a20 * b02 + a21 * b12 + a22 * b22))


@nb.njit(inline="always", cache=True)
def tet_kernel(u0x, u0y, u0z, u1x, u1y, u1z, u2x, u2y, u2z, u3x, u3y, u3z,
               g10, g11, g12, g20, g21, g22, g30, g31, g32, volume, lam, mu, corotational):
    """Internal forces on the 4 nodes of one tet and its strain energy, from scalars.

    u*: node displacements; g*: dN_a/dX_j of local nodes a = 1..3. Returns 12 force
    components (node-major: f0x, f0y, f0z, f1x, ...), the strain energy and the stress in the
    tet's material frame (xx, yy, zz, yz, xz, xy; co-rotated: of E = U - I).
    """
    a1x = u1x - u0x; a1y = u1y - u0y; a1z = u1z - u0z
    a2x = u2x - u0x; a2y = u2y - u0y; a2z = u2z - u0z
    a3x = u3x - u0x; a3y = u3y - u0y; a3z = u3z - u0z
    # displacement gradient H_ij = sum_a du_a,i dN_a/dX_j
    h00, h01, h02, h10, h11, h12, h20, h21, h22 = product3(a1x, a2x, a3x, a1y, a2y, a3y, a1z, a2z, a3z,
                                                           g10, g11, g12, g20, g21, g22, g30, g31, g32, 1.0)
    if corotational:
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = polar_rotation(
            1.0 + h00, h01, h02, h10, 1.0 + h11, h12, h20, h21, 1.0 + h22
        )
        # U - I = R^T F - I = R^T H + (R^T - I)
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = product3(r00, r10, r20, r01, r11, r21, r02, r12, r22,
                                                               h00, h01, h02, h10, h11, h12, h20, h21, h22, 1.0)
        e00 = m00 + (r00 - 1.0)
        e11 = m11 + (r11 - 1.0)
        e22 = m22 + (r22 - 1.0)
        e01 = 0.5 * ((m01 + r10) + (m10 + r01))
        e02 = 0.5 * ((m02 + r20) + (m20 + r02))
        e12 = 0.5 * ((m12 + r21) + (m21 + r12))
    else:
        r00 = 1.0; r01 = 0.0; r02 = 0.0
        r10 = 0.0; r11 = 1.0; r12 = 0.0
        r20 = 0.0; r21 = 0.0; r22 = 1.0
        e00 = h00; e11 = h11; e22 = h22
        e01 = 0.5 * (h01 + h10); e02 = 0.5 * (h02 + h20); e12 = 0.5 * (h12 + h21)
    s00, s11, s22, s01, s02, s12 = hooke(e00, e11, e22, e01, e02, e12, lam, mu)
    energy = 0.5 * volume * (
        s00 * e00 + s11 * e11 + s22 * e22 + 2.0 * (s01 * e01 + s02 * e02 + s12 * e12)
    )
    # P = R sigma, scaled by -V; the forces on nodes 1..3 are P grad N_a, node 0 takes minus their sum
    p00, p01, p02, p10, p11, p12, p20, p21, p22 = product3(r00, r01, r02, r10, r11, r12, r20, r21, r22,
                                                           s00, s01, s02, s01, s11, s12, s02, s12, s22, -volume)
    f1x, f2x, f3x, f1y, f2y, f3y, f1z, f2z, f3z = product3(p00, p01, p02, p10, p11, p12, p20, p21, p22,
                                                           g10, g20, g30, g11, g21, g31, g12, g22, g32, 1.0)
    f0x = -(f1x + f2x + f3x)
    f0y = -(f1y + f2y + f3y)
    f0z = -(f1z + f2z + f3z)
    return (f0x, f0y, f0z, f1x, f1y, f1z, f2x, f2y, f2z, f3x, f3y, f3z, energy, s00, s11, s22, s12, s02, s01)


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def element_block(ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                  fx0, fy0, fz0, fx1, fy1, fz1, fx2, fy2, fz2, fx3, fy3, fz3,
                  g0, g1, g2, g3, g4, g5, g6, g7, g8, volume, lam, mu, corotational, energy, want_energy,
                  s0, s1, s2, s3, s4, s5, want_stress):
    """One contiguous block of tets: 1-D arrays per node slot and component, one loop that
    LLVM vectorises (no exceptions: error_model numpy; no aliasing within an array). With
    ``want_stress`` the block's stresses go to s0..s5 (xx, yy, zz, yz, xz, xy)."""
    for t in range(volume.shape[0]):
        r = tet_kernel(ux0[t], uy0[t], uz0[t], ux1[t], uy1[t], uz1[t], ux2[t], uy2[t], uz2[t],
                       ux3[t], uy3[t], uz3[t], g0[t], g1[t], g2[t], g3[t], g4[t], g5[t], g6[t], g7[t], g8[t],
                       volume[t], lam, mu, corotational)
        fx0[t] = r[0]; fy0[t] = r[1]; fz0[t] = r[2]
        fx1[t] = r[3]; fy1[t] = r[4]; fz1[t] = r[5]
        fx2[t] = r[6]; fy2[t] = r[7]; fz2[t] = r[8]
        fx3[t] = r[9]; fy3[t] = r[10]; fz3[t] = r[11]
        if want_energy:
            energy[t] = r[12]
        if want_stress:
            s0[t] = r[13]; s1[t] = r[14]; s2[t] = r[15]; s3[t] = r[16]; s4[t] = r[17]; s5[t] = r[18]


BLOCK = 2048  # tets per block: the working set of a block stays in L2


@nb.njit(parallel=True, cache=True, error_model="numpy")
def element_forces(u, f, grad, volume, lam, mu, corotational, energy, stress):
    """f = internal forces of the independent tets (overwrites f); u, f: (3, 4T), node a*T + t.

    ``energy`` (T,) receives each tet's strain energy when its length is T (a (0,) array skips it);
    ``stress`` (6, T) each tet's stress in its material frame (xx, yy, zz, yz, xz, xy; the
    co-rotated one in the co-rotational kinematics) when it has T columns (a (6, 0) array skips it:
    ``NO_STRESS``).
    Blocks of tets run in parallel; within a block the loop is vectorised.
    """
    T = volume.shape[0]
    U = u.reshape((3, 4, T))
    F = f.reshape((3, 4, T))
    want = energy.shape[0] == T
    want_stress = stress.shape[1] == T
    n_blocks = (T + BLOCK - 1) // BLOCK
    for blk in nb.prange(n_blocks):
        lo = blk * BLOCK
        hi = min(T, lo + BLOCK)
        e = energy[lo:hi] if want else energy
        element_block(U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi],
                      U[2, 1, lo:hi], U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi],
                      U[1, 3, lo:hi], U[2, 3, lo:hi],
                      F[0, 0, lo:hi], F[1, 0, lo:hi], F[2, 0, lo:hi], F[0, 1, lo:hi], F[1, 1, lo:hi],
                      F[2, 1, lo:hi], F[0, 2, lo:hi], F[1, 2, lo:hi], F[2, 2, lo:hi], F[0, 3, lo:hi],
                      F[1, 3, lo:hi], F[2, 3, lo:hi],
                      grad[0, lo:hi], grad[1, lo:hi], grad[2, lo:hi], grad[3, lo:hi], grad[4, lo:hi],
                      grad[5, lo:hi], grad[6, lo:hi], grad[7, lo:hi], grad[8, lo:hi],
                      volume[lo:hi], lam, mu, corotational, e, want,
                      stress[0, lo:hi], stress[1, lo:hi], stress[2, lo:hi], stress[3, lo:hi], stress[4, lo:hi],
                      stress[5, lo:hi], want_stress)


NO_STRESS = np.zeros((6, 0))  # element_forces' stress argument when no stress is wanted


@nb.njit(inline="always", cache=True)
def _shared_node_tet(u, node_of, t, T, grad, volume, lam, mu):
    """``tet_kernel`` (small strain) of tet t, its corners' displacements read through ``node_of``
    (corner a*T + t -> node of u)."""
    n0 = node_of[t]; n1 = node_of[T + t]; n2 = node_of[2 * T + t]; n3 = node_of[3 * T + t]
    return tet_kernel(u[0, n0], u[1, n0], u[2, n0], u[0, n1], u[1, n1], u[2, n1], u[0, n2], u[1, n2], u[2, n2],
                      u[0, n3], u[1, n3], u[2, n3], grad[0, t], grad[1, t], grad[2, t], grad[3, t], grad[4, t],
                      grad[5, t], grad[6, t], grad[7, t], grad[8, t], volume[t], lam, mu, False)


@nb.njit(parallel=True, cache=True, error_model="numpy")
def subset_stresses(u, node_of, tets, grad, volume, lam, mu, stress):
    """stress[:, t] = the small-strain stress of each tet t in ``tets`` (xx, yy, zz, yz, xz, xy),
    its corners' displacements read through ``node_of``: the adaptive mode's insertion check needs
    the stresses of the tets next to its candidate faces only, the forces coming from the
    assembled stiffness."""
    T = volume.shape[0]
    for k in nb.prange(tets.shape[0]):
        t = tets[k]
        r = _shared_node_tet(u, node_of, t, T, grad, volume, lam, mu)
        stress[0, t] = r[13]; stress[1, t] = r[14]; stress[2, t] = r[15]
        stress[3, t] = r[16]; stress[4, t] = r[17]; stress[5, t] = r[18]


@nb.njit(parallel=True, cache=True, error_model="numpy")
def subset_corner_forces(u, node_of, tets, grad, volume, lam, mu, f_corner):
    """f_corner[:, a*T + t] = the small-strain force on corner a of each tet t in ``tets`` (the
    layout of ``element_forces``' f), displacements read through ``node_of``: the corner forces
    the crack front's vertex check reads, at the tets around the front's vertices only."""
    T = volume.shape[0]
    for k in nb.prange(tets.shape[0]):
        t = tets[k]
        r = _shared_node_tet(u, node_of, t, T, grad, volume, lam, mu)
        for a in range(4):
            f_corner[0, a * T + t] = r[3 * a]
            f_corner[1, a * T + t] = r[3 * a + 1]
            f_corner[2, a * T + t] = r[3 * a + 2]


def lame(young_modulus: float, poisson_ratio: float) -> tuple[float, float]:
    """Lame constants (lambda, mu) in Pa."""
    lam = young_modulus * poisson_ratio / ((1.0 + poisson_ratio) * (1.0 - 2.0 * poisson_ratio))
    mu = young_modulus / (2.0 * (1.0 + poisson_ratio))
    return lam, mu
