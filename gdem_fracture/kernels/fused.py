"""Fused full step of the common particle scene: linear frame-free bonds, no history, no failure.

One sweep over the tets per time step does everything a step needs (forces at u_k, the two
half kicks of velocity Verlet and the drift), so each tet's data streams through the core once:

    f_k       = element(u_k) + bonds(u_k)          (each tet its own side of its bonds)
    v_{k+1/2} = (v_{k-1/2} + s f_k) + s f_k        (s = dt / 2m: the same two half kicks as
                                                    the staged step, in the same order)
    u_{k+1}   = u_k + dt v_{k+1/2}                 (into the *other* u buffer)

The bonds read the partner tets' nodes of u_k while other threads write u_{k+1}, so u is
double-buffered: each tet writes only its own four nodes of the other buffer, nothing is
scattered, there are no races, and the result does not depend on the thread count (each tet
does the same float operations whichever thread runs it). The forces never go to memory: a
block of tets computes and uses them in one loop (small meshes), or, on large meshes, computes
them into a per-block scratch that stays in cache and then updates (see ``sweep``). The velocity holds v_{k+1/2} between sweeps (the integrator gets
v at whole steps back at the end of a stretch of steps, see ``ExplicitIntegrator``).

Bytes streamed per tet and sweep (float64 unless noted):
    u_k own nodes 96 (read) + u_{k+1} 96 (write) + v 192 (read + write)
    + shape gradients and volume 80 + partner indices 48 (int32)
    + inverse mass 8 (one per tet: its four nodes have the same lumped mass)  = 520 bytes.
The bond coefficients A/12 are not stored: each tet computes them from its own geometry
(A_f = 3 V |grad N_f| for the face opposite node f), equal to the stored face areas to
round-off (so action and reaction of a bond agree to round-off rather than bitwise); a face
without a bond pairs its nodes with themselves (zero opening, zero force).
The partner nodes are gathered from u_k; with tets sorted along the long axis they are
neighbours in memory and are (nearly always) in cache already.

External nodal loads (tractions) are applied after the sweep as a sparse correction of the
loaded nodes (their velocity and new position), which also books the loads' work.

While no load acts, ``DEPTH`` steps go in one pass over memory (``sweep_deep``, temporal
blocking): the later steps follow the first a few blocks behind, on data still in cache, with
each tet's float operations those of single sweeps (bitwise the same result). Partner nodes are
gathered through unsigned indices (``kernels.kernel_index``). Where the mesh's own row length
would crowd the cache sets, the sweeps run on padded rows (``slot_stride``, ``FusedStepper``).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from gdem_fracture.kernels.continuum import bsr_sweep
from gdem_fracture.kernels.tet_element import tet_kernel

# the bytes listed in the module docstring: u own 12, u next 12, v 2 x 12, geometry 10,
# inverse mass 1 (float64); partners 12 (int32)
BYTES_PER_TET_STEP = 8 * (12 + 12 + 24 + 10 + 1) + 4 * 12

BLOCK = 1024  # tets per parallel block (the block's streams stay well inside L2)
# Up to this many tets one loop per block does everything (fastest while the arrays are mostly in
# cache); above, three stages per block (fewer arrays streaming at once: see ``sweep_staged``).
ONEPASS_MAX_TETS = 250_000
# Steps per pass over memory while no load acts (``sweep_deep``). On the 99,900-tet bar 4 steps
# per pass took 82.6 -> 64.5 ns per tet-step on 1 thread and 45.8 -> 35.4 on 2 (AMD EPYC, AVX2;
# `python benchmarks/bench_temporal_blocking.py [--threads 2]`); at 1M tets the gain was within
# the machine's noise. Even: a pass ends in the buffer it started from.
DEPTH = 4
# Below this many blocks the whole mesh (8k tets: 4 MB) stays in the last-level cache anyway and
# deep passes gained nothing (FusedStepper.advance with ``deep`` off / on, 1 thread: 8,232 tets
# 57 / 62 ns per tet-step, 30,000 tets 137 / 105).
DEEP_MIN_BLOCKS = 16


@nb.njit(inline="always", cache=True)
def _face(ux, uy, uz, p0, p1, p2, a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z, c, K, lumped):
    """Forces on the 3 own nodes of one face: pairs (own a_i, partner p_i), consistent or lumped."""
    r0x = K * (ux[p0] - a0x); r0y = K * (uy[p0] - a0y); r0z = K * (uz[p0] - a0z)
    r1x = K * (ux[p1] - a1x); r1y = K * (uy[p1] - a1y); r1z = K * (uz[p1] - a1z)
    r2x = K * (ux[p2] - a2x); r2y = K * (uy[p2] - a2y); r2z = K * (uz[p2] - a2z)
    if lumped:
        w = 4.0 * c
        return (w * r0x, w * r0y, w * r0z, w * r1x, w * r1y, w * r1z, w * r2x, w * r2y, w * r2z)
    sx = r0x + r1x + r2x
    sy = r0y + r1y + r2y
    sz = r0z + r1z + r2z
    return (c * (sx + r0x), c * (sy + r0y), c * (sz + r0z), c * (sx + r1x), c * (sy + r1y), c * (sz + r1z),
            c * (sx + r2x), c * (sy + r2y), c * (sz + r2z))


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def update_stage(ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                 vx0, vy0, vz0, vx1, vy1, vz1, vx2, vy2, vz2, vx3, vy3, vz3,
                 wx0, wy0, wz0, wx1, wy1, wz1, wx2, wy2, wz2, wx3, wy3, wz3,
                 fx0, fy0, fz0, fx1, fy1, fz1, fx2, fy2, fz2, fx3, fy3, fz3,
                 m0, m1, m2, m3, h, dt):
    """Stage 3 of a block: the two half kicks (v, in place) and the drift (into the next u, w)."""
    for t in range(m0.shape[0]):
        s = h * m0[t]
        f = fx0[t]; v = (vx0[t] + s * f) + s * f; vx0[t] = v; wx0[t] = ux0[t] + dt * v
        f = fy0[t]; v = (vy0[t] + s * f) + s * f; vy0[t] = v; wy0[t] = uy0[t] + dt * v
        f = fz0[t]; v = (vz0[t] + s * f) + s * f; vz0[t] = v; wz0[t] = uz0[t] + dt * v
        s = h * m1[t]
        f = fx1[t]; v = (vx1[t] + s * f) + s * f; vx1[t] = v; wx1[t] = ux1[t] + dt * v
        f = fy1[t]; v = (vy1[t] + s * f) + s * f; vy1[t] = v; wy1[t] = uy1[t] + dt * v
        f = fz1[t]; v = (vz1[t] + s * f) + s * f; vz1[t] = v; wz1[t] = uz1[t] + dt * v
        s = h * m2[t]
        f = fx2[t]; v = (vx2[t] + s * f) + s * f; vx2[t] = v; wx2[t] = ux2[t] + dt * v
        f = fy2[t]; v = (vy2[t] + s * f) + s * f; vy2[t] = v; wy2[t] = uy2[t] + dt * v
        f = fz2[t]; v = (vz2[t] + s * f) + s * f; vz2[t] = v; wz2[t] = uz2[t] + dt * v
        s = h * m3[t]
        f = fx3[t]; v = (vx3[t] + s * f) + s * f; vx3[t] = v; wx3[t] = ux3[t] + dt * v
        f = fy3[t]; v = (vy3[t] + s * f) + s * f; vy3[t] = v; wy3[t] = uy3[t] + dt * v
        f = fz3[t]; v = (vz3[t] + s * f) + s * f; vz3[t] = v; wz3[t] = uz3[t] + dt * v


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def _element_loop(ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                  fx0, fy0, fz0, fx1, fy1, fz1, fx2, fy2, fz2, fx3, fy3, fz3,
                  g0, g1, g2, g3, g4, g5, g6, g7, g8, volume, lam, mu, corotational):
    for t in range(volume.shape[0]):
        e = tet_kernel(ux0[t], uy0[t], uz0[t], ux1[t], uy1[t], uz1[t], ux2[t], uy2[t], uz2[t], ux3[t], uy3[t], uz3[t],
                       g0[t], g1[t], g2[t], g3[t], g4[t], g5[t], g6[t], g7[t], g8[t], volume[t], lam, mu,
                       corotational)
        fx0[t] = e[0]; fy0[t] = e[1]; fz0[t] = e[2]
        fx1[t] = e[3]; fy1[t] = e[4]; fz1[t] = e[5]
        fx2[t] = e[6]; fy2[t] = e[7]; fz2[t] = e[8]
        fx3[t] = e[9]; fy3[t] = e[10]; fz3[t] = e[11]


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def element_stage(ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                  fx0, fy0, fz0, fx1, fy1, fz1, fx2, fy2, fz2, fx3, fy3, fz3,
                  g0, g1, g2, g3, g4, g5, g6, g7, g8, volume, lam, mu, corotational):
    """Stage 1 of a block: the tets' own forces (co-rotated or small strain) into the scratch f.
    One loop per element mode: with the run-time flag inside, LLVM computes both modes."""
    if corotational:
        _element_loop(ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                      fx0, fy0, fz0, fx1, fy1, fz1, fx2, fy2, fz2, fx3, fy3, fz3,
                      g0, g1, g2, g3, g4, g5, g6, g7, g8, volume, lam, mu, True)
    else:
        _element_loop(ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                      fx0, fy0, fz0, fx1, fy1, fz1, fx2, fy2, fz2, fx3, fy3, fz3,
                      g0, g1, g2, g3, g4, g5, g6, g7, g8, volume, lam, mu, False)


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def bond_stage(ux, uy, uz,
               ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
               fx0, fy0, fz0, fx1, fy1, fz1, fx2, fy2, fz2, fx3, fy3, fz3,
               g0, g1, g2, g3, g4, g5, g6, g7, g8, volume,
               p00, p01, p02, p10, p11, p12, p20, p21, p22, p30, p31, p32, K, lumped):
    """Stage 2 of a block: each tet's side of its bonds added to the scratch f, from u (own slots
    ux0.. and whole rows ux, uy, uz, gathered at the partner nodes p..). Face f's own nodes are
    FACE_NODES[f]: (1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)."""
    for t in range(volume.shape[0]):
        a0x = ux0[t]; a0y = uy0[t]; a0z = uz0[t]
        a1x = ux1[t]; a1y = uy1[t]; a1z = uz1[t]
        a2x = ux2[t]; a2y = uy2[t]; a2z = uz2[t]
        a3x = ux3[t]; a3y = uy3[t]; a3z = uz3[t]
        # bond coefficient A/12 of face f (opposite node f) from the tet's own geometry:
        # A_f = 3 V |grad N_f|. A face without a bond pairs its nodes with themselves (zero force)
        V4 = 0.25 * volume[t]
        q1 = g0[t]; q2 = g1[t]; q3 = g2[t]; q4 = g3[t]; q5 = g4[t]; q6 = g5[t]; q7 = g6[t]; q8 = g7[t]; q9 = g8[t]
        z0 = q1 + q4 + q7; z1 = q2 + q5 + q8; z2 = q3 + q6 + q9
        c0 = V4 * (z0 * z0 + z1 * z1 + z2 * z2) ** 0.5
        c1 = V4 * (q1 * q1 + q2 * q2 + q3 * q3) ** 0.5
        c2 = V4 * (q4 * q4 + q5 * q5 + q6 * q6) ** 0.5
        c3 = V4 * (q7 * q7 + q8 * q8 + q9 * q9) ** 0.5
        # face 0: nodes 1, 2, 3
        b = _face(ux, uy, uz, p00[t], p01[t], p02[t], a1x, a1y, a1z, a2x, a2y, a2z, a3x, a3y, a3z, c0, K, lumped)
        gx1 = b[0]; gy1 = b[1]; gz1 = b[2]
        gx2 = b[3]; gy2 = b[4]; gz2 = b[5]
        gx3 = b[6]; gy3 = b[7]; gz3 = b[8]
        # face 1: nodes 0, 3, 2
        b = _face(ux, uy, uz, p10[t], p11[t], p12[t], a0x, a0y, a0z, a3x, a3y, a3z, a2x, a2y, a2z, c1, K, lumped)
        gx0 = b[0]; gy0 = b[1]; gz0 = b[2]
        gx3 += b[3]; gy3 += b[4]; gz3 += b[5]
        gx2 += b[6]; gy2 += b[7]; gz2 += b[8]
        # face 2: nodes 0, 1, 3
        b = _face(ux, uy, uz, p20[t], p21[t], p22[t], a0x, a0y, a0z, a1x, a1y, a1z, a3x, a3y, a3z, c2, K, lumped)
        gx0 += b[0]; gy0 += b[1]; gz0 += b[2]
        gx1 += b[3]; gy1 += b[4]; gz1 += b[5]
        gx3 += b[6]; gy3 += b[7]; gz3 += b[8]
        # face 3: nodes 0, 2, 1
        b = _face(ux, uy, uz, p30[t], p31[t], p32[t], a0x, a0y, a0z, a2x, a2y, a2z, a1x, a1y, a1z, c3, K, lumped)
        gx0 += b[0]; gy0 += b[1]; gz0 += b[2]
        gx2 += b[3]; gy2 += b[4]; gz2 += b[5]
        gx1 += b[6]; gy1 += b[7]; gz1 += b[8]
        fx0[t] += gx0; fy0[t] += gy0; fz0[t] += gz0
        fx1[t] += gx1; fy1[t] += gy1; fz1[t] += gz1
        fx2[t] += gx2; fy2[t] += gy2; fz2[t] += gz2
        fx3[t] += gx3; fy3[t] += gy3; fz3[t] += gz3


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def _sweep_loop(ux, uy, uz,
                ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                vx0, vy0, vz0, vx1, vy1, vz1, vx2, vy2, vz2, vx3, vy3, vz3,
                wx0, wy0, wz0, wx1, wy1, wz1, wx2, wy2, wz2, wx3, wy3, wz3,
                g0, g1, g2, g3, g4, g5, g6, g7, g8, volume,
                p00, p01, p02, p10, p11, p12, p20, p21, p22, p30, p31, p32,
                m0, m1, m2, m3, lam, mu, corotational, K, lumped, h, dt):
    for t in range(volume.shape[0]):
        a0x = ux0[t]; a0y = uy0[t]; a0z = uz0[t]
        a1x = ux1[t]; a1y = uy1[t]; a1z = uz1[t]
        a2x = ux2[t]; a2y = uy2[t]; a2z = uz2[t]
        a3x = ux3[t]; a3y = uy3[t]; a3z = uz3[t]
        # bond coefficient A/12 of face f (opposite node f) from the tet's own geometry:
        # A_f = 3 V |grad N_f|. A face without a bond pairs its nodes with themselves (zero force)
        V4 = 0.25 * volume[t]
        q1 = g0[t]; q2 = g1[t]; q3 = g2[t]; q4 = g3[t]; q5 = g4[t]; q6 = g5[t]; q7 = g6[t]; q8 = g7[t]; q9 = g8[t]
        z0 = q1 + q4 + q7; z1 = q2 + q5 + q8; z2 = q3 + q6 + q9
        c0 = V4 * (z0 * z0 + z1 * z1 + z2 * z2) ** 0.5
        c1 = V4 * (q1 * q1 + q2 * q2 + q3 * q3) ** 0.5
        c2 = V4 * (q4 * q4 + q5 * q5 + q6 * q6) ** 0.5
        c3 = V4 * (q7 * q7 + q8 * q8 + q9 * q9) ** 0.5
        e = tet_kernel(a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z, a3x, a3y, a3z,
                       g0[t], g1[t], g2[t], g3[t], g4[t], g5[t], g6[t], g7[t], g8[t], volume[t], lam, mu,
                       corotational)
        # face 0: nodes 1, 2, 3
        b = _face(ux, uy, uz, p00[t], p01[t], p02[t], a1x, a1y, a1z, a2x, a2y, a2z, a3x, a3y, a3z, c0, K, lumped)
        gx1 = b[0]; gy1 = b[1]; gz1 = b[2]
        gx2 = b[3]; gy2 = b[4]; gz2 = b[5]
        gx3 = b[6]; gy3 = b[7]; gz3 = b[8]
        # face 1: nodes 0, 3, 2
        b = _face(ux, uy, uz, p10[t], p11[t], p12[t], a0x, a0y, a0z, a3x, a3y, a3z, a2x, a2y, a2z, c1, K, lumped)
        gx0 = b[0]; gy0 = b[1]; gz0 = b[2]
        gx3 += b[3]; gy3 += b[4]; gz3 += b[5]
        gx2 += b[6]; gy2 += b[7]; gz2 += b[8]
        # face 2: nodes 0, 1, 3
        b = _face(ux, uy, uz, p20[t], p21[t], p22[t], a0x, a0y, a0z, a1x, a1y, a1z, a3x, a3y, a3z, c2, K, lumped)
        gx0 += b[0]; gy0 += b[1]; gz0 += b[2]
        gx1 += b[3]; gy1 += b[4]; gz1 += b[5]
        gx3 += b[6]; gy3 += b[7]; gz3 += b[8]
        # face 3: nodes 0, 2, 1
        b = _face(ux, uy, uz, p30[t], p31[t], p32[t], a0x, a0y, a0z, a2x, a2y, a2z, a1x, a1y, a1z, c3, K, lumped)
        gx0 += b[0]; gy0 += b[1]; gz0 += b[2]
        gx2 += b[3]; gy2 += b[4]; gz2 += b[5]
        gx1 += b[6]; gy1 += b[7]; gz1 += b[8]
        # total force, the two half kicks, the drift
        s = h * m0[t]
        fx = e[0] + gx0; fy = e[1] + gy0; fz = e[2] + gz0
        v = (vx0[t] + s * fx) + s * fx; vx0[t] = v; wx0[t] = a0x + dt * v
        v = (vy0[t] + s * fy) + s * fy; vy0[t] = v; wy0[t] = a0y + dt * v
        v = (vz0[t] + s * fz) + s * fz; vz0[t] = v; wz0[t] = a0z + dt * v
        s = h * m1[t]
        fx = e[3] + gx1; fy = e[4] + gy1; fz = e[5] + gz1
        v = (vx1[t] + s * fx) + s * fx; vx1[t] = v; wx1[t] = a1x + dt * v
        v = (vy1[t] + s * fy) + s * fy; vy1[t] = v; wy1[t] = a1y + dt * v
        v = (vz1[t] + s * fz) + s * fz; vz1[t] = v; wz1[t] = a1z + dt * v
        s = h * m2[t]
        fx = e[6] + gx2; fy = e[7] + gy2; fz = e[8] + gz2
        v = (vx2[t] + s * fx) + s * fx; vx2[t] = v; wx2[t] = a2x + dt * v
        v = (vy2[t] + s * fy) + s * fy; vy2[t] = v; wy2[t] = a2y + dt * v
        v = (vz2[t] + s * fz) + s * fz; vz2[t] = v; wz2[t] = a2z + dt * v
        s = h * m3[t]
        fx = e[9] + gx3; fy = e[10] + gy3; fz = e[11] + gz3
        v = (vx3[t] + s * fx) + s * fx; vx3[t] = v; wx3[t] = a3x + dt * v
        v = (vy3[t] + s * fy) + s * fy; vy3[t] = v; wy3[t] = a3y + dt * v
        v = (vz3[t] + s * fz) + s * fz; vz3[t] = v; wz3[t] = a3z + dt * v


@nb.njit(cache=True, error_model="numpy", boundscheck=False, _noalias=True)
def sweep_block(ux, uy, uz,
                ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                vx0, vy0, vz0, vx1, vy1, vz1, vx2, vy2, vz2, vx3, vy3, vz3,
                wx0, wy0, wz0, wx1, wy1, wz1, wx2, wy2, wz2, wx3, wy3, wz3,
                g0, g1, g2, g3, g4, g5, g6, g7, g8, volume,
                p00, p01, p02, p10, p11, p12, p20, p21, p22, p30, p31, p32,
                m0, m1, m2, m3, lam, mu, corotational, K, lumped, h, dt):
    """One block of tets: u (own slots ux0.. and whole rows ux, uy, uz for the partners) ->
    v (vx0.., updated in place) and the next u (wx0..). Face f's own nodes are FACE_NODES[f]:
    (1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1).
    One loop per element mode: with the run-time flag inside, LLVM computes both modes."""
    if corotational:
        _sweep_loop(ux, uy, uz,
                    ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                    vx0, vy0, vz0, vx1, vy1, vz1, vx2, vy2, vz2, vx3, vy3, vz3,
                    wx0, wy0, wz0, wx1, wy1, wz1, wx2, wy2, wz2, wx3, wy3, wz3,
                    g0, g1, g2, g3, g4, g5, g6, g7, g8, volume,
                    p00, p01, p02, p10, p11, p12, p20, p21, p22, p30, p31, p32,
                    m0, m1, m2, m3, lam, mu, True, K, lumped, h, dt)
    else:
        _sweep_loop(ux, uy, uz,
                    ux0, uy0, uz0, ux1, uy1, uz1, ux2, uy2, uz2, ux3, uy3, uz3,
                    vx0, vy0, vz0, vx1, vy1, vz1, vx2, vy2, vz2, vx3, vy3, vz3,
                    wx0, wy0, wz0, wx1, wy1, wz1, wx2, wy2, wz2, wx3, wy3, wz3,
                    g0, g1, g2, g3, g4, g5, g6, g7, g8, volume,
                    p00, p01, p02, p10, p11, p12, p20, p21, p22, p30, p31, p32,
                    m0, m1, m2, m3, lam, mu, False, K, lumped, h, dt)


@nb.njit(inline="always", cache=True)
def block_views(src, dst, v, inv_m4, T, blk):
    """(3, 4, T) views of u_k, u_k+1 and v, the inverse-mass row of each slot (one shared row or
    four), and the tet range of block blk."""
    four = inv_m4.shape[0] == 4
    lo = blk * BLOCK
    S = src.shape[1] // 4
    return (src.reshape((3, 4, S)), dst.reshape((3, 4, S)), v.reshape((3, 4, S)), 1 if four else 0,
            2 if four else 0, 3 if four else 0, lo, min(T, lo + BLOCK))


@nb.njit(cache=True)
def block_onepass(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, blk):
    """One fused step of block ``blk``: src (u_k) -> dst (u_k+1), v in place, as one loop over the
    block's tets (``sweep_block``)."""
    U, W, V, r1, r2, r3, lo, hi = block_views(src, dst, v, inv_m4, volume.shape[0], blk)
    sweep_block(src[0], src[1], src[2],
                U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi], U[2, 1, lo:hi],
                U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi], U[1, 3, lo:hi], U[2, 3, lo:hi],
                V[0, 0, lo:hi], V[1, 0, lo:hi], V[2, 0, lo:hi], V[0, 1, lo:hi], V[1, 1, lo:hi], V[2, 1, lo:hi],
                V[0, 2, lo:hi], V[1, 2, lo:hi], V[2, 2, lo:hi], V[0, 3, lo:hi], V[1, 3, lo:hi], V[2, 3, lo:hi],
                W[0, 0, lo:hi], W[1, 0, lo:hi], W[2, 0, lo:hi], W[0, 1, lo:hi], W[1, 1, lo:hi], W[2, 1, lo:hi],
                W[0, 2, lo:hi], W[1, 2, lo:hi], W[2, 2, lo:hi], W[0, 3, lo:hi], W[1, 3, lo:hi], W[2, 3, lo:hi],
                grad[0, lo:hi], grad[1, lo:hi], grad[2, lo:hi], grad[3, lo:hi], grad[4, lo:hi],
                grad[5, lo:hi], grad[6, lo:hi], grad[7, lo:hi], grad[8, lo:hi], volume[lo:hi],
                pfix[0, lo:hi], pfix[1, lo:hi], pfix[2, lo:hi], pfix[3, lo:hi], pfix[4, lo:hi],
                pfix[5, lo:hi], pfix[6, lo:hi], pfix[7, lo:hi], pfix[8, lo:hi], pfix[9, lo:hi],
                pfix[10, lo:hi], pfix[11, lo:hi],
                inv_m4[0, lo:hi], inv_m4[r1, lo:hi], inv_m4[r2, lo:hi], inv_m4[r3, lo:hi],
                lam, mu, corotational, K, lumped, h, dt)


