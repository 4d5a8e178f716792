"""The insertion check at the crack front's vertices (node release).

With linear tets an inserted face opens only where its vertices split, and a vertex splits only
once every face that separates its tets is inserted (``adaptive.topology``). Checked on the mean
stress of its two tets alone, the face ahead of a crack reaches the strength late: the stress of
a tet next to the front averages the concentration at the front vertex away, so the opened crack
lags a row of faces behind the inserted one, and the pairs that finally open carry 1.3 to 3.3
sigma_c (measured on Petersson's beam). The traction that matters at the front is the one the
front vertex transmits: the force balance of ``adaptive.continuity`` at that vertex.

So a candidate face f that shares a vertex v with an inserted face (a *front* face) is checked
there too. The tets around v are split by f's plane into the owner side q (f's owner tet's side)
and the partner side p (by their centroids); with f_q the forces of the q-side tets on v, F those
of all its tets, m_q and M their lumped masses, and W the area / 3 of the faces at v that separate
the two sides,

    T_v = ((m_q / M) F - f_q) / W

is the traction the node pairs at v would start from if the plane split v. It is written in f's
current frame (the kernels' frame), and the face is inserted when the law's effective traction of
T_v (at any of its front vertices), or of its mean stress, reaches its strength. A vertex already
split (f's two sides at v on different nodes) is not checked: its pairs act already.

Tables at construction (``front_tables``), one compiled pass per check over the front faces only
(``vertex_tractions``); the criterion itself is in the generated ``check_faces``.
"""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _tables(faces, vertices, normal, points, tets, vertex_ptr, vertex_corner, vface_ptr, vface, face_pairs,
            face_area, T, offset, side, weight):
    """offset (k, 3): start of face faces[j]'s vertex i in ``side``; side[offset + n] = 1 when the
    n-th corner at that vertex is on the partner side; weight (k, 3) = W (m^2)."""
    pos = 0
    for j in range(faces.shape[0]):
        b = faces[j]
        for i in range(3):
            v = vertices[b, i]
            offset[j, i] = pos
            lo = vertex_ptr[v]
            hi = vertex_ptr[v + 1]
            for n in range(lo, hi):
                t = vertex_corner[n] % T
                s = 0.0
                for d in range(3):
                    c = 0.25 * (points[tets[t, 0], d] + points[tets[t, 1], d] + points[tets[t, 2], d]
                                + points[tets[t, 3], d])
                    s += (c - points[v, d]) * normal[b, d]
                side[pos] = 1 if s > 0.0 else 0
                pos += 1
            w = 0.0
            for n in range(vface_ptr[v], vface_ptr[v + 1]):
                g = vface[n]
                sa = 0.0
                sb = 0.0
                for d in range(3):
                    ca = 0.25 * (points[tets[face_pairs[g, 0], 0], d] + points[tets[face_pairs[g, 0], 1], d]
                                 + points[tets[face_pairs[g, 0], 2], d] + points[tets[face_pairs[g, 0], 3], d])
                    cb = 0.25 * (points[tets[face_pairs[g, 1], 0], d] + points[tets[face_pairs[g, 1], 1], d]
                                 + points[tets[face_pairs[g, 1], 2], d] + points[tets[face_pairs[g, 1], 3], d])
                    sa += (ca - points[v, d]) * normal[b, d]
                    sb += (cb - points[v, d]) * normal[b, d]
                if (sa > 0.0) != (sb > 0.0):
                    w += face_area[g] / 3.0
            weight[j, i] = w
    return pos


