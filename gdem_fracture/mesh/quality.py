"""Element quality and sampling statistics of a tet mesh (vectorised).

Quality metric: the normalised radius ratio ``q = 3 r_in / r_circ`` (1 for a regular
tet, -> 0 for flat or needle tets, negative for inverted tets). It equals gmsh's
"gamma" element quality.
"""
from __future__ import annotations

import numpy as np

from gdem_fracture.mesh.ordering import axis_index
from gdem_fracture.mesh.tet_mesh import TetMesh

_EDGE_A = np.array([1, 2, 3, 2, 3, 3])
_EDGE_B = np.array([0, 0, 0, 1, 1, 2])
_AXIS_NAMES = "xyz"


def radius_ratio(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Normalised radius ratio 3 r_in / r_circ per tet, (n_tets,); sign of the volume."""
    p = np.asarray(points)[np.asarray(tets)]  # (T, 4, 3)
    a, b, c = (p[:, i] - p[:, 0] for i in (1, 2, 3))
    bc, ca, ab = np.cross(b, c), np.cross(c, a), np.cross(a, b)
    six_v = np.einsum("ij,ij->i", a, bc)
    # circumcentre offset from p0: (|a|^2 bc + |b|^2 ca + |c|^2 ab) / (2 * 6V)
    num = (np.einsum("ij,ij->i", a, a)[:, None] * bc + np.einsum("ij,ij->i", b, b)[:, None] * ca
           + np.einsum("ij,ij->i", c, c)[:, None] * ab)
    # face areas (x2): opposite p0 is (b-a)x(c-a) = bc + ca + ab; the others are bc, ca, ab
    area2 = (np.linalg.norm(bc + ca + ab, axis=1) + np.linalg.norm(bc, axis=1)
             + np.linalg.norm(ca, axis=1) + np.linalg.norm(ab, axis=1))
    # r_in = 3V / A = six_v / area2 ; r_circ = |num| / (2 six_v)  ->  q = 6 six_v^2 / (area2 |num|)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = 6.0 * six_v * np.abs(six_v) / (area2 * np.linalg.norm(num, axis=1))
    return np.nan_to_num(q, nan=0.0, posinf=0.0, neginf=0.0)


def shortest_edge_at_nodes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(n_points,) the shortest tet edge at each point (inf at a point of no tet)."""
    n = points.shape[0]
    edges = np.concatenate([tets[:, [i, j]] for i, j in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))])
    le = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
    hmin = np.full(n, np.inf)
    np.minimum.at(hmin, edges[:, 0], le)
    np.minimum.at(hmin, edges[:, 1], le)
    return hmin


def undo_bad_moves(P0: np.ndarray, d: np.ndarray, tets: np.ndarray, min_quality: float, rounds: int) -> np.ndarray:
    """P0 + d (a jitter of the points), with the moves of the nodes of every tet that would fall below
    max(min_quality, half its quality) undone, up to ``rounds`` times (the mesh generators' jitter)."""
    sign = np.where(radius_ratio(P0, tets) < 0, -1.0, 1.0)  # gmsh's tets are not yet oriented
    q0 = sign * radius_ratio(P0, tets)
    floor = np.maximum(np.minimum(min_quality, q0), 0.5 * q0)
    P = P0 + d
    for _ in range(rounds):
        bad = sign * radius_ratio(P, tets) < floor
        if not bad.any():
            break
        undo = np.unique(tets[bad])
        P[undo] = P0[undo]
    return P


def edge_lengths(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Lengths of the 6 edges of every tet, (n_tets, 6) (shared edges repeat)."""
    p = np.asarray(points)[np.asarray(tets)]
    e = p[:, _EDGE_A] - p[:, _EDGE_B]
    return np.sqrt(np.einsum("tek,tek->te", e, e))


def max_sampling_step(points: np.ndarray, axis: int) -> float:
    """Largest gap between consecutive distinct node coordinates along ``axis`` (m);
    coordinates are rounded to 1e-12 before taking the distinct values."""
    x = np.unique(np.round(np.asarray(points)[:, axis], 12))
    return float(np.diff(x).max()) if x.size > 1 else 0.0


def mesh_quality(mesh: TetMesh, axis: str = "auto") -> dict:
    """Per-tet quality and a summary.

    Returns a dict with ``quality`` (n_tets,) radius ratios, ``metric`` (its name),
    ``min``, ``mean``, ``p01`` (1st percentile), ``worst_tet`` (index of the minimum),
    ``n_below_0_1``, ``min_edge``, ``max_edge`` (m), ``axis`` ('x'/'y'/'z', the long
    bounding-box axis for 'auto') and ``max_sampling_step`` along it (m), computed over
    the points used by tets.
    """
    q = radius_ratio(mesh.points, mesh.tets)
    k = axis_index(axis, mesh.points)
    k = 2 if k is None else k
    if q.size == 0:
        return {"quality": q, "metric": "radius_ratio", "n_tets": 0}
    edges = edge_lengths(mesh.points, mesh.tets)
    used = np.unique(mesh.tets)
    return {
        "quality": q,
        "metric": "radius_ratio",  # 3 r_in / r_circ (gmsh 'gamma')
        "n_tets": int(q.size),
        "min": float(q.min()),
        "mean": float(q.mean()),
        "p01": float(np.percentile(q, 1.0)),
        "worst_tet": int(np.argmin(q)),
        "n_below_0_1": int(np.count_nonzero(q < 0.1)),
        "min_edge": float(edges.min()),
        "max_edge": float(edges.max()),
        "axis": _AXIS_NAMES[k],
        "max_sampling_step": max_sampling_step(mesh.points[used], k),
    }