@nb.njit(cache=True)
def block_element(U, F, f0, grad, volume, lam, mu, corotational, lo, hi):
    """Stage 1 of the tets lo..hi-1: their own forces into the columns f0.. of F (12 rows: fx0,
    fy0, fz0, fx1, ...); U: u viewed (3, 4, S)."""
    g = f0 + hi - lo
    element_stage(U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi], U[2, 1, lo:hi],
                  U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi], U[1, 3, lo:hi], U[2, 3, lo:hi],
                  F[0, f0:g], F[1, f0:g], F[2, f0:g], F[3, f0:g], F[4, f0:g], F[5, f0:g],
                  F[6, f0:g], F[7, f0:g], F[8, f0:g], F[9, f0:g], F[10, f0:g], F[11, f0:g],
                  grad[0, lo:hi], grad[1, lo:hi], grad[2, lo:hi], grad[3, lo:hi], grad[4, lo:hi],
                  grad[5, lo:hi], grad[6, lo:hi], grad[7, lo:hi], grad[8, lo:hi], volume[lo:hi], lam, mu, corotational)


@nb.njit(cache=True)
def block_bonds(src, U, F, f0, grad, volume, pfix, K, lumped, lo, hi):
    """Stage 2 of the tets lo..hi-1: their side of their bonds added to the columns f0.. of F,
    the partners gathered from the whole rows of src (u)."""
    g = f0 + hi - lo
    bond_stage(src[0], src[1], src[2],
               U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi], U[2, 1, lo:hi],
               U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi], U[1, 3, lo:hi], U[2, 3, lo:hi],
               F[0, f0:g], F[1, f0:g], F[2, f0:g], F[3, f0:g], F[4, f0:g], F[5, f0:g],
               F[6, f0:g], F[7, f0:g], F[8, f0:g], F[9, f0:g], F[10, f0:g], F[11, f0:g],
               grad[0, lo:hi], grad[1, lo:hi], grad[2, lo:hi], grad[3, lo:hi], grad[4, lo:hi],
               grad[5, lo:hi], grad[6, lo:hi], grad[7, lo:hi], grad[8, lo:hi], volume[lo:hi],
               pfix[0, lo:hi], pfix[1, lo:hi], pfix[2, lo:hi], pfix[3, lo:hi], pfix[4, lo:hi],
               pfix[5, lo:hi], pfix[6, lo:hi], pfix[7, lo:hi], pfix[8, lo:hi], pfix[9, lo:hi],
               pfix[10, lo:hi], pfix[11, lo:hi], K, lumped)