def front_tables(topology, mesh, faces: np.ndarray):
    """(offset, side, weight) of the candidate faces ``faces`` (indices into the topology's faces)."""
    T = mesh.n_tets
    tets = np.ascontiguousarray(mesh.tets, dtype=np.int64)
    nv = mesh.n_points
    verts = topology.vertices
    # the interior faces at each vertex (CSR)
    fv = verts.ravel()
    order = np.argsort(fv, kind="stable")
    counts = np.bincount(fv, minlength=nv)
    vface_ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    vface = (order // 3).astype(np.int64)
    valence = topology.vertex_ptr[verts[faces] + 1] - topology.vertex_ptr[verts[faces]]
    side = np.zeros(int(valence.sum()), dtype=np.uint8)
    offset = np.zeros((faces.size, 3), dtype=np.int64)
    weight = np.zeros((faces.size, 3))
    _tables(faces.astype(np.int64), verts, np.ascontiguousarray(topology.faces.normal), np.ascontiguousarray(mesh.points),
            tets, topology.vertex_ptr, topology.vertex_corner, vface_ptr, vface, topology.pairs, topology.faces.area, T,
            offset, side, weight)
    return offset, side, weight, vface_ptr, vface


@nb.njit(parallel=True, cache=True)
def vertex_tractions(ids, front, row, faces_corners, vertices, vertex_ptr, vertex_corner, node_of, f_exp, corner_mass,
                     offset, side, weight, X, u, tvert, on):
    """For every front face b among ``ids`` (front[b] != 0; row[b] its row in the tables):
    tvert[b, i] = the local traction (tn, ts1, ts2) at its vertex i (module docstring), on[b, i]
    = 1 where it was evaluated (the vertex not yet split). ``f_exp`` is read at the corners
    around the faces' vertices only."""
    for r in nb.prange(ids.shape[0]):
        b = ids[r]
        for i in range(3):
            on[b, i] = 0
        if front[b] == 0:
            continue
        j = row[b]
        q0 = node_of[faces_corners[b, 0, 0]]; q1 = node_of[faces_corners[b, 0, 1]]; q2 = node_of[faces_corners[b, 0, 2]]
        # the face's current frame (owner side; the sides coincide at an unsplit vertex)
        m0x = X[0, q0] + u[0, q0]; m0y = X[1, q0] + u[1, q0]; m0z = X[2, q0] + u[2, q0]
        e1x = X[0, q1] + u[0, q1] - m0x; e1y = X[1, q1] + u[1, q1] - m0y; e1z = X[2, q1] + u[2, q1] - m0z
        e2x = X[0, q2] + u[0, q2] - m0x; e2y = X[1, q2] + u[1, q2] - m0y; e2z = X[2, q2] + u[2, q2] - m0z
        nx = e1y * e2z - e1z * e2y; ny = e1z * e2x - e1x * e2z; nz = e1x * e2y - e1y * e2x
        inv = 1.0 / (nx * nx + ny * ny + nz * nz) ** 0.5
        nx *= inv; ny *= inv; nz *= inv
        inv = 1.0 / (e1x * e1x + e1y * e1y + e1z * e1z) ** 0.5
        ax = e1x * inv; ay = e1y * inv; az = e1z * inv
        bx = ny * az - nz * ay; by = nz * ax - nx * az; bz = nx * ay - ny * ax
        for i in range(3):
            q = node_of[faces_corners[b, 0, i]]
            if node_of[faces_corners[b, 1, i]] != q or weight[j, i] <= 0.0:
                continue  # split already (its pairs act), or no separating face
            v = vertices[b, i]
            fx = 0.0; fy = 0.0; fz = 0.0; M = 0.0
            px = 0.0; py = 0.0; pz = 0.0; mp = 0.0
            k = offset[j, i]
            for n in range(vertex_ptr[v], vertex_ptr[v + 1]):
                c = vertex_corner[n]
                if node_of[c] == q:
                    m = corner_mass[c]
                    fx += f_exp[0, c]; fy += f_exp[1, c]; fz += f_exp[2, c]; M += m
                    if side[k] != 0:
                        px += f_exp[0, c]; py += f_exp[1, c]; pz += f_exp[2, c]; mp += m
                k += 1
            mq = M - mp
            r = mq / M
            w = weight[j, i]
            # C_q = (m_q / M) F - f_q, f_q = F - f_p
            tx = (r * fx - (fx - px)) / w
            ty = (r * fy - (fy - py)) / w
            tz = (r * fz - (fz - pz)) / w
            tvert[b, i, 0] = tx * nx + ty * ny + tz * nz
            tvert[b, i, 1] = tx * ax + ty * ay + tz * az
            tvert[b, i, 2] = tx * bx + ty * by + tz * bz
            on[b, i] = 1


__all__ = ["front_tables", "vertex_tractions"]
