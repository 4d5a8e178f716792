"""Assembled small-strain stiffness matrices (scipy sparse) of the two systems.

Not used in the time loop: for static checks (patch tests), exact eigenvalues on
small meshes, and as the sparse baseline the compiled kernels are measured against.
Dof ordering: 3 * node + component.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def isotropic_D(lam: float, mu: float) -> np.ndarray:
    """(6, 6) Voigt elasticity matrix, engineering shear strains (xx, yy, zz, xy, yz, zx)."""
    D = np.zeros((6, 6))
    D[:3, :3] = lam
    D[np.arange(3), np.arange(3)] += 2 * mu
    D[3:, 3:] = np.eye(3) * mu
    return D


def element_stiffness(geometry, lam: float, mu: float, start: int = 0, stop: int | None = None) -> np.ndarray:
    """(n, 12, 12) small-strain stiffness of tets start..stop, dof order (node, component)."""
    stop = geometry.volume.shape[0] if stop is None else stop
    g = geometry.grad[:, start:stop].T.reshape(-1, 3, 3)  # (n, a=1..3, j)
    g = np.concatenate([-g.sum(axis=1, keepdims=True), g], axis=1)  # (n, 4, 3)
    n = stop - start
    B = np.zeros((n, 6, 12))
    for a in range(4):
        gx, gy, gz = g[:, a, 0], g[:, a, 1], g[:, a, 2]
        c = 3 * a
        B[:, 0, c] = gx
        B[:, 1, c + 1] = gy
        B[:, 2, c + 2] = gz
        B[:, 3, c] = gy
        B[:, 3, c + 1] = gx
        B[:, 4, c + 1] = gz
        B[:, 4, c + 2] = gy
        B[:, 5, c] = gz
        B[:, 5, c + 2] = gx
    return np.einsum("nki,kl,nlj->nij", B, isotropic_D(lam, mu), B) * geometry.volume[start:stop, None, None]


def tet_stiffness(system, start: int = 0, stop: int | None = None) -> np.ndarray:
    """(n, 12, 12) small-strain stiffness of the system's tets start..stop with their materials
    (``[[bodies]]``: the sum of the lambda and the mu parts, gdem_fracture.materials)."""
    from gdem_fracture.materials import scaled_geometries

    parts = [element_stiffness(g, lam, mu, start, stop) for g, lam, mu in scaled_geometries(system)]
    return parts[0] if len(parts) == 1 else parts[0] + parts[1]


def _element_part(system) -> sp.coo_matrix:
    Ke = tet_stiffness(system)
    T = Ke.shape[0]
    nodes = system.cells  # (T, 4) system nodes
    dofs = (3 * nodes[:, :, None] + np.arange(3)).reshape(T, 12)
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    n = 3 * system.n_nodes
    return sp.coo_matrix((Ke.ravel(), (rows, cols)), shape=(n, n))


def _bond_part(system, stiffness: float) -> sp.coo_matrix:
    b = system.assembly.bonds
    nb = b.n
    w = np.array([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]]) / 12.0
    c = stiffness * b.area[:, None, None] * w[None]  # (nb, 3, 3) per dof
    sides = [(0, 0, 1.0), (1, 1, 1.0), (0, 1, -1.0), (1, 0, -1.0)]
    rows, cols, vals = [], [], []
    for sa, sb, sign in sides:
        na = b.nodes[:, sa, :]  # (nb, 3)
        nbn = b.nodes[:, sb, :]
        for d in range(3):
            rows.append(np.repeat(3 * na + d, 3, axis=1).ravel())
            cols.append(np.tile(3 * nbn + d, (1, 3)).ravel())
            vals.append(sign * c.reshape(nb, 9).ravel())
    n = 3 * system.n_nodes
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def stiffness_matrix(system, bond_stiffness: float | None = None) -> sp.csr_matrix:
    """(3N, 3N) CSR small-strain stiffness: tets, plus isotropic bonds for a particle system."""
    K = _element_part(system)
    if system.kind == "particles" and system.n_bonds:
        k = system.elastic_bond_stiffness() if bond_stiffness is None else bond_stiffness
        K = K + _bond_part(system, k)
    return sp.csr_matrix(K)