@nb.njit(cache=True)
def block_update(U, V, W, F, f0, inv_m4, r1, r2, r3, h, dt, lo, hi):
    """Stage 3 of the tets lo..hi-1: the half kicks (V) and the drift (into W) with the forces in
    the columns f0.. of F (the views and mass rows of ``block_views``)."""
    g = f0 + hi - lo
    update_stage(U[0, 0, lo:hi], U[1, 0, lo:hi], U[2, 0, lo:hi], U[0, 1, lo:hi], U[1, 1, lo:hi], U[2, 1, lo:hi],
                 U[0, 2, lo:hi], U[1, 2, lo:hi], U[2, 2, lo:hi], U[0, 3, lo:hi], U[1, 3, lo:hi], U[2, 3, lo:hi],
                 V[0, 0, lo:hi], V[1, 0, lo:hi], V[2, 0, lo:hi], V[0, 1, lo:hi], V[1, 1, lo:hi], V[2, 1, lo:hi],
                 V[0, 2, lo:hi], V[1, 2, lo:hi], V[2, 2, lo:hi], V[0, 3, lo:hi], V[1, 3, lo:hi], V[2, 3, lo:hi],
                 W[0, 0, lo:hi], W[1, 0, lo:hi], W[2, 0, lo:hi], W[0, 1, lo:hi], W[1, 1, lo:hi], W[2, 1, lo:hi],
                 W[0, 2, lo:hi], W[1, 2, lo:hi], W[2, 2, lo:hi], W[0, 3, lo:hi], W[1, 3, lo:hi], W[2, 3, lo:hi],
                 F[0, f0:g], F[1, f0:g], F[2, f0:g], F[3, f0:g], F[4, f0:g], F[5, f0:g],
                 F[6, f0:g], F[7, f0:g], F[8, f0:g], F[9, f0:g], F[10, f0:g], F[11, f0:g],
                 inv_m4[0, lo:hi], inv_m4[r1, lo:hi], inv_m4[r2, lo:hi], inv_m4[r3, lo:hi], h, dt)


