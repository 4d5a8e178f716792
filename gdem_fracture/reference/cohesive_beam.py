"""Implicit reference of the cohesive-crack notched beam in three-point bending.

An independent quasi-static computation of the *same* cohesive-crack model that the particle
engine runs on a notched beam (continuum linear tets, cohesive springs on the ligament only,
Newton at each displacement step), for any beam of the ``notched_beam`` generator: span, depth,
thickness, notch, overhang are arguments. It separates what the traction-separation law gives
from what the explicit particle engine adds; for Petersson's beam it is also a check of the law
against the published points (``reference.fracture.PETERSSON``).

No engine state is used: the beam is meshed here (``mesh.beams.build_notched_beam``, one tet
layer through the thickness), the element stiffness is the engine's continuum one.
"""
from __future__ import annotations

import math

import numpy as np

#: the reference is computed on this mesh (converged within ~1 % for the linear law on
#: Petersson's beam: element 0.04/0.02/0.01 m with band 0.01/0.005/0.0025 m give 831/816/812 N
#: at 0.365 mm); for another beam the sizes are scaled with its depth (``reference_mesh``)
REFERENCE_MESH = {"element_size": 0.02, "band_size": 0.005, "band_width": 0.04}

SOFTENINGS = ("linear", "exponential", "xu_needleman", "petersson")


def softening_of(law_name: str) -> str:
    """The softening shape of :func:`cohesive_reference` that matches an engine bond law."""
    if law_name == "exponential":
        return "xu_needleman"
    if law_name == "petersson_bilinear":
        return "petersson"
    return "exponential" if "exponential" in law_name else "linear"


def reference_mesh(depth: float, base: dict | None = None) -> dict:
    """REFERENCE_MESH (sizes for Petersson's 0.2 m deep beam) scaled to a beam of ``depth``."""
    base = dict(base or REFERENCE_MESH)
    s = depth / 0.2
    return {k: float(v) if s == 1.0 else float(v) * s for k, v in base.items()}


