"""Kernels of the continuous-FEM mode: gather shared-node displacements, scatter forces."""
import numba as nb
import numpy as np


@nb.njit(parallel=True, cache=True)
def gather(u_shared, node_of, u_exploded):
    """u_exploded[:, k] = u_shared[:, node_of[k]]."""
    for k in nb.prange(node_of.shape[0]):
        n = node_of[k]
        u_exploded[0, k] = u_shared[0, n]
        u_exploded[1, k] = u_shared[1, n]
        u_exploded[2, k] = u_shared[2, n]


@nb.njit(parallel=True, cache=True)
def scatter_sum(f_exploded, indptr, members, f_shared):
    """f_shared[:, n] = sum of f_exploded over the exploded copies of node n (CSR, race-free)."""
    for n in nb.prange(indptr.shape[0] - 1):
        sx = 0.0
        sy = 0.0
        sz = 0.0
        for j in range(indptr[n], indptr[n + 1]):
            k = members[j]
            sx += f_exploded[0, k]
            sy += f_exploded[1, k]
            sz += f_exploded[2, k]
        f_shared[0, n] = sx
        f_shared[1, n] = sy
        f_shared[2, n] = sz


# --------------------------------------------------------------------------------------------
# Small-strain continuum: the assembled stiffness in 3x3 blocks (one per node pair that shares a
# tet), a matrix-vector product of our own. Per block 9 float64 values and one int32 column:
# 76 bytes, about 190 bytes per tet on a structured mesh (a scalar CSR matrix is 270).


def bsr_structure(tets, n_nodes: int):
    """(indptr (n+1,) int64, indices (nb,) int32 sorted within rows, slot (T, 16) int64): the blocks
    of node pairs that share a tet; slot[t, 4a+b] is the block of pair (tets[t, a], tets[t, b])."""

    tets = np.asarray(tets, dtype=np.int64)
    rows = np.repeat(tets, 4, axis=1).ravel()  # (T*16,): a-major
    cols = np.tile(tets, (1, 4)).ravel()
    key = rows * n_nodes + cols
    uniq, inverse = np.unique(key, return_inverse=True)
    r = uniq // n_nodes
    indices = (uniq % n_nodes).astype(np.int32)
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(r, minlength=n_nodes), out=indptr[1:])
    return indptr, indices, inverse.reshape(-1, 16).astype(np.int64)


@nb.njit(cache=True)
def _bsr_rows(node_of, T, corner_ptr, corners, indptr, indices, count_only):
    """The sorted block columns of every node row: the nodes that share a tet with it (its
    corners' tets, through the corner -> node map). ``count_only``: indptr[1:] = the row lengths."""
    n = corner_ptr.shape[0] - 1
    mark = np.full(n, -1, dtype=np.int64)
    row = np.empty(64 * 4, dtype=np.int64)
    for i in range(n):
        m = 0
        for j in range(corner_ptr[i], corner_ptr[i + 1]):
            t = corners[j] % T
            for a in range(4):
                c = node_of[a * T + t]
                if mark[c] != i:
                    mark[c] = i
                    if m == row.shape[0]:
                        grown = np.empty(2 * m, dtype=np.int64)
                        grown[:m] = row
                        row = grown
                    row[m] = c
                    m += 1
        if count_only:
            indptr[i + 1] = m
            continue
        row[:m].sort()
        p = indptr[i]
        for k in range(m):
            indices[p + k] = row[k]


@nb.njit(cache=True)
def _bsr_slots(node_of, T, indptr, indices, slot):
    """slot[t, 4a+b] = the block of node pair (corner a, corner b) of tet t (a search in row a)."""
    for t in range(T):
        for a in range(4):
            r = node_of[a * T + t]
            for b in range(4):
                c = node_of[b * T + t]
                lo = indptr[r]
                hi = indptr[r + 1] - 1
                while lo < hi:  # the columns are sorted
                    mid = (lo + hi) // 2
                    if indices[mid] < c:
                        lo = mid + 1
                    else:
                        hi = mid
                slot[t, 4 * a + b] = lo


