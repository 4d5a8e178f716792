"""Partitions of a tet mesh for domain decomposition: METIS on the face-adjacency graph.

A tet is a graph vertex; two tets that share a face (a bond in the particle mode, shared nodes
in the continuum) are an edge. METIS (``pymetis``, the k-way multilevel partitioner) cuts the
graph into parts of equal weight with few cut edges: each cut face is a halo a rank exchanges
every step. Nothing here imports MPI: the same functions count the halos of partitions of
meshes far larger than this machine runs (benchmarks/partition_study.py, docs/scaling.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def tet_graph(tets: np.ndarray, pairs: np.ndarray | None = None):
    """The tets' face-adjacency graph in CSR form: (xadj (T+1,), adjncy (2 nb,)) int64, both
    directions of each face pair; ``pairs`` (nb, 2) from ``mesh.checks.face_adjacency`` if known."""
    if pairs is None:
        from gdem_fracture.mesh.checks import face_adjacency

        pairs, _ = face_adjacency(tets)
    T = int(np.asarray(tets).shape[0])
    src = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.int64)
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.int64)
    order = np.argsort(src, kind="stable")
    counts = np.bincount(src, minlength=T)
    xadj = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return xadj, np.ascontiguousarray(dst[order])


def partition_tets(tets: np.ndarray, n_parts: int, pairs: np.ndarray | None = None, seed: int = 0) -> np.ndarray:
    """(T,) int64 part of every tet: METIS k-way on the face-adjacency graph (equal tets per part
    within METIS's 3 % imbalance); one part: all zeros. Deterministic for a given ``seed``."""
    T = int(np.asarray(tets).shape[0])
    if n_parts <= 1:
        return np.zeros(T, dtype=np.int64)
    if n_parts > T:
        raise ValueError(f"{n_parts} parts for {T} tets")
    return partition_graph(*tet_graph(tets, pairs), n_parts, seed=seed)


@dataclass(frozen=True)
class HaloCounts:
    """What a partition costs in communication: per part, the tets it owns, the ghost tets it
    reads (partners across its cut faces), its cut faces and the parts it talks to."""

    owned: np.ndarray  # (P,) tets per part
    ghosts: np.ndarray  # (P,) distinct ghost tets per part
    cut_faces: np.ndarray  # (P,) faces of the part's tets whose partner is elsewhere
    neighbours: np.ndarray  # (P,) parts it exchanges with

    def describe(self) -> dict:
        return {"parts": int(self.owned.size), "tets_max": int(self.owned.max()), "tets_mean": float(self.owned.mean()),
                "imbalance": float(self.owned.max() / self.owned.mean()),
                "ghosts_max": int(self.ghosts.max()), "ghosts_mean": float(self.ghosts.mean()),
                "ghost_ratio_max": float((self.ghosts / self.owned).max()),
                "cut_faces_total": int(self.cut_faces.sum()) // 2, "neighbours_max": int(self.neighbours.max()),
                "neighbours_mean": float(self.neighbours.mean())}


def halo_counts(parts: np.ndarray, pairs: np.ndarray, n_parts: int | None = None) -> HaloCounts:
    """Count the halos of ``parts`` (T,) over the face pairs ``pairs`` (nb, 2) (vectorised)."""
    parts = np.asarray(parts, dtype=np.int64)
    P = int(parts.max()) + 1 if n_parts is None else int(n_parts)
    owned = np.bincount(parts, minlength=P)
    pa, pb = parts[pairs[:, 0]], parts[pairs[:, 1]]
    cut = pa != pb
    a, b = pairs[cut, 0], pairs[cut, 1]
    ra, rb = pa[cut], pb[cut]
    cut_faces = np.bincount(ra, minlength=P) + np.bincount(rb, minlength=P)
    # ghosts of part r: distinct tets across its cut faces (tet b for a face of r's tet a, and back)
    who = np.concatenate([ra, rb])
    ghost = np.concatenate([b, a])
    key = np.unique(who * parts.size + ghost)
    ghosts = np.bincount(key // parts.size, minlength=P)
    link = np.unique(np.concatenate([ra * P + rb, rb * P + ra]))
    neighbours = np.bincount(link // P, minlength=P)
    return HaloCounts(owned=owned, ghosts=ghosts, cut_faces=cut_faces, neighbours=neighbours)


def partition_graph(xadj: np.ndarray, adjncy: np.ndarray, n_parts: int, seed: int = 0) -> np.ndarray:
    """(T,) int64 part of every graph vertex: METIS k-way (pymetis, recursive bisection at <= 8
    parts as pymetis chooses) on a CSR graph ``xadj``/``adjncy`` (both directions of each edge),
    e.g. from :func:`tet_graph`. The same call :func:`partition_tets` makes, for callers that
    partition one graph into several part counts (the graph is built once)."""
    T = int(np.asarray(xadj).size) - 1
    if n_parts <= 1:
        return np.zeros(T, dtype=np.int64)
    if n_parts > T:
        raise ValueError(f"{n_parts} parts for {T} tets")
    import pymetis

    dt = pymetis.zero_copy_dtype() if hasattr(pymetis, "zero_copy_dtype") else np.int64
    xadj = np.ascontiguousarray(xadj, dtype=dt)
    adjncy = np.ascontiguousarray(adjncy, dtype=dt)
    opts = pymetis.Options(seed=seed)
    if hasattr(pymetis, "CSRAdjacency"):  # pymetis >= 2025.2; the xadj/adjncy keywords are deprecated
        _, parts = pymetis.part_graph(n_parts, pymetis.CSRAdjacency(xadj, adjncy), options=opts)
    else:
        _, parts = pymetis.part_graph(n_parts, xadj=xadj, adjncy=adjncy, options=opts)
    parts = np.asarray(parts, dtype=np.int64)
    if np.unique(parts).size != n_parts:
        raise RuntimeError(f"METIS left a part empty ({np.unique(parts).size} of {n_parts} used)")
    return parts


# ----------------------------------------------------------------------------- halo bytes
#: bytes a ghost tet costs per step in the particle mode: its 4 (unshared) nodes x 3 displacement doubles
GHOST_TET_BYTES = 4 * 3 * 8
#: bytes a shared node costs per step and partner in the continuum: 3 partial-force doubles
SHARED_NODE_BYTES = 3 * 8


@dataclass(frozen=True)
class HaloBytes:
    """Bytes a partition exchanges per step, per part.

    Particle mode (split mesh, every tet its own 4 nodes): a part receives the displacements of
    its ghost tets (``GHOST_TET_BYTES`` each) and sends those of its tets that are ghosts of
    another part (once per such part). Continuum (shared nodes): every node of a part's tets
    that also belongs to tets of other parts is summed across them, so its partial force
    (``SHARED_NODE_BYTES``) goes to each other part that holds it; sent = received."""

    particle_recv: np.ndarray  # (P,) bytes received per step
    particle_send: np.ndarray  # (P,) bytes sent per step
    shared_nodes: np.ndarray | None = None  # (P,) continuum: nodes held with another part
    continuum: np.ndarray | None = None  # (P,) continuum bytes sent (= received) per step
    continuum_neighbours: np.ndarray | None = None  # (P,) parts sharing at least one node

    def describe(self) -> dict:
        out = {"particle_recv_bytes_max": int(self.particle_recv.max()),
               "particle_recv_bytes_mean": float(self.particle_recv.mean()),
               "particle_send_bytes_max": int(self.particle_send.max()),
               "particle_send_bytes_mean": float(self.particle_send.mean()),
               "particle_bytes_max": int(np.maximum(self.particle_recv, self.particle_send).max())}
        if self.continuum is not None:
            out.update({"shared_nodes_max": int(self.shared_nodes.max()),
                        "shared_nodes_mean": float(self.shared_nodes.mean()),
                        "continuum_bytes_max": int(self.continuum.max()),
                        "continuum_bytes_mean": float(self.continuum.mean()),
                        "continuum_neighbours_max": int(self.continuum_neighbours.max()),
                        "continuum_neighbours_mean": float(self.continuum_neighbours.mean())})
        return out


def halo_bytes(parts: np.ndarray, pairs: np.ndarray, tets: np.ndarray | None = None,
               n_parts: int | None = None) -> HaloBytes:
    """Per-step halo bytes of ``parts`` (T,) over the face pairs ``pairs`` (nb, 2) (particle
    mode) and, if the shared-node ``tets`` (T, 4) are given, over their nodes (continuum).
    Vectorised: sorts of the cut faces and of the 4 T (node, part) pairs."""
    parts = np.asarray(parts, dtype=np.int64)
    P = int(parts.max()) + 1 if n_parts is None else int(n_parts)
    T = parts.size
    pa, pb = parts[pairs[:, 0]], parts[pairs[:, 1]]
    cut = pa != pb
    a, b = pairs[cut, 0], pairs[cut, 1]
    ra, rb = pa[cut], pb[cut]
    # received: the distinct ghosts of each part; sent: distinct (own tet, destination part)
    recv = np.unique(np.concatenate([ra * T + b, rb * T + a]))
    send = np.unique(np.concatenate([a * P + rb, b * P + ra]))
    particle_recv = np.bincount(recv // T, minlength=P) * GHOST_TET_BYTES
    particle_send = np.bincount(parts[send // P], minlength=P) * GHOST_TET_BYTES
    if tets is None:
        return HaloBytes(particle_recv=particle_recv, particle_send=particle_send)
    tets = np.asarray(tets, dtype=np.int64)
    key = np.unique((tets * P + parts[:, None]).ravel())  # distinct (node, part), sorted by node
    node, part = key // P, key % P
    start = np.flatnonzero(np.r_[True, node[1:] != node[:-1]])
    k = np.diff(np.r_[start, node.size])  # parts holding each node
    k_e = np.repeat(k, k)  # per (node, part) entry
    shared = k_e > 1
    shared_nodes = np.bincount(part[shared], minlength=P)
    continuum = np.bincount(part, weights=(k_e - 1) * SHARED_NODE_BYTES, minlength=P).astype(np.int64)
    # part pairs that share a node: each shared entry with the others of its node's run
    s_e = np.repeat(start, k)[shared]
    pos = np.flatnonzero(shared) - s_e
    ks, ps = k_e[shared], part[shared]
    links = []
    for d in range(1, int(k.max()) if k.size else 1):
        m = d < ks
        links.append(ps[m] * P + part[s_e[m] + (pos[m] + d) % ks[m]])
    link = np.unique(np.concatenate(links)) if links else np.empty(0, np.int64)
    continuum_neighbours = np.bincount(link // P, minlength=P)
    return HaloBytes(particle_recv=particle_recv, particle_send=particle_send, shared_nodes=shared_nodes,
                     continuum=continuum, continuum_neighbours=continuum_neighbours)


# ----------------------------------------------------------------------------- study meshes
def box_tets(n) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3), tets (T, 4)) of the unit-cell box with n = (nx, ny, nz) cubes of side 1,
    each split into the 6 Kuhn tets of ``mesh.box.structured_box`` (the same tets, same order,
    same orientation: tet 6 c + m is Kuhn tet m of cube c = (i ny + j) nz + k), without building
    a TetMesh: vectorised numpy, a few bytes per tet beyond the (T, 4) int64 result."""
    from gdem_fracture.mesh.box import _KUHN

    nx, ny, nz = (int(v) for v in n)
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    base = (i * (ny + 1) + j) * (nz + 1) + k
    del i, j, k
    bits = np.arange(8)
    off = ((bits & 1) * (ny + 1) + ((bits >> 1) & 1)) * (nz + 1) + ((bits >> 2) & 1)
    kuhn = _KUHN.copy()
    # orientation of each Kuhn tet on the unit cube (every cube the same): swap nodes 0, 1 if negative
    c = np.stack([bits & 1, (bits >> 1) & 1, (bits >> 2) & 1], axis=1).astype(float)
    d = c[kuhn[:, 1:]] - c[kuhn[:, :1]]
    vol = np.einsum("ij,ij->i", d[:, 0], np.cross(d[:, 1], d[:, 2]))
    kuhn[vol < 0] = kuhn[vol < 0][:, [1, 0, 2, 3]]
    tets = (base[:, None, None] + off[kuhn][None, :, :]).reshape(-1, 4)
    X, Y, Z = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0), np.arange(nz + 1.0), indexing="ij")
    points = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    return points, tets


def _kuhn_face_table():
    """Cube-face links of the 6 Kuhn tets: rows (axis, m, m2): tet m of a cube shares a face
    on the cube's +axis side with tet m2 of the next cube along axis; and the 6 in-cube pairs."""
    from gdem_fracture.mesh.box import _KUHN

    inner, cross = [], []
    faces = [(m, frozenset(t[q] for q in f)) for m, t in enumerate(_KUHN.tolist())
             for f in ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2))]
    for x, (m, f) in enumerate(faces):
        for m2, g in faces[x + 1:]:
            if f == g and m != m2:
                inner.append((m, m2))
        for axis in range(3):
            bit = 1 << axis
            if all(c & bit for c in f):  # on the +axis side: its image in the next cube is on the -axis side
                img = frozenset(c - bit for c in f)
                cross += [(axis, m, m2) for m2, g in faces if g == img]
    return np.array(inner, dtype=np.int64), np.array(cross, dtype=np.int64)


def box_face_pairs(n) -> np.ndarray:
    """(nb, 2) face pairs of :func:`box_tets` (n), equal to ``mesh.checks.face_adjacency(tets)[0]``
    (pairs[:, 0] < pairs[:, 1], lexicographically sorted) from the grid alone: no sort of the
    4 T faces, 16 bytes per pair plus one argsort of the packed pairs."""
    nx, ny, nz = (int(v) for v in n)
    inner, cross = _kuhn_face_table()
    C = nx * ny * nz
    cells = np.arange(C, dtype=np.int64).reshape(nx, ny, nz)
    chunks = [(6 * cells.ravel()[:, None] + inner[None, :, 0]).ravel(),
              (6 * cells.ravel()[:, None] + inner[None, :, 1]).ravel()]
    a_parts, b_parts = [chunks[0]], [chunks[1]]
    stride = (ny * nz, nz, 1)
    for axis, m, m2 in cross.tolist():
        sl = [slice(None)] * 3
        sl[axis] = slice(0, (nx, ny, nz)[axis] - 1)
        c = cells[tuple(sl)].ravel()
        a_parts.append(6 * c + m)
        b_parts.append(6 * (c + stride[axis]) + m2)
    a, b = np.concatenate(a_parts), np.concatenate(b_parts)
    del a_parts, b_parts, chunks
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    del a, b
    key = lo * (6 * C) + hi
    del lo, hi
    key.sort()
    return np.stack([key // (6 * C), key % (6 * C)], axis=1)