@nb.njit(cache=True)
def block_staged(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, blk):
    """``block_onepass`` in three loops: tet forces into a scratch f that stays in cache, bond
    forces added, the update (the same float operations: bitwise the same result)."""
    U, W, V, r1, r2, r3, lo, hi = block_views(src, dst, v, inv_m4, volume.shape[0], blk)
    F = np.empty((12, BLOCK + 16))  # rows staggered by 128 bytes (no 4K aliasing)
    block_element(U, F, 0, grad, volume, lam, mu, corotational, lo, hi)
    block_bonds(src, U, F, 0, grad, volume, pfix, K, lumped, lo, hi)
    block_update(U, V, W, F, 0, inv_m4, r1, r2, r3, h, dt, lo, hi)


@nb.njit(parallel=True, cache=True, error_model="numpy")
def sweep_onepass(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt):
    """``sweep`` as one loop per block (tets, bonds and update together): the fastest form while
    the mesh's arrays are (mostly) in cache."""
    n_blocks = (volume.shape[0] + BLOCK - 1) // BLOCK
    for blk in nb.prange(n_blocks):
        block_onepass(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, blk)


@nb.njit(parallel=True, cache=True, error_model="numpy")
def sweep_staged(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt):
    """``sweep`` for large meshes: each block runs in three stages -- tet forces into a per-block scratch f, bond forces added to
    it, the update -- rather than as one loop: one loop with all ~60 arrays streaming at once
    overwhelmed the hardware prefetchers (at 1M tets it ran at well under half the bandwidth).
    The later stages re-read the block's u and geometry from cache, not from memory."""
    n_blocks = (volume.shape[0] + BLOCK - 1) // BLOCK
    for blk in nb.prange(n_blocks):
        block_staged(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, blk)


