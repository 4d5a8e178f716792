"""Compiled kernels of general (node-to-face) penalty contact among free surfaces.

Positions are x = reference + u, (3, N) arrays of system nodes. The free surface is given as

* ``snodes`` (ns,): the system nodes on it; ``svert`` (ns,): each one's mesh vertex;
* ``faces`` (nf, 3): its triangles as system nodes, ordered so the normal points out of their tet;
  ``floc`` (nf, 3): the same as positions in ``snodes``; ``fvert`` (nf, 4): the mesh vertices of
  each triangle's tet (a node at one of them is never in contact with that triangle).

Broad phase (:func:`build_pairs`): a uniform cell grid hashed into buckets; every triangle's box,
inflated by ``inflate``, is tested against the nodes of the (at most 8) cells it overlaps. The
candidates come out node-major with the faces of a node in increasing order (CSR ``ptr``,
``cand``), whatever the grid: the forces summed over them never depend on when the list was built.

Narrow phase (:func:`contact_forces`): a surface node behind a candidate triangle (gap g < 0, no
deeper than ``depth``), inside the triangle's projection (barycentric weights >= -``tol``), its normal opposed to the
triangle's (n_node . n_face < ``cos_max``; not asked of the face the node is already paired with) is
paired with it; of several such triangles, one that holds the projection exactly before one that holds
it only within ``tol``, then the node's current pair's, then the one with the smallest penetration. A
pair remembers the gap it began at, g0, and pushes with f = -k (g - g0) n_face once the node is deeper
than that (see :func:`contact_forces`); the triangle's nodes get -f times the barycentric weights of
the projection (the weights sum to 1: momentum is conserved exactly, and the pair of forces is
collinear).
Serial loops: deterministic sums (bitwise resume), no races on the triangles' nodes.
"""
from __future__ import annotations

import numba as nb
import numpy as np

_H1, _H2, _H3 = 73856093, 19349663, 83492791


@nb.njit(cache=True)
def _hash(ix, iy, iz, mask):
    return ((ix * _H1) ^ (iy * _H2) ^ (iz * _H3)) & mask


@nb.njit(cache=True)
def max_moved2(u, snodes, u_build):
    """Largest squared displacement of a surface node since the last build: (3, ns) ``u_build``."""
    m = 0.0
    for i in range(snodes.shape[0]):
        n = snodes[i]
        d = 0.0
        for c in range(3):
            e = u[c, n] - u_build[c, i]
            d += e * e
        if d > m:
            m = d
    return m


