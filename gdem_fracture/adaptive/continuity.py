"""Time-continuous opening of an inserted face: the traction each node pair starts from.

An inserted face transmits nothing of its own while its vertices are shared (its two sides'
forces fall on one node and cancel); a node pair of the face starts to act when its vertex is
split (``adaptive.topology``), which may be long after the insertion (a vertex splits only once
the faces around it separate the tets). If the pair then started from the traction the face had
at insertion -- or from any stress estimate -- the split would change the forces on the new
nodes by as much as the forces themselves: measured on the coarse Petersson beam, jumps of
0.3 to 1.1 sigma_c A / 3 at every split, which rang the beam and made the load curve a sawtooth.

Here each pair that separates starts from the traction that keeps every node's acceleration
(Papoulia, Sam & Vavasis 2003: no jump at insertion). When vertex v's node of mass M splits into
copies n of masses m_n, the copies' own forces f_n (their tets' forces and the cohesive forces of
pairs that separated before) become, with the new pairs' forces C_n,

    f_n + C_n = (m_n / M) F,   F = sum_n f_n   (each copy keeps the node's acceleration F / M)

and sum_n C_n = 0. A new pair of face f between copies q (owner side) and p (partner side)
puts w_f T_f on q and -w_f T_f on p (w_f = A_f / 3, the lumped weight; T_f the global traction
vector). Among all T that satisfy the balance, the one of least sum w_f |T_f|^2 is a potential
difference, T_f = phi_q - phi_p with L phi = C, L the copies' graph Laplacian weighted by w (the
current of a resistor network): for a vertex split in two it is T = C_q / sum w, one traction
shared by all the vertex's new pairs. T_f is written in the face's current frame (the kernels'
frame of the mid-surface) as the pair's insertion state (t0_n, t0_s1, t0_s2): at the pair's zero
opening the extrinsic law returns exactly t0, so the forces after the split equal those before
to round-off. The damage and dissipation of the pair restart from the law's value at zero
opening; the change of the face's stored energy (t_start^2 / 2K per area) is booked with the
energy insertions put in (the ledger's ``inserted`` row).

The traction a pair starts from is the force the bulk carried through the vertex per tributary
area (a nodal stress), not the strength: near a stress concentration it exceeds sigma_c, and the
law then starts from it (its envelope holds G_c whatever t_start is). Lumped-quadrature laws
only (every built-in extrinsic law); a law with consistent weights keeps the insertion traction.

Runs at splits only, in numpy (a few faces per event).
"""
from __future__ import annotations

import numpy as np


def separated_pairs(corners: np.ndarray, node_before: np.ndarray, node_after: np.ndarray) -> np.ndarray:
    """(k, 3) bool: the pairs of faces ``corners`` (k, 2, 3) that shared a node before and not after."""
    q0, p0 = node_before[corners[:, 0, :]], node_before[corners[:, 1, :]]
    q1, p1 = node_after[corners[:, 0, :]], node_after[corners[:, 1, :]]
    return (q0 == p0) & (q1 != p1)


def face_frames(X: np.ndarray, u: np.ndarray, owner: np.ndarray, partner: np.ndarray):
    """(n, a, b), each (k, 3): the kernels' frame of faces with pair nodes owner / partner (k, 3):
    from the mid-surface, n = e1 x e2 / |.|, a = e1 / |e1|, b = n x a (``codegen._Gen.frame``)."""
    mid = X[:, owner] + 0.5 * (u[:, owner] + u[:, partner])  # (3, k, 3)
    e1 = (mid[:, :, 1] - mid[:, :, 0]).T
    e2 = (mid[:, :, 2] - mid[:, :, 0]).T
    n = np.cross(e1, e2)
    n /= np.linalg.norm(n, axis=1)[:, None]
    a = e1 / np.linalg.norm(e1, axis=1)[:, None]
    return n, a, np.cross(n, a)


def balancing_tractions(node_forces: np.ndarray, mass: np.ndarray, parent_of_new: np.ndarray, n_old: int,
                        q: np.ndarray, p: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(m, 3) global tractions T of the m new pairs (owner node q, partner node p, weight w), such
    that every copy of a split node keeps the node's acceleration (module docstring).

    ``node_forces`` (3, N): each node's forces after the split without the new pairs;
    ``parent_of_new`` (N - n_old,): the node each new node (n_old, n_old + 1, ...) was split from."""
    T = np.zeros((q.shape[0], 3))
    group = np.arange(mass.shape[0])
    group[n_old:] = parent_of_new
    for g in np.unique(group[q]):
        members = np.concatenate([[g], n_old + np.nonzero(parent_of_new == g)[0]])
        on = group[q] == g
        local = {int(n): k for k, n in enumerate(members)}
        qi = np.array([local[int(x)] for x in q[on]])
        pi = np.array([local[int(x)] for x in p[on]])
        m = mass[members]
        f = node_forces[:, members].T  # (c, 3)
        C = (m / m.sum())[:, None] * f.sum(axis=0)[None, :] - f
        c = members.size
        L = np.zeros((c, c))
        np.add.at(L, (qi, qi), w[on])
        np.add.at(L, (pi, pi), w[on])
        np.add.at(L, (qi, pi), -w[on])
        np.add.at(L, (pi, qi), -w[on])
        phi = np.linalg.lstsq(L, C, rcond=None)[0]  # L is singular (a constant phi): least norm
        T[on] = phi[qi] - phi[pi]
    return T


__all__ = ["separated_pairs", "face_frames", "balancing_tractions"]