@nb.njit(cache=True)
def _level(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, i, blk, staged):
    """Step k + i of block blk in a pass that starts from ua: even i reads ua, odd i reads ub."""
    src, dst = (ua, ub) if i % 2 == 0 else (ub, ua)
    if staged:
        block_staged(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, blk)
    else:
        block_onepass(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, blk)


@nb.njit(parallel=True, cache=True)
def sweep_deep(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, m, d, nchunks,
               staged):
    """d (even) steps in one pass over memory, from ua (u_k) back into ua (u_k+d): see ``DEPTH``.

    Level i (step k + i) of block j may run once level i - 1 has run on blocks up to j + m
    (every partner lies within m blocks, see ``FusedStepper``): then both what it reads (u_k+i
    of blocks j - m .. j + m) and what it overwrites (u_k+i-1 of block j, which level i - 1 of
    blocks j - m .. j + m read) are settled. So level i lags i*m blocks behind level 0 and the
    blocks in between are still in cache when the later levels reach them. Each of ``nchunks``
    threads runs the pipeline over its own contiguous range of blocks, leaving out the blocks
    within i*m of a boundary with another range at level i; after the barrier those are done
    level by level. Each block's steps are the float operations of single sweeps: the result is
    bitwise theirs, on any number of threads."""
    T = volume.shape[0]
    N = (T + BLOCK - 1) // BLOCK
    for c in nb.prange(nchunks):
        b0 = c * N // nchunks
        b1 = (c + 1) * N // nchunks
        for j in range(b0, b1 + (d - 1) * m):
            for i in range(d):
                jj = j - i * m
                lo = b0 + (i * m if c > 0 else 0)
                hi = b1 - (i * m if c < nchunks - 1 else 0)
                if jj >= lo and jj < hi:
                    _level(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, i, jj,
                           staged)
    for i in range(1, d):  # the seams between ranges, level by level
        n_seam = 2 * i * m
        for q in nb.prange((nchunks - 1) * n_seam):
            s = q // n_seam
            jj = (s + 1) * N // nchunks - i * m + q % n_seam
            _level(ua, ub, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, i, jj, staged)