def cohesive_reference(E=30e9, nu=0.2, f_t=3.33e6, G_F=124.0, softening="linear", span=2.0, depth=0.2,
                       thickness=0.05, notch_depth=0.1, notch_width=0.005, overhang=0.0, element_size=0.02,
                       band_size=0.005, band_width=0.04, d_max=1.0e-3, n_steps=200, penalty=None,
                       plane_strain: bool = False) -> dict:
    """Quasi-static load-deflection curve of the cohesive-crack notched beam in three-point
    bending: half beam (symmetry at x = 0) of continuum linear tets, one layer through the
    thickness (plane stress, or with ``plane_strain`` u_z = 0 everywhere), linear-elastic
    everywhere except cohesive springs on the ligament nodes (lumped areas, mode I), the body
    condensed onto the ligament dofs, displacement control at the load line (x = 0, y = depth),
    supports at the bottom lines x = -+span/2, Newton with line search at each step.

    ``softening``: "linear" (the bilinear/linear-softening laws: f_t to 0 at 2 G_F / f_t),
    "exponential" (f_t exp(-f_t w / G_F) after the penalty branch), "petersson" (Petersson's
    bilinear softening) or "xu_needleman" (the engine's exponential law: e f_t (w / d_n)
    exp(-w / d_n), G_F = e f_t d_n, no penalty branch). ``penalty`` the elastic branch (N/m^3),
    default 1000 E / band_size (rigid). Returns dict deflection (m), P (N), mesh, softening,
    geometry."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    from gdem_fracture.kernels.tet_element import lame
    from gdem_fracture.linear_stiffness import element_stiffness
    from gdem_fracture.mesh.beams import build_notched_beam
    from gdem_fracture.particles import TetGeometry

    if softening not in SOFTENINGS:
        raise ValueError(f"softening must be one of {', '.join(SOFTENINGS)}, got {softening!r}")
    m = build_notched_beam(span=span, depth=depth, thickness=thickness, notch_depth=notch_depth,
                           notch_width=notch_width, overhang=overhang, element_size=element_size,
                           band_size=band_size, band_width=band_width, layers_through_thickness=1)
    P0, tets = m.points, m.tets
    right = tets[P0[tets].mean(axis=1)[:, 0] > 0]
    used = np.unique(right)
    idx = -np.ones(len(P0), np.int64)
    idx[used] = np.arange(used.size)
    X = P0[used]
    n = X.shape[0]

    class _M:
        points, tets = X, idx[right]

    g = TetGeometry.from_mesh(_M)
    lam, mu = lame(E, nu)
    Ke = element_stiffness(g, lam, mu)
    T = Ke.shape[0]
    dofs = (3 * _M.tets[:, :, None] + np.arange(3)).reshape(T, 12)
    K = sp.coo_matrix((Ke.ravel(), (np.repeat(dofs, 12, axis=1).ravel(), np.tile(dofs, (1, 12)).ravel())),
                      shape=(3 * n, 3 * n)).tocsr()
    tol = 1e-9 * max(span, depth)
    lig = np.flatnonzero((np.abs(X[:, 0]) < tol) & (X[:, 1] >= notch_depth - tol))
    tris = idx[m.groups["ligament"].entities]
    p = X[tris]
    a = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    area = np.zeros(n)
    for k in range(3):
        np.add.at(area, tris[:, k], a / 3.0)
    A = area[lig]
    Kp = penalty if penalty else 1e3 * E / band_size
    if softening == "xu_needleman":  # no elastic branch: the law's own initial slope
        Kp = math.e ** 2 * f_t ** 2 / G_F
    K = K + sp.coo_matrix((2 * Kp * A, (3 * lig, 3 * lig)), shape=(3 * n, 3 * n)).tocsr()
    load = idx[np.asarray(m.groups["load_line"].entities).ravel()]
    sup = idx[np.asarray(m.groups["support_right_line"].entities).ravel()]
    load, sup = load[load >= 0], sup[sup >= 0]
    fixed = np.zeros(3 * n, bool)
    fixed[3 * sup + 1] = fixed[3 * sup + 2] = fixed[3 * load + 1] = True
    if plane_strain:
        fixed[2::3] = True
    free = np.flatnonzero(~fixed)
    pos = -np.ones(3 * n, np.int64)
    pos[free] = np.arange(free.size)
    lu = spl.splu(K[free][:, free].tocsc())
    ud = np.zeros(3 * n)
    ud[3 * load + 1] = -1.0
    ud[free] = lu.solve(-(K[free][:, fixed] @ ud[fixed]))
    rhs = np.zeros((free.size, lig.size))
    rhs[pos[3 * lig], np.arange(lig.size)] = 1.0
    Ul = lu.solve(rhs)
    Gm = Ul[pos[3 * lig], :]
    u0 = ud[3 * lig]
    Kl = K[3 * load + 1]
    R0 = -(Kl @ ud).sum()
    Uf = np.zeros((3 * n, lig.size))
    Uf[free] = Ul
    Rf = -(Kl @ Uf).sum(axis=0)
    env, denv = _envelope(softening, f_t, G_F, Kp)

    def trac(w, wm):
        s_old = np.where(wm > 0, env(wm) / np.maximum(wm, 1e-300), Kp)
        up = w > wm
        t = np.where(w <= 0, Kp * w, np.where(up, env(w), s_old * w))
        dt = np.where(w <= 0, Kp, np.where(up, denv(w), s_old))
        return t, dt

    u = np.zeros(lig.size)
    wm = np.zeros(lig.size)
    I = np.eye(lig.size)
    defl, load_out = [0.0], [0.0]
    for k in range(1, n_steps + 1):
        d = d_max * k / n_steps

        def resid(uu):
            t, dt = trac(2 * uu, wm)
            return uu - (d * u0 - Gm @ (A * (t - 2 * Kp * uu))), dt

        res, dt = resid(u)
        for _ in range(200):
            du = np.linalg.solve(I + Gm * (2 * A * (dt - Kp))[None, :], -res)
            r0, step = np.linalg.norm(res), 1.0
            while True:
                res1, dt1 = resid(u + step * du)
                if np.linalg.norm(res1) < (1 - 1e-4 * step) * r0 or step < 1e-6:
                    break
                step *= 0.5
            u, res, dt = u + step * du, res1, dt1
            if np.linalg.norm(res) <= 1e-12 * max(np.abs(u).max(), 1e-30):
                break
        w = 2 * u
        t, _ = trac(w, wm)
        wm = np.maximum(wm, w)
        defl.append(d)
        load_out.append(2.0 * (R0 * d + Rf @ (-A * (t - Kp * w))))
    return {"deflection": np.array(defl), "P": np.array(load_out), "softening": softening,
            "mesh": {"element_size": element_size, "band_size": band_size, "band_width": band_width,
                     "notch_width": notch_width, "n_ligament_nodes": int(lig.size)},
            "geometry": {"span": span, "depth": depth, "thickness": thickness, "notch_depth": notch_depth,
                         "notch_width": notch_width, "overhang": overhang, "plane_strain": bool(plane_strain)}}


def _envelope(softening: str, f_t: float, G_F: float, Kp: float):
    """(t(w), dt/dw(w)) of the monotonic traction envelope of ``softening``."""
    w0 = f_t / Kp
    if softening == "linear":
        wf = 2.0 * G_F / f_t

        def env(w):
            return np.where(w <= w0, Kp * w, np.clip(f_t * (wf - w) / (wf - w0), 0.0, None))

        def denv(w):
            return np.where(w <= w0, Kp, np.where(w < wf, -f_t / (wf - w0), 0.0))
    elif softening == "xu_needleman":  # t = e f_t (w / dn) exp(-w / dn), G_F = e f_t dn, cut at 10 dn
        dn = G_F / (math.e * f_t)

        def env(w):
            x = np.maximum(w, 0.0) / dn
            return np.where(x < 10.0, math.e * f_t * x * np.exp(-x), 0.0)

        def denv(w):
            x = np.maximum(w, 0.0) / dn
            return np.where(x < 10.0, math.e * f_t / dn * (1.0 - x) * np.exp(-x), 0.0)
    elif softening == "petersson":  # Petersson's bilinear softening: f_t -> f_t/3 -> 0, kink 0.8, end 3.6 G'/f_t
        gp = G_F - 0.5 * f_t * w0
        w1, wc = w0 + 0.8 * gp / f_t, w0 + 3.6 * gp / f_t
        s1, s2 = f_t / 3.0, f_t

        def env(w):
            return np.where(w <= w0, Kp * w, np.where(w <= w1, s2 + (s1 - s2) * (w - w0) / (w1 - w0),
                                                      np.clip(s1 * (wc - w) / (wc - w1), 0.0, None)))

        def denv(w):
            return np.where(w <= w0, Kp, np.where(w <= w1, (s1 - s2) / (w1 - w0),
                                                  np.where(w < wc, -s1 / (wc - w1), 0.0)))
    else:  # exponential
        gt = G_F - 0.5 * f_t * w0

        def env(w):
            return np.where(w <= w0, Kp * w, f_t * np.exp(-f_t * (w - w0) / gt))

        def denv(w):
            return np.where(w <= w0, Kp, -f_t * f_t / gt * np.exp(-f_t * (w - w0) / gt))
    return env, denv


__all__ = ["REFERENCE_MESH", "SOFTENINGS", "cohesive_reference", "reference_mesh", "softening_of"]