@nb.njit(cache=True)
def build_pairs(ref, u, snodes, svert, faces, floc, fvert, inflate):
    """Candidate (node, face) pairs: the node lies in the face's box inflated by ``inflate`` and is
    no vertex of the face's tet. Returns (ptr (ns + 1,), cand (n_pairs,) face indices, cell size)."""
    ns = snodes.shape[0]
    nf = faces.shape[0]
    xs = np.empty((3, ns))
    for i in range(ns):
        n = snodes[i]
        for c in range(3):
            xs[c, i] = ref[c, n] + u[c, n]
    lo = np.empty((3, nf))
    hi = np.empty((3, nf))
    cell = 0.0
    for f in range(nf):
        for c in range(3):
            a = xs[c, floc[f, 0]]
            b = xs[c, floc[f, 1]]
            d = xs[c, floc[f, 2]]
            mn = min(a, min(b, d)) - inflate
            mx = max(a, max(b, d)) + inflate
            lo[c, f] = mn
            hi[c, f] = mx
            if mx - mn > cell:
                cell = mx - mn
    cell *= 1.000001  # an inflated box then spans at most 2 cells per axis
    if cell <= 0.0:
        cell = 1.0
    inv = 1.0 / cell
    nb_ = 1
    while nb_ < 2 * ns:
        nb_ *= 2
    mask = nb_ - 1
    cx = np.empty((3, ns), dtype=np.int64)
    key = np.empty(ns, dtype=np.int64)
    count = np.zeros(nb_ + 1, dtype=np.int64)
    for i in range(ns):
        for c in range(3):
            cx[c, i] = np.int64(np.floor(xs[c, i] * inv))
        k = _hash(cx[0, i], cx[1, i], cx[2, i], mask)
        key[i] = k
        count[k + 1] += 1
    for k in range(nb_):
        count[k + 1] += count[k]
    fill = count[:-1].copy()
    order = np.empty(ns, dtype=np.int64)
    for i in range(ns):
        k = key[i]
        order[fill[k]] = i
        fill[k] += 1
    # two passes over the faces: count, then fill (face-major)
    fcount = np.zeros(nf + 1, dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            for f in range(nf):
                fcount[f + 1] += fcount[f]
            total = fcount[nf]
            fnode = np.empty(total, dtype=np.int64)
            pos = fcount[:-1].copy()
        for f in range(nf):
            i0 = np.int64(np.floor(lo[0, f] * inv))
            i1 = np.int64(np.floor(hi[0, f] * inv))
            j0 = np.int64(np.floor(lo[1, f] * inv))
            j1 = np.int64(np.floor(hi[1, f] * inv))
            k0 = np.int64(np.floor(lo[2, f] * inv))
            k1 = np.int64(np.floor(hi[2, f] * inv))
            for ix in range(i0, i1 + 1):
                for iy in range(j0, j1 + 1):
                    for iz in range(k0, k1 + 1):
                        b = _hash(ix, iy, iz, mask)
                        for q in range(count[b], count[b + 1]):
                            i = order[q]
                            if cx[0, i] != ix or cx[1, i] != iy or cx[2, i] != iz:
                                continue  # another cell hashed to this bucket
                            if (xs[0, i] < lo[0, f] or xs[0, i] > hi[0, f] or xs[1, i] < lo[1, f]
                                    or xs[1, i] > hi[1, f] or xs[2, i] < lo[2, f] or xs[2, i] > hi[2, f]):
                                continue
                            v = svert[i]
                            if v == fvert[f, 0] or v == fvert[f, 1] or v == fvert[f, 2] or v == fvert[f, 3]:
                                continue
                            if sweep == 0:
                                fcount[f + 1] += 1
                            else:
                                fnode[pos[f]] = i
                                pos[f] += 1
    # node-major, faces ascending within a node (a stable counting sort of the face-major list)
    total = fcount[nf]
    ptr = np.zeros(ns + 1, dtype=np.int64)
    for q in range(total):
        ptr[fnode[q] + 1] += 1
    for i in range(ns):
        ptr[i + 1] += ptr[i]
    cand = np.empty(total, dtype=np.int64)
    put = ptr[:-1].copy()
    for f in range(nf):
        for q in range(fcount[f], fcount[f + 1]):
            i = fnode[q]
            cand[put[i]] = f
            put[i] += 1
    return ptr, cand, cell


@nb.njit(cache=True)
def brute_force_pairs(ref, u, snodes, svert, faces, floc, fvert, inflate):
    """The same pairs as :func:`build_pairs` by testing every (node, face): (n_pairs, 2) rows
    (node position in ``snodes``, face), node-major (for tests)."""
    ns = snodes.shape[0]
    nf = faces.shape[0]
    out = np.empty((ns * nf, 2), dtype=np.int64)
    m = 0
    for i in range(ns):
        n = snodes[i]
        v = svert[i]
        for f in range(nf):
            if v == fvert[f, 0] or v == fvert[f, 1] or v == fvert[f, 2] or v == fvert[f, 3]:
                continue
            inside = True
            for c in range(3):
                x = ref[c, n] + u[c, n]
                a = ref[c, faces[f, 0]] + u[c, faces[f, 0]]
                b = ref[c, faces[f, 1]] + u[c, faces[f, 1]]
                d = ref[c, faces[f, 2]] + u[c, faces[f, 2]]
                if x < min(a, min(b, d)) - inflate or x > max(a, max(b, d)) + inflate:
                    inside = False
                    break
            if inside:
                out[m, 0] = i
                out[m, 1] = f
                m += 1
    return out[:m].copy()


@nb.njit(cache=True)
def _plane_gap(ref, u, faces, fc, x0, x1, x2):
    """Signed distance of the point x from face fc's plane (its unit normal; 0 for a degenerate face)."""
    p0 = faces[fc, 0]
    p1 = faces[fc, 1]
    p2 = faces[fc, 2]
    a0 = ref[0, p0] + u[0, p0]
    a1 = ref[1, p0] + u[1, p0]
    a2 = ref[2, p0] + u[2, p0]
    e10 = ref[0, p1] + u[0, p1] - a0
    e11 = ref[1, p1] + u[1, p1] - a1
    e12 = ref[2, p1] + u[2, p1] - a2
    e20 = ref[0, p2] + u[0, p2] - a0
    e21 = ref[1, p2] + u[1, p2] - a1
    e22 = ref[2, p2] + u[2, p2] - a2
    c0 = e11 * e22 - e12 * e21
    c1 = e12 * e20 - e10 * e22
    c2 = e10 * e21 - e11 * e20
    cn = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    if cn == 0.0:
        return 0.0
    return ((x0 - a0) * c0 + (x1 - a1) * c1 + (x2 - a2) * c2) / cn


@nb.njit(cache=True)
def contact_forces(ref, u, f, snodes, faces, floc, ptr, cand, ka, depth, cos_max, tol, normal,
                   pface, onset, kpair, pface_out, onset_out, kpair_out, friction, ft, bary, ft_out, bary_out):
    """Penalty forces of the contact pairs added into f (3, N). ``ka`` (ns,): k_c A_node (N/m);
    ``normal`` (3, ns): scratch for the nodes' current normals.

    Pair history (one pair per surface node): ``pface`` (ns,) the face of the node's pair at the
    last evaluation (-1: none), ``onset`` its gap offset g0 <= 0, ``kpair`` its stiffness (the
    node's k_c A_node when the pair began). The pair's penetration is e = min(0, g - g0) and its
    force -kpair e n: a pair begins with e = 0 wherever the node is found behind the face (no
    energy appears when a contact is first seen at depth: a node that crossed a face within the
    step, a node's normal test that flips, a face exposed behind a node by a deletion, a node back
    inside the skin); a node that slides onto another face keeps its penetration or less,
    e_new = max(g_new, e), and one that leaves its face's projection ends the pair. The pair's
    potential lost at such a switch or end, 1/2 kpair (e^2 - e_new^2) >= 0, is returned as
    ``lost``: the contact never creates energy by a change of pair. The new history is written to
    the ``*_out`` arrays (the same arrays as the inputs are not allowed). Evaluating twice at the
    same u with the history of the first evaluation gives the same forces and no more loss.

    Coulomb friction (``friction`` = mu > 0; with 0 the arrays below are not touched): a pair also
    carries its tangential force ``ft`` (3, ns) on the node and ``bary`` (3, ns), the barycentric
    weights of the face point the node was over at the last evaluation. The node's slip since then,
    Delta, is the tangential part of x_node - (that material point of the face, now); the trial force
    is the old one turned into the face's tangent plane (its length kept) minus k Delta (the pair's
    k: a tangential spring as stiff as the normal one, so the stable step is unchanged), and it is
    cut back to mu |f_n| when longer (sliding). Its energy |f_t|^2 / 2k is recoverable; the work the
    slip does beyond it, D = -1/2 (f_t,old + f_t) . Delta - (|f_t|^2 - |f_t,old|^2) / 2k (0 while
    sticking, > 0 while sliding; the spring's energy when its pair ends), is returned as
    ``dissipated``. A pair that begins starts with f_t = 0; one that switches faces keeps f_t (turned
    into the new tangent plane, cut back to mu |f_n|).

    Returns (energy of the pairs J, pairs with a force, largest penetration of a paired node m,
    energy lost at switches and ends J, energy dissipated by friction J)."""
    ns = snodes.shape[0]
    nf = faces.shape[0]
    normal[:, :] = 0.0
    for q in range(nf):  # the nodes' normals: sums of their triangles' area vectors, now
        p0 = faces[q, 0]
        p1 = faces[q, 1]
        p2 = faces[q, 2]
        ax = ref[0, p1] + u[0, p1] - ref[0, p0] - u[0, p0]
        ay = ref[1, p1] + u[1, p1] - ref[1, p0] - u[1, p0]
        az = ref[2, p1] + u[2, p1] - ref[2, p0] - u[2, p0]
        bx = ref[0, p2] + u[0, p2] - ref[0, p0] - u[0, p0]
        by = ref[1, p2] + u[1, p2] - ref[1, p0] - u[1, p0]
        bz = ref[2, p2] + u[2, p2] - ref[2, p0] - u[2, p0]
        cx = ay * bz - az * by
        cy = az * bx - ax * bz
        cz = ax * by - ay * bx
        for j in range(3):
            i = floc[q, j]
            normal[0, i] += cx
            normal[1, i] += cy
            normal[2, i] += cz
    energy = 0.0
    active = 0
    deepest = 0.0
    lost = 0.0
    dissipated = 0.0
    fric = friction > 0.0
    for i in range(ns):
        prev = pface[i]
        pface_out[i] = -1
        onset_out[i] = 0.0
        kpair_out[i] = 0.0
        if fric:
            for c in range(3):
                ft_out[c, i] = 0.0
                bary_out[c, i] = 0.0
        if prev < 0 and ptr[i + 1] == ptr[i]:
            continue
        n = snodes[i]
        xs0 = ref[0, n] + u[0, n]
        xs1 = ref[1, n] + u[1, n]
        xs2 = ref[2, n] + u[2, n]
        e_prev = 0.0  # the pair's penetration now, had it stayed on its face
        if prev >= 0:
            e_prev = _plane_gap(ref, u, faces, prev, xs0, xs1, xs2) - onset[i]
            if e_prev > 0.0:
                e_prev = 0.0
        nn = np.sqrt(normal[0, i] ** 2 + normal[1, i] ** 2 + normal[2, i] ** 2)
        m0 = m1 = m2 = 0.0
        if nn > 0.0:
            m0 = normal[0, i] / nn
            m1 = normal[1, i] / nn
            m2 = normal[2, i] / nn
        best = -1
        bstrict = False
        bprev = False
        bg = 0.0
        bl0 = bl1 = bl2 = 0.0
        bn0 = bn1 = bn2 = 0.0
        for q in range(ptr[i], ptr[i + 1]):
            fc = cand[q]
            p0 = faces[fc, 0]
            p1 = faces[fc, 1]
            p2 = faces[fc, 2]
            x00 = ref[0, p0] + u[0, p0]
            x01 = ref[1, p0] + u[1, p0]
            x02 = ref[2, p0] + u[2, p0]
            e10 = ref[0, p1] + u[0, p1] - x00
            e11 = ref[1, p1] + u[1, p1] - x01
            e12 = ref[2, p1] + u[2, p1] - x02
            e20 = ref[0, p2] + u[0, p2] - x00
            e21 = ref[1, p2] + u[1, p2] - x01
            e22 = ref[2, p2] + u[2, p2] - x02
            c0 = e11 * e22 - e12 * e21
            c1 = e12 * e20 - e10 * e22
            c2 = e10 * e21 - e11 * e20
            cn = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            if cn == 0.0:
                continue
            n0 = c0 / cn
            n1 = c1 / cn
            n2 = c2 / cn
            w0 = xs0 - x00
            w1 = xs1 - x01
            w2 = xs2 - x02
            g = w0 * n0 + w1 * n1 + w2 * n2
            if g >= 0.0 or g < -depth:
                continue
            isprev = fc == prev
            # a new pair needs the node facing the triangle (not a body's own edge, a fold); a pair
            # that goes on keeps its face whatever the node's normal does
            if not isprev and (nn == 0.0 or m0 * n0 + m1 * n1 + m2 * n2 > cos_max):
                continue
            d00 = e10 * e10 + e11 * e11 + e12 * e12
            d01 = e10 * e20 + e11 * e21 + e12 * e22
            d11 = e20 * e20 + e21 * e21 + e22 * e22
            d20 = w0 * e10 + w1 * e11 + w2 * e12
            d21 = w0 * e20 + w1 * e21 + w2 * e22
            den = d00 * d11 - d01 * d01
            l1 = (d11 * d20 - d01 * d21) / den
            l2 = (d00 * d21 - d01 * d20) / den
            l0 = 1.0 - l1 - l2
            lmin = min(l0, min(l1, l2))
            if lmin < -tol:
                continue
            strict = lmin >= -1e-9
            # a triangle that holds the projection beats one that holds it only within tol (a node
            # over the gap a convex vertex or edge leaves, or just past the surface's edge); then
            # the pair's own face; then the smallest penetration
            better = best < 0 or (strict and not bstrict)
            if not better and strict == bstrict:
                better = (isprev and not bprev) or (isprev == bprev and g > bg)
            if better:
                best = fc
                bstrict = strict
                bprev = isprev
                bg = g
                bl0, bl1, bl2 = l0, l1, l2
                bn0, bn1, bn2 = n0, n1, n2
        going_on = prev >= 0 and e_prev < 0.0
        if best < 0:
            if going_on:
                lost += 0.5 * kpair[i] * e_prev * e_prev
            if fric and prev >= 0 and kpair[i] > 0.0:  # the tangential spring lets go
                dissipated += 0.5 * (ft[0, i] ** 2 + ft[1, i] ** 2 + ft[2, i] ** 2) / kpair[i]
            continue
        k = kpair[i] if going_on else ka[i]
        if going_on and best == prev:  # the pair goes on: its onset as it was
            g0 = onset[i]
            e = bg - g0
            if e > 0.0:
                e = 0.0
        else:
            e = bg if bg > e_prev else e_prev  # a new pair starts at e = 0; a switch keeps e or less
            g0 = bg - e
            if going_on:
                lost += 0.5 * k * (e_prev * e_prev - e * e)
        pface_out[i] = best
        onset_out[i] = g0
        kpair_out[i] = k
        if -bg > deepest:
            deepest = -bg
        s = -k * e  # >= 0: the force on the node along the triangle's normal
        f0 = s * bn0
        f1 = s * bn1
        f2 = s * bn2
        if fric:
            t0 = t1 = t2 = 0.0  # the tangential force on the node
            if prev >= 0 and kpair[i] > 0.0:
                o0 = ft[0, i]
                o1 = ft[1, i]
                o2 = ft[2, i]
                om2 = o0 * o0 + o1 * o1 + o2 * o2
                on = o0 * bn0 + o1 * bn1 + o2 * bn2
                o0 -= on * bn0
                o1 -= on * bn1
                o2 -= on * bn2
                ot2 = o0 * o0 + o1 * o1 + o2 * o2
                if ot2 > 0.0:  # turned into the tangent plane, its length kept
                    r = np.sqrt(om2 / ot2)
                    o0 *= r
                    o1 *= r
                    o2 *= r
                d0 = d1 = d2 = 0.0  # the slip since the last evaluation (on the same face only)
                if best == prev:
                    for c in range(3):
                        xc = 0.0
                        for j in range(3):
                            pj = faces[best, j]
                            xc += bary[j, i] * (ref[c, pj] + u[c, pj])
                        if c == 0:
                            d0 = xs0 - xc
                        elif c == 1:
                            d1 = xs1 - xc
                        else:
                            d2 = xs2 - xc
                    dn_ = d0 * bn0 + d1 * bn1 + d2 * bn2
                    d0 -= dn_ * bn0
                    d1 -= dn_ * bn1
                    d2 -= dn_ * bn2
                t0 = o0 - k * d0
                t1 = o1 - k * d1
                t2 = o2 - k * d2
                tt = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
                cap = friction * s
                if tt > cap:  # sliding: back onto the Coulomb cone
                    r = cap / tt if tt > 0.0 else 0.0
                    t0 *= r
                    t1 *= r
                    t2 *= r
                d = -0.5 * ((o0 + t0) * d0 + (o1 + t1) * d1 + (o2 + t2) * d2) \
                    - 0.5 * (t0 * t0 + t1 * t1 + t2 * t2) / k + 0.5 * om2 / kpair[i]
                dissipated += d
            ft_out[0, i] = t0
            ft_out[1, i] = t1
            ft_out[2, i] = t2
            bary_out[0, i] = bl0
            bary_out[1, i] = bl1
            bary_out[2, i] = bl2
            energy += 0.5 * (t0 * t0 + t1 * t1 + t2 * t2) / k
            f0 += t0
            f1 += t1
            f2 += t2
        if f0 == 0.0 and f1 == 0.0 and f2 == 0.0:
            continue
        f[0, n] += f0
        f[1, n] += f1
        f[2, n] += f2
        p0 = faces[best, 0]
        p1 = faces[best, 1]
        p2 = faces[best, 2]
        f[0, p0] -= bl0 * f0
        f[1, p0] -= bl0 * f1
        f[2, p0] -= bl0 * f2
        f[0, p1] -= bl1 * f0
        f[1, p1] -= bl1 * f1
        f[2, p1] -= bl1 * f2
        f[0, p2] -= bl2 * f0
        f[1, p2] -= bl2 * f1
        f[2, p2] -= bl2 * f2
        energy += 0.5 * k * e * e
        if e < 0.0:
            active += 1
    return energy, active, deepest, lost, dissipated