@nb.njit(cache=True)
def deep_fits(n_tets, m, d, threads):
    """Whether passes of depth d pay and fit: the mesh is at least ``DEEP_MIN_BLOCKS`` blocks
    and each thread's range is larger than its seams."""
    n_blocks = (n_tets + BLOCK - 1) // BLOCK
    return m > 0 and n_blocks >= DEEP_MIN_BLOCKS and n_blocks >= 2 * threads * d * m


@nb.njit(cache=True)
def loads_off(amps, k, d):
    """No load acts from sweep k to sweep k + d (the amplitudes at their force times and the next)."""
    for j in range(amps.shape[0]):
        for q in range(k, k + d + 1):
            if amps[j, q] != 0.0:
                return False
    return True


@nb.njit(cache=True)
def sweep(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt):
    """One fused step (see the module docstring) for all tets; u, u_next, v: (3, 4T), node a*T + t;
    pfix (12, T) partner nodes in each face's FACE_NODES order (a face without a bond: its own nodes);
    inv_m4 (4, T) inverse nodal mass per slot, or (1, T) when the four slots share it.

    Two forms with the same float operations (bitwise the same result): one loop per block while
    the mesh is small, three stages per block above ``ONEPASS_MAX_TETS`` tets."""
    if volume.shape[0] <= ONEPASS_MAX_TETS:
        sweep_onepass(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt)
    else:
        sweep_staged(u, u_next, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt)


@nb.njit(cache=True)
def load_correction(u_next, v, inv_m, nodes, unit, amp, h, dt):
    """Sparse correction of the loaded nodes after a sweep that left the loads out: the load
    amp * unit enters both half kicks (2 h / m each) and so the drift."""
    for j in range(nodes.shape[0]):
        n = nodes[j]
        s = 2.0 * h * inv_m[n] * amp
        for c in range(3):
            dv = s * unit[c, j]
            v[c, n] += dv
            u_next[c, n] += dt * dv


@nb.njit(cache=True)
def unit_power(v, nodes, unit):
    p = 0.0
    for j in range(nodes.shape[0]):
        n = nodes[j]
        p += unit[0, j] * v[0, n] + unit[1, j] * v[1, n] + unit[2, j] * v[2, n]
    return p


@nb.njit(cache=True)
def _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum):
    """After sweep k: the loads' correction of their nodes, and their work (see ``run_onepass``)."""
    for j in range(load_ptr.shape[0] - 1):
        nodes = load_nodes[load_ptr[j]:load_ptr[j + 1]]
        unit = load_unit[:, load_ptr[j]:load_ptr[j + 1]]
        a = amps[j, k]
        if a != 0.0:
            load_correction(dst, v, inv_m, nodes, unit, a, h, dt)
        a_mid = 0.5 * (a + amps[j, k + 1])
        work[j] += a_mid * dt * unit_power(v, nodes, unit)
        asum[j] += dt * a_mid


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_onepass(n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, K, lumped, h, dt,
                load_nodes, load_unit, load_ptr, amps, work, asum):
    """n fused steps from ua (u_1) and v (v_{1/2}); returns 0 when u_{n+1} ends in ua, 1 when in ub.

    Loads j = 0..nl-1 are load_nodes[load_ptr[j]:load_ptr[j+1]] with unit forces load_unit (3, m);
    amps (nl, n + 1): their values at each sweep's force times and the next. Adds each load's work
    (trapezoidal rule, unit load power x amplitude) to work[j] and dt x amplitude to asum[j].
    (``run_onepass``, ``run_staged`` and ``run_deep`` differ in the sweep's form: separate functions,
    so that a process compiles only the form its mesh needs.)"""
    for k in range(n):
        src, dst = (ua, ub) if k % 2 == 0 else (ub, ua)
        sweep_onepass(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt)
        _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum)
    return n % 2


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_staged(n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, K, lumped, h, dt,
               load_nodes, load_unit, load_ptr, amps, work, asum):
    """``run_onepass`` with the large-mesh form of the sweep."""
    for k in range(n):
        src, dst = (ua, ub) if k % 2 == 0 else (ub, ua)
        sweep_staged(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt)
        _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum)
    return n % 2


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_deep(n, ua, ub, v, grad, volume, pfix, inv_m4, inv_m, lam, mu, corotational, K, lumped, h, dt,
             load_nodes, load_unit, load_ptr, amps, work, asum, m, threads, staged):
    """``run_onepass`` (``staged``: ``run_staged``) for meshes where ``deep_fits``: while no load
    acts, ``DEPTH`` steps at a time go in one pass (``sweep_deep``, its blocks in the run's form;
    m: the partner reach in blocks; threads: numba's thread count, as set for this run), bitwise
    the same as single sweeps."""
    k = 0
    while k < n:
        src, dst = (ua, ub) if k % 2 == 0 else (ub, ua)
        if k + DEPTH <= n and loads_off(amps, k, DEPTH):
            sweep_deep(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt, m, DEPTH,
                       threads, staged)
            k += DEPTH  # no load: its correction and its work over these steps are zero
            continue
        if staged:
            sweep_staged(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt)
        else:
            sweep_onepass(src, dst, v, grad, volume, pfix, inv_m4, lam, mu, corotational, K, lumped, h, dt)
        _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum)
        k += 1
    return n % 2