def bsr_structure_of(node_of, n_nodes: int, corner_ptr, corners):
    """``bsr_structure`` of a mesh given as its corner -> node map ``node_of`` (a*T + t -> node)
    and the corners of each node (CSR ``corner_ptr``, ``corners``), compiled: the adaptive mode
    rebuilds it at every vertex split. The same arrays as ``bsr_structure(cells, n_nodes)``."""
    T = node_of.shape[0] // 4
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    _bsr_rows(node_of, T, corner_ptr, corners, indptr, np.zeros(0, dtype=np.int32), True)
    np.cumsum(indptr, out=indptr)
    indices = np.zeros(int(indptr[-1]), dtype=np.int32)
    _bsr_rows(node_of, T, corner_ptr, corners, indptr, indices, False)
    slot = np.zeros((T, 16), dtype=np.int64)
    _bsr_slots(node_of, T, indptr, indices, slot)
    return indptr, indices, slot


@nb.njit(cache=True)
def assemble_bsr(slot, grad, volume, lam, mu, vals):
    """vals (9, nb) += small-strain tet stiffness blocks K_ab[i, j] = V (lam g_ai g_bj
    + mu g_bi g_aj + mu (g_a . g_b) delta_ij), row i + 3 j... stored as vals[3 i + j, block]."""
    T = volume.shape[0]
    g = np.empty((4, 3))
    for t in range(T):
        for j in range(3):
            g[1, j] = grad[j, t]
            g[2, j] = grad[3 + j, t]
            g[3, j] = grad[6 + j, t]
            g[0, j] = -(g[1, j] + g[2, j] + g[3, j])
        V = volume[t]
        for a in range(4):
            for b in range(4):
                k = slot[t, 4 * a + b]
                dot = g[a, 0] * g[b, 0] + g[a, 1] * g[b, 1] + g[a, 2] * g[b, 2]
                for i in range(3):
                    for j in range(3):
                        x = lam * g[a, i] * g[b, j] + mu * g[b, i] * g[a, j]
                        if i == j:
                            x += mu * dot
                        vals[3 * i + j, k] += V * x


@nb.njit(inline="always", cache=True)
def _block_row(indptr, indices, vals, u, i):
    """Row i of K u (sx, sy, sz): the 3x3 blocks of node row i times u at their columns."""
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for k in range(indptr[i], indptr[i + 1]):
        j = indices[k]
        a = u[0, j]
        b = u[1, j]
        c = u[2, j]
        sx += vals[0, k] * a + vals[1, k] * b + vals[2, k] * c
        sy += vals[3, k] * a + vals[4, k] * b + vals[5, k] * c
        sz += vals[6, k] * a + vals[7, k] * b + vals[8, k] * c
    return sx, sy, sz


@nb.njit(parallel=True, cache=True, error_model="numpy", boundscheck=False)
def bsr_forces(indptr, indices, vals, u, f):
    """f = -K u (overwrites f); u, f (3, n); K in 3x3 blocks (see ``bsr_structure``). Race-free:
    each node row is written by one thread."""
    for i in nb.prange(indptr.shape[0] - 1):
        sx, sy, sz = _block_row(indptr, indices, vals, u, i)
        f[0, i] = -sx
        f[1, i] = -sy
        f[2, i] = -sz


@nb.njit(parallel=True, cache=True)
def half_dot(u, f):
    """-1/2 u . f: the strain energy 1/2 u.K u when f = -K u."""
    s = 0.0
    for i in nb.prange(u.shape[1]):
        s += u[0, i] * f[0, i] + u[1, i] * f[1, i] + u[2, i] * f[2, i]
    return -0.5 * s


@nb.njit(inline="always", cache=True)
def _kicks_drift(u, u_next, v, c, i, s, f, dt):
    """Component c of node i: the two half kicks v = (v + s f) + s f and the drift u_next = u + dt v."""
    w = (v[c, i] + s * f) + s * f
    v[c, i] = w
    u_next[c, i] = u[c, i] + dt * w


@nb.njit(parallel=True, cache=True, error_model="numpy", boundscheck=False)
def bsr_sweep(indptr, indices, vals, u, u_next, v, inv_m, h, dt):
    """One fused small-strain step on shared nodes: f = -K u, v = (v + s f) + s f (s = h / m),
    u_next = u + dt v. The same float operations as ``bsr_forces`` and the two half kicks;
    u is double-buffered (rows read other nodes' u while they are updated)."""
    for i in nb.prange(indptr.shape[0] - 1):
        sx, sy, sz = _block_row(indptr, indices, vals, u, i)
        s = h * inv_m[i]
        _kicks_drift(u, u_next, v, 0, i, s, -sx, dt)
        _kicks_drift(u, u_next, v, 1, i, s, -sy, dt)
        _kicks_drift(u, u_next, v, 2, i, s, -sz, dt)