@nb.njit(cache=True, nogil=True)  # no GIL: the run's plotting import overlaps the loop
def run_continuum(n, ua, ub, v, indptr, indices, vals, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work,
                  asum):
    """``run_onepass`` for the small-strain continuum (assembled 3x3-block stiffness, shared nodes)."""
    for k in range(n):
        if k % 2 == 0:
            bsr_sweep(indptr, indices, vals, ua, ub, v, inv_m, h, dt)
            dst = ub
        else:
            bsr_sweep(indptr, indices, vals, ub, ua, v, inv_m, h, dt)
            dst = ua
        _after_sweep(k, dst, v, inv_m, h, dt, load_nodes, load_unit, load_ptr, amps, work, asum)
    return n % 2


def slot_stride(T: int) -> int:
    """Row length S >= T of the fused step's node arrays, laid out (3, 4, S): node a*S + t.

    In a (3, 4T) array the 12 slot rows (component c, local node a) start k*T doubles apart
    (k = 4c + a), and a block walks them in step, with those of u_k+1 and v: 36 streams. When
    the rows' starts fall on the same cache sets (8T bytes a multiple of 4 KB: T a multiple of
    512; less so of 256 or 128) the streams evict each other from L1 and L2: on its own rows the
    98,304-tet bar took 114.8 / 59.8 ns per tet-step on 1 / 2 threads, on padded rows 75.3 / 48.0,
    and the 99,900-tet bar 77.2 / 43.3 (one run of `python benchmarks/bench_step.py`, AMD EPYC).
    S spreads the row starts over distinct sets (at most two per 64-byte line of a 4 KB page);
    the nodes t = T..S-1 of each row are never read."""
    S = T
    while _rows_crowd(S):
        S += 8
    return S


def _rows_crowd(S: int) -> bool:
    lines: dict[int, int] = {}
    for k in range(12):
        line = (k * S % 512) // 8  # 4 KB = 512 doubles = 64 lines
        lines[line] = lines.get(line, 0) + 1
    return max(lines.values()) > 2


@nb.njit(cache=True)
def widen(buf, T, S):
    """(3, 4T) rows -> (3, 4S) rows in place (buf: at least 12 S doubles); backwards, last row first."""
    for k in range(11, 0, -1):
        for i in range(T - 1, -1, -1):
            buf[k * S + i] = buf[k * T + i]


@nb.njit(cache=True)
def narrow(buf, T, S):
    """The inverse of ``widen``: (3, 4S) rows -> (3, 4T) rows in place, first row first."""
    for k in range(1, 12):
        for i in range(T):
            buf[k * T + i] = buf[k * S + i]


def partner_reach_blocks(pfix: np.ndarray) -> int:
    """m: every tet's partners lie within m blocks of ``BLOCK`` tets of it (tet t's partner nodes
    are a*T + t'; the reach is max |t' - t|, rounded up to blocks)."""
    T = pfix.shape[1]
    if T == 0:
        return 0
    reach = 0
    for row in pfix:  # 12 rows: no (12, T) int64 temporary at 1M tets
        reach = max(reach, int(np.abs(row.astype(np.int64) % T - np.arange(T)).max()))
    return -(-reach // BLOCK) if reach else 1


class FusedStepper:
    """The fused step of a qualifying system (see ``qualifies``): a particle system, or the
    small-strain continuum (``kernels.continuum.bsr_sweep``: the same leapfrog on shared nodes).

    ``deep``: whether stretches without loads may go ``DEPTH`` steps per pass (``sweep_deep``).
    ``pad``: whether the sweeps may lay u, v out with a padded row length (``slot_stride``) where
    the mesh's own rows would crowd the cache sets; the arrays need room for it (``zeros``)."""

    deep = True
    pad = True

    def __init__(self, system, inv_m: np.ndarray):
        self.system = system
        self.inv_m = inv_m
        self._spare = None
        if system.kind == "continuum":  # small strain on the assembled stiffness
            return
        T = system.n_tets
        m4 = inv_m.reshape(4, T)
        # one value per tet (its four nodes have the same lumped mass) unless mass scaling
        # made the slots differ
        self.inv_m4 = np.ascontiguousarray(m4[:1] if np.all(m4 == m4[0]) else m4)
        self.K = linear_isotropic_stiffness(system.law, system._scalar_parameters())
        self.lumped = system.law.quadrature == "lumped"
        self.reach = partner_reach_blocks(system._pfix)
        self.stride = S = slot_stride(T)
        if S != T:  # the partner nodes and the nodal masses in the padded numbering
            p = system._pfix
            self._pfix_wide = (p + (p // T) * (S - T)).astype(p.dtype)
            self._inv_m_wide = np.zeros(4 * S)
            self._inv_m_wide.reshape(4, S)[:, :T] = m4

    def zeros(self) -> np.ndarray:
        """A (3, n_nodes) array of zeros with room behind it for the padded layout (``pad``)."""
        n = self.system.n_nodes
        if self.system.kind == "continuum" or self.stride == self.system.n_tets:
            return np.zeros((3, n))
        return np.zeros(12 * self.stride)[:3 * n].reshape(3, n)

    def _wide(self, a: np.ndarray):
        """The padded-layout buffer behind a (3, 4T) array made by ``zeros``, or None."""
        base = a.base
        need = 12 * self.stride
        if (isinstance(base, np.ndarray) and base.ndim == 1 and base.size >= need and base.dtype == a.dtype
                and a.flags.c_contiguous and base.ctypes.data == a.ctypes.data):
            return base[:need]
        return None

    def advance(self, n: int, u: np.ndarray, v: np.ndarray, h: float, dt: float, tractions, amps, spare=None):
        """n sweeps from u = u_1 and v = v_{1/2} (both in place: u ends as u_{n+1}, v as v_{n+1/2}).

        ``amps`` (n_loads, n + 1): each traction's value at the sweeps' force times and one more.
        ``spare``: a (3, 4T) array the sweeps may overwrite (the second u buffer; the integrator
        lends its force array, which the step recomputes afterwards); one is made if not given.
        When u, v and spare come from ``zeros`` and the mesh's rows crowd the cache sets, the
        sweeps run on padded rows made in place (``slot_stride``), undone before returning.
        Returns (work (n_loads,), sum of dt x mid-step amplitude (n_loads,))."""
        sy = self.system
        nl = len(tractions)
        if nl:
            nodes = np.concatenate([np.asarray(tr.nodes, dtype=np.int64) for tr in tractions])
            unit = np.ascontiguousarray(np.concatenate([tr.unit_force for tr in tractions], axis=1))
        else:
            nodes, unit = np.zeros(0, dtype=np.int64), np.zeros((3, 0))
        ptr = np.concatenate([[0], np.cumsum([len(tr.nodes) for tr in tractions])]).astype(np.int64)
        work, asum = np.zeros(nl), np.zeros(nl)
        amps = np.ascontiguousarray(np.asarray(amps, dtype=np.float64).reshape(nl, n + 1))
        if spare is None:
            if self._spare is None:
                self._spare = self.zeros()
            spare = self._spare
        if sy.kind == "continuum":
            where = run_continuum(n, u, spare, v, *sy._bsr, self.inv_m, h, dt, nodes, unit, ptr, amps, work, asum)
        else:
            T, S = sy.n_tets, self.stride
            wide = [self._wide(a) for a in (u, v, spare)] if self.pad and S != T else [None]
            if any(w is None for w in wide):  # the mesh's own layout
                where = self._run(n, u, spare, v, sy._pfix, self.inv_m, h, dt, nodes, unit, ptr, amps, work, asum)
            else:
                where = self._run_padded(n, *wide, h, dt, nodes, unit, ptr, amps, work, asum)
        if where == 1:
            u[...] = spare
        return work, asum

    def _run_padded(self, n, wu, wv, ws, h, dt, nodes, unit, ptr, amps, work, asum) -> int:
        """``_run`` on padded rows, made in place in the buffers behind u, v and spare (``_wide``)
        and undone afterwards; returns 0: u holds the result."""
        T, S = self.system.n_tets, self.stride
        widen(wu, T, S)
        widen(wv, T, S)
        shape = (3, 4 * S)
        try:
            where = self._run(n, wu.reshape(shape), ws.reshape(shape), wv.reshape(shape), self._pfix_wide,
                              self._inv_m_wide, h, dt, nodes + (nodes // T) * (S - T), unit, ptr, amps, work, asum)
            if where == 1:
                wu[...] = ws
        finally:  # the arrays leave in the mesh's own layout whatever happens
            narrow(wu, T, S)
            narrow(wv, T, S)
        return 0

    def _run(self, n, u, spare, v, pfix, inv_m, h, dt, nodes, unit, ptr, amps, work, asum) -> int:
        sy = self.system
        g = sy.geometry
        args = (n, u, spare, v, g.grad, g.volume, pfix, self.inv_m4, inv_m, sy.lam, sy.mu,
                sy.corotational, self.K, self.lumped, h, dt, nodes, unit, ptr, amps, work, asum)
        staged = sy.n_tets > ONEPASS_MAX_TETS
        threads = nb.get_num_threads()
        if self.deep and deep_fits(sy.n_tets, self.reach, DEPTH, threads):
            return run_deep(*args, self.reach, threads, staged)
        return (run_staged if staged else run_onepass)(*args)


def linear_isotropic_stiffness(law, params: dict) -> float | None:
    """K when the law is declared linear (``TractionSeparationLaw.linear``) with one stiffness for
    all directions (k_n = k_t) and its own traction confirms t = K opening on a few openings;
    else None. Decided from the law's declaration and behaviour, never from its name."""
    if not getattr(law, "linear", False) or law.state:
        return None
    kn, kt = (float(k) for k in law.elastic_stiffness(params))
    if kn != kt or not np.isfinite(kn) or kn <= 0.0:
        return None
    args = [params[p.name] for p in law.parameters]
    for opening in ((1e-6, 0.0, 0.0), (-1e-6, 0.0, 0.0), (0.0, 3e-7, -2e-7), (2e-6, -1e-6, 5e-7)):
        t = law.traction(*opening, *args)
        if any(abs(ti - kn * di) > 1e-12 * kn * 1e-6 for ti, di in zip(t, opening)):
            return None
    return kn


def qualifies(system, velocities, damping: float) -> bool:
    """Whether the fused step applies: every stage of the scene's step (``gdem_fracture.stages``)
    is one the sweep implements -- no prescribed velocities, no damping, and either particles
    with linear isotropic bonds (a law declared linear with k_n = k_t, see
    ``linear_isotropic_stiffness``; scalar parameters, no failure / contact / history) or the
    small-strain continuum (assembled stiffness)."""
    from gdem_fracture.stages import fusable, step_stages

    if getattr(system, "kind", None) not in ("continuum", "particles"):
        return False
    return fusable(step_stages(system, (), velocities, damping))
