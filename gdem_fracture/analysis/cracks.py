"""Crack analytics of a run's failure log: which failed faces form a crack, where and when each
crack started, which way it runs, how long it is and how fast its tip moves, where it branches.

The log is the deletion log of a particle run (``/deletions`` of results.h5: one row per bond
deleted) or the insertion log of an adaptive run (``/insertions``: one row per cohesive face
inserted at its strength): a failure time and a face centroid (reference coordinates) per row.
Everything below works on those arrays, SI units throughout; the rules, with their parameters:

* **face size** ``h`` of a failed face: ``sqrt(2 A)`` with ``A`` the area of the face the two
  tets ``tet_a``, ``tet_b`` of its row share in ``/mesh`` (the leg of a right isosceles triangle
  of that area, 0.93 x the side of an equilateral one). Without a mesh (a bare log): twice the
  median distance from a failed-face centroid to its nearest failed neighbour.
* **cracks** (:func:`cluster_faces`): single linkage. Two failed faces are linked when their
  centroids are at most ``link_factor`` (1.5) x the larger of their face sizes apart (and, with
  ``link_time`` given, when they failed at most ``link_time`` s apart: the temporal condition,
  off by default); a crack is a connected component of the links
  (``scipy.sparse.csgraph.connected_components``), numbered by initiation time. Components of fewer
  than ``min_faces`` (3) faces are counted (``n_small_clusters``), not analysed. Two cracks that
  meet become one (their faces are linked where they meet); ``link_time`` keeps a late crack
  apart from an old one it runs into.
* **plane**: the angles and lengths are measured in a plane: the one named (``"xy"``: angle from
  +x towards +y, ``"xz"``, ``"yz"``, ... or a normal vector), by default the coordinate plane
  normal to the smallest extent of the body's bounding box (of the mesh; of the failed faces
  for a bare log): the plate's plane, the side view of a beam or DCB. Centroids are projected on
  it.
* **initiation** (:func:`initiation_face`): the crack starts at the earliest face of the first
  cluster of its faces failed so far to hold ``INITIATION_FACES`` (5) faces (so that a face that
  failed alone earlier, e.g. a weak bond of a random strength field the crack later runs through,
  does not start it); the initiation time is that face's failure time, the point the mean centroid
  of the faces of that cluster failed at that time.
* **a crack is all of its faces**; the crack at time t is its faces failed by t that are linked to
  the initiation through faces failed by t. **Join time** (:func:`join_times`): when a face became
  part of it, the smallest over the paths from the initiation face of the latest failure on the
  path (a minimax path: a minimum spanning tree and pointer doubling, vectorised). A face that
  failed next to the crack joined it when it failed (``n_grown_faces``, :func:`grown_faces`: the
  faces the crack grew into); one that failed ahead of it joined when the last ligament between
  them failed.
* **coalescence** (:func:`coalescence_events`): a part is a set of faces that failed before they
  were linked to the crack, linked among themselves and joining it at the same time; an event is a
  part of at least ``COALESCENCE_MIN_FACES`` (2) faces whose farthest face lay more than one link
  distance (``link_factor`` x the largest face size of the part and its ligament) beyond the
  crack's length just before it joined: farther than one face failing next to the crack can
  lengthen it, a part that nucleated ahead and linked up later. Each event: ``time_s`` (the link:
  when the ligament failed), ``point_m`` (the mean centroid of the ligament's faces next to the
  part, where it linked) and ``radius_m`` (its in-plane distance from the initiation point),
  ``gap_m`` (the shortest in-plane distance between the part and the rest of the crack just before
  the link: the ligament that failed last), ``nucleation_time_s`` and ``nucleation_point_m`` (the
  part's first failure(s)), ``ahead_m`` (how far beyond the crack's length of that time it
  nucleated), ``n_faces``, ``part_radius_m`` (its nearest and farthest in-plane distance from the
  initiation point at the link), ``length_before_m``, ``length_after_m``, ``length_jump_m`` (the
  crack's length just before and at the link), ``speed_max_m_s`` (its ends' largest tip speed
  before the link). A lone face that failed ahead, or a part that did not reach a link distance
  beyond the tip, is no event: it joins the crack's length when linked, it is not a tip.
* **direction** (:func:`fit_direction`): the principal axis (total least squares) of the projected
  centroids within ``fit_length`` of the initiation point (default: the whole crack), pointed
  away from the initiation point; ``angle_deg`` is its angle in the plane, and with a notch
  direction (``notch_direction``; by default +x for the ``dcb`` generator, +y for
  ``notched_beam``) ``angle_to_notch_deg``, signed about the plane's normal.
* **direction and length use every face**; **length** over time: the farthest in-plane distance
  from the initiation point of the crack's faces joined by then (a running maximum in join order):
  a coalescence is a jump in it.
* **tip speed** (:func:`tip_speed`), over **continuous stretches**, never across a coalescence:
  the crack's front from its start to the first coalescence; after each coalescence, the front from
  the part's far end (from its nucleation, through the link, to the next coalescence); each part's
  near end (growing back towards the crack) from its nucleation to its link. The front follows the
  faces the crack grew into and the parts of events (a lone face failed ahead lengthens the crack
  but does not move its tip: the faces failing around it as the tip passes do). Per stretch, from
  ``T(s)``, the time its length first reached ``s``: the secant ``w / (T(s + w/2) - T(s - w/2))``
  over a window of growth ``w`` = ``smoothing_faces`` (4) x the crack's median face size (capped
  at the stretch's growth), at ``s`` every ``w / 16`` from the stretch's start (0 for the first),
  reported at the window's mid-time. A stretch that grew by less than one link distance gives none
  (a burst of faces, not a tip yet); a window with no time between its ends (faces failing in the
  same step) gives no value. ``speed_max_m_s`` is the largest over every stretch: the check
  against the Rayleigh speed covers the whole crack, each part that nucleated ahead included, and
  the length a coalescence adds at once is reported (``length_jump_m``), not taken as a speed.
* **branching** (:func:`branching_events`, times on the join-time clock): shells about the
  initiation point, ``branch_shell_faces`` (2) face sizes wide; in each shell the crack's faces
  linked in the plane within the shell (same link distance) form fronts, counted when they hold at
  least 2 faces. The persistent front count at shell k is the smallest count over shells k and
  k+1; a branching event is a shell k >= 2 whose persistent count exceeds every persistent count
  before it, from shell 1 on (shell 0 is the initiation disc; a crack that runs both ways from its
  initiation point shows its two tips in shell 1 already and does not count as branching). The
  fronts show up once they are more than the link distance apart, about
  ``1.5 h / (2 sin(theta/2))`` plus up to one shell past the branch point (theta: the angle
  between the branches): that shell is ``detected_radius_m`` and its earliest failure ``detected_time_s``. The
  branch point is then placed where the distance between the centroids of the two largest fronts,
  in that shell and the next, extrapolates linearly to zero (``radius_m``, kept between shell 1
  and the detection shell); ``time_s`` is when the crack's length first reached that radius and
  ``point_m`` the mean centroid of the faces within half a shell of it.
* **Rayleigh speed** of the material: the root of the Rayleigh equation (3-D / plane strain),
  :func:`gdem_fracture.analysis.dispersion.rayleigh_speed`.

:func:`analyse` does it all on arrays; :func:`report` on a run folder (``crack_analytics.json``,
the ``fracture.crack_analytics`` block of summary.json, the figures of
:mod:`gdem_fracture.report.crack_plots`); :func:`crack_summary` is the end-of-run hook of
``gdem run``. Again on a folder: ``python -m gdem_fracture.analysis.cracks RUN_DIR``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gdem_fracture.output.jsonable import jsonable
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree

from gdem_fracture.analysis.dispersion import lame_speeds, rayleigh_speed

__all__ = ["FailureLog", "analyse", "branching_events", "cluster_faces", "coalescence_events", "crack_summary",
           "face_sizes", "fit_direction", "grown_faces", "initiation_face", "join_times", "link_pairs", "main",
           "plane_axes", "rayleigh_speed", "read_failure_log", "report", "tip_speed"]

REPORT_NAME = "crack_analytics.json"
LINK_FACTOR = 1.5         # link distance / face size
MIN_CRACK_FACES = 3       # smaller clusters are counted, not analysed
INITIATION_FACES = 5      # a crack starts with the first cluster of this many faces
COALESCENCE_MIN_FACES = 2  # a part that nucleated ahead holds at least this many faces
SMOOTHING_FACES = 4.0     # tip speed: secant over this many face sizes of crack growth
BRANCH_SHELL_FACES = 2.0  # branching: shell width in face sizes
BRANCH_PERSIST = 2        # ... a front count must hold over this many shells
MIN_FRONT_FACES = 2       # ... a front holds at least this many faces of its shell
MAX_LISTED = 50           # cracks listed in the summary (the largest ones)
#: mesh generator -> the direction its notch / pre-crack points (where its crack runs)
NOTCH_DIRECTIONS = {"dcb": (1.0, 0.0, 0.0), "notched_beam": (0.0, 1.0, 0.0), "notched_plate": (1.0, 0.0, 0.0)}
_AXES = "xyz"
_PLANE_OF_NORMAL = {0: "yz", 1: "xz", 2: "xy"}


@dataclass
class FailureLog:
    """The failed faces of a run: failure time (n,) s, centroid (n, 3) m, face size (n,) m."""
    time: np.ndarray
    xyz: np.ndarray
    face_size: np.ndarray
    source: str = "log"           # "deletions", "insertions" or "log"
    bounds: np.ndarray | None = None  # (2, 3) bounding box of the body (None: of the faces)

    def __len__(self):
        return len(self.time)


# ============================================================================ geometry
def face_sizes(points: np.ndarray, tets: np.ndarray, tet_a: np.ndarray, tet_b: np.ndarray) -> np.ndarray:
    """sqrt(2 A) of the face tets ``tet_a[i]`` and ``tet_b[i]`` share (m); NaN where they share no face."""
    A, B = tets[tet_a], tets[tet_b]
    shared = (A[:, :, None] == B[:, None, :]).any(axis=2)  # (n, 4): nodes of tet_a also in tet_b
    ok = shared.sum(axis=1) == 3
    out = np.full(len(tet_a), np.nan)
    if ok.any():
        tri = points[A[ok][shared[ok]].reshape(-1, 3)]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        out[ok] = np.sqrt(2.0 * area)
    return out


def spacing_face_size(xyz: np.ndarray) -> float:
    """Face size of a bare log: twice the median nearest-neighbour distance of the centroids."""
    if len(xyz) < 2:
        return 1.0
    d, _ = cKDTree(xyz).query(xyz, k=2)
    nn = d[:, 1][d[:, 1] > 0]
    return 2.0 * float(np.median(nn)) if nn.size else 1.0


def plane_axes(plane=None, bounds=None) -> tuple[str, np.ndarray]:
    """(name, (3, 3) rows e1, e2, normal) of the measuring plane: a name of two axes (angle from
    the first towards the second), a normal vector, or None: the coordinate plane normal to the
    smallest extent of ``bounds`` ((2, 3) box)."""
    if plane is None:
        if bounds is None:
            raise ValueError("no plane named and no bounding box to choose one")
        ext = np.ptp(np.asarray(bounds, float), axis=0)
        plane = _PLANE_OF_NORMAL[int(np.argmin(ext))]
    if isinstance(plane, str):
        name = plane.strip().lower()
        if len(name) != 2 or set(name) - set(_AXES) or name[0] == name[1]:
            raise ValueError(f"plane {plane!r}: give two of the axes x, y, z (e.g. 'xy') or a normal vector")
        I = np.eye(3)
        e1, e2 = I[_AXES.index(name[0])], I[_AXES.index(name[1])]
        return name, np.array([e1, e2, np.cross(e1, e2)])
    n = np.asarray(plane, dtype=float).reshape(3)
    if not np.linalg.norm(n) > 0:
        raise ValueError(f"plane normal {plane!r} is zero")
    n = n / np.linalg.norm(n)
    a = np.eye(3)[int(np.argmin(np.abs(n)))]  # the axis most in the plane
    e1 = a - (a @ n) * n
    e1 /= np.linalg.norm(e1)
    return "normal " + ",".join(f"{c:g}" for c in n), np.array([e1, np.cross(n, e1), n])


def link_pairs(xyz: np.ndarray, h: np.ndarray, link_factor: float = LINK_FACTOR, time=None,
               link_time: float | None = None, same=None) -> np.ndarray:
    """(m, 2) index pairs i < j of linked faces: centroids at most ``link_factor`` x max(h_i, h_j)
    apart; with ``link_time``: failure times at most that far apart; with ``same`` (n,): equal there."""
    if len(xyz) < 2:
        return np.zeros((0, 2), np.int64)
    p = cKDTree(xyz).query_pairs(link_factor * float(np.max(h)) * (1 + 1e-9), output_type="ndarray")
    if not len(p):
        return np.zeros((0, 2), np.int64)
    i, j = p[:, 0], p[:, 1]
    d = np.linalg.norm(xyz[i] - xyz[j], axis=1)
    keep = d <= link_factor * np.maximum(h[i], h[j]) * (1 + 1e-9)
    if link_time is not None:
        keep &= np.abs(time[i] - time[j]) <= link_time
    if same is not None:
        keep &= same[i] == same[j]
    return p[keep]


def _components(n: int, pairs: np.ndarray) -> np.ndarray:
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


def cluster_faces(xyz, time, h, link_factor: float = LINK_FACTOR, link_time: float | None = None) -> np.ndarray:
    """(n,) crack label of each failed face (single linkage, :func:`link_pairs`), the cracks
    numbered 0, 1, ... in the order they started."""
    xyz, time, h = np.asarray(xyz, float), np.asarray(time, float), np.asarray(h, float)
    n = len(time)
    if n == 0:
        return np.zeros(0, np.int64)
    lab = _components(n, link_pairs(xyz, h, link_factor, time, link_time))
    t0 = np.full(lab.max() + 1, np.inf)
    np.minimum.at(t0, lab, time)
    rank = np.empty(t0.size, np.int64)
    rank[np.argsort(t0, kind="stable")] = np.arange(t0.size)
    return rank[lab]


# ============================================================================ one crack
def fit_direction(q: np.ndarray, q0: np.ndarray, fit_length: float) -> tuple[np.ndarray, int, float]:
    """(unit in-plane direction, faces used, rms offset of those from the line (m)): the principal
    axis of the in-plane points ``q`` within ``fit_length`` of ``q0``, pointed away from ``q0``."""
    r = np.linalg.norm(q - q0, axis=1)
    sel = q[r <= fit_length * (1 + 1e-9)]
    if len(sel) < 2:
        sel = q
    X = sel - sel.mean(axis=0)
    w, v = np.linalg.eigh(X.T @ X)
    d = v[:, -1]
    if ((sel - q0) @ d).sum() < 0:
        d = -d
    return d, len(sel), float(math.sqrt(max(w[0], 0.0) / len(sel)))


def tip_speed(t: np.ndarray, length: np.ndarray, window: float, min_growth: float = 0.0,
              start: float | None = None) -> dict:
    """Tip speed over one continuous stretch of growth (``t`` increasing, ``length`` its running
    maximum; the stretch starts at length ``start``, by default ``length[0]``; 0 for a crack's first
    stretch, from its initiation point): the secant ``w / (T(s + w/2) - T(s - w/2))`` of T(s), the
    time the length first reached s (``t[0]`` up to ``length[0]``), over ``w`` = ``window`` of
    growth (capped at the stretch's growth), at s every w / 16 from ``start``, reported at the
    window's mid-time. Arrays time_s, length_m, speed_m_s (NaN where the window's two ends failed at
    the same time); none when the stretch grew by less than ``min_growth`` (see the module docstring)."""
    empty = {"time_s": np.zeros(0), "length_m": np.zeros(0), "speed_m_s": np.zeros(0)}
    if not len(length):
        return empty
    L0, L1 = float(length[0] if start is None else start), float(length[-1])
    growth = L1 - L0
    if not growth > 0 or not window > 0 or growth < min_growth * (1 - 1e-9):
        return empty
    w = min(window, growth)
    half = 0.5 * w
    n = int(math.floor((growth - w) / (w / 16.0) + 1e-9)) + 1
    s = L0 + half + np.arange(n) * (w / 16.0)
    tol = 1e-12 * max(abs(L0), abs(L1))
    T = lambda x: t[np.minimum(np.searchsorted(length, x - tol, side="left"), len(t) - 1)]
    t_lo, t_hi = T(s - half), T(s + half)
    dt = t_hi - t_lo
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(dt > 0, w / dt, np.nan)
    return {"time_s": 0.5 * (t_lo + t_hi), "length_m": s, "speed_m_s": v}


def branching_events(q, xyz, t, h, r, shell: float, link_factor: float = LINK_FACTOR,
                     persist: int = BRANCH_PERSIST, min_front: int = MIN_FRONT_FACES) -> tuple[list, np.ndarray]:
    """(events, front count per shell) of one crack: in-plane points ``q``, centroids ``xyz``,
    times ``t`` (increasing), face sizes ``h``, in-plane distance ``r`` from the initiation point
    (see the module docstring for the rule)."""
    n = len(t)
    k = np.floor(r / shell).astype(np.int64)
    lab = _components(n, link_pairs(q, h, link_factor, same=k))
    key, counts = np.unique(k * n + lab, return_counts=True)
    nk = np.bincount(key[counts >= min_front] // n, minlength=k.max() + 1)
    events = []
    if nk.size < 2 + persist:
        return events, nk
    m = np.lib.stride_tricks.sliding_window_view(nk, persist).min(axis=1)  # m[j]: shells j .. j+persist-1
    best = np.maximum.accumulate(m[1:])  # best[j-1]: max of m[1..j]
    length = np.maximum.accumulate(r)
    for j in np.flatnonzero(m[2:] > best[:-1]) + 2:  # few: one per event
        in_shell = k == j
        rho = _branch_radius(q, r, k, lab, j, shell)
        near = np.abs(r - rho) <= 0.5 * shell
        events.append({"time_s": float(t[min(np.searchsorted(length, rho), n - 1)]),
                       "point_m": (xyz[near] if near.any() else xyz[in_shell]).mean(axis=0).tolist(),
                       "radius_m": rho, "detected_time_s": float(t[in_shell].min()),
                       "detected_radius_m": float(j * shell), "fronts": int(m[j]), "fronts_before": int(best[j - 2])})
    return events, nk


def _branch_radius(q, r, k, lab, j: int, shell: float) -> float:
    """Where the two largest fronts of shells j and j+1 meet: their centroids' distance
    extrapolated linearly to zero against the shells' mean radius, kept in [shell, j shell]."""
    gap = []
    for sh in (j, j + 1):
        on = np.flatnonzero(k == sh)
        labs, cnt = np.unique(lab[on], return_counts=True)
        top = labs[np.argsort(-cnt, kind="stable")[:2]]
        if top.size < 2:
            return float(j * shell)
        c = [q[on[lab[on] == L]].mean(axis=0) for L in top]
        gap.append((float(np.linalg.norm(c[0] - c[1])), float(r[on].mean())))
    (d0, r0), (d1, r1) = gap
    rho = r0 - d0 * (r1 - r0) / (d1 - d0) if d1 > d0 else r0 - d0
    return float(np.clip(rho, shell, j * shell))


def initiation_face(t: np.ndarray, pairs: np.ndarray, initiation_faces: int = INITIATION_FACES) -> int:
    """The root face of one crack (``t`` increasing, ``pairs`` its links): the earliest face of the
    first cluster of the faces failed so far to hold ``initiation_faces`` faces (a bisection over the
    log, one connected-components call a step)."""
    n = len(t)
    m = min(initiation_faces, n)
    last = pairs.max(axis=1) if len(pairs) else np.zeros(0, np.int64)  # a link exists once its later face failed
    lo, hi = m - 1, n - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if np.bincount(_components(mid + 1, pairs[last <= mid])).max() >= m:
            hi = mid
        else:
            lo = mid + 1
    lab = _components(lo + 1, pairs[last <= lo])
    return int(np.flatnonzero(lab == np.argmax(np.bincount(lab)))[0])


def join_times(t: np.ndarray, pairs: np.ndarray, root: int) -> np.ndarray:
    """(n,) when each face of one crack (``t`` increasing, ``pairs`` its links) became part of the
    crack started at face ``root``: the earliest time at which it is linked to the root through faces
    failed by then, i.e. over the paths from the root the smallest latest failure on the path. A face
    that failed next to the crack joined it when it failed; one that failed ahead of it joined when
    the last ligament between them failed. inf for a face not linked to the root at all.

    Vectorised: the minimax path runs along a minimum spanning tree of the links weighted by the rank
    of their later face (``scipy.sparse.csgraph.minimum_spanning_tree``), and the largest rank on each
    tree path from the root comes from pointer doubling over the tree's predecessors (log2 of its
    depth numpy steps)."""
    n = len(t)
    if n == 0:
        return np.zeros(0)
    J = np.arange(n)
    reached = np.zeros(n, bool)
    reached[root] = True
    if len(pairs):
        w = pairs.max(axis=1).astype(float) + 1.0  # > 0: a zero weight would be no edge
        tree = minimum_spanning_tree(coo_matrix((w, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr())
        order, pred = breadth_first_order(tree, root, directed=False, return_predecessors=True)
        reached[order] = True
        P = np.where(pred >= 0, pred, root)
        while (P != root).any():  # J[v]: the largest rank from v up to (not including) P[v]
            J, P = np.maximum(J, J[P]), P[P]
        J = np.maximum(np.maximum(J, J[P]), root)
    return np.where(reached, np.asarray(t, float)[J], np.inf)


def grown_faces(t: np.ndarray, pairs: np.ndarray, initiation_faces: int = INITIATION_FACES) -> tuple[np.ndarray, int]:
    """(bool mask of the faces the crack grew into, its root face) for one crack's faces, ``t``
    increasing, ``pairs`` its links: the root of :func:`initiation_face`; grown: the faces that
    failed when they were already linked to the crack (:func:`join_times` no later than their
    failure). The others failed ahead of the crack and joined it later; they belong to it all the
    same (its direction, length, speed and branching use every face)."""
    root = initiation_face(t, pairs, initiation_faces)
    return join_times(t, pairs, root) <= t, root


def coalescence_events(q, q0, xyz, t, tj, h, pairs, link_factor: float = LINK_FACTOR,
                       min_faces: int = COALESCENCE_MIN_FACES) -> tuple[list, list]:
    """(events, the faces of each event's part) of one crack: in-plane points ``q``, its initiation
    point ``q0``, centroids ``xyz``, failure times ``t`` (increasing), join times ``tj``
    (:func:`join_times`), face sizes ``h``, links ``pairs``. A part: faces that failed before they
    were linked to the crack, linked among themselves and joining it at the same time; an event: a
    part of at least ``min_faces`` faces whose farthest face lay more than one link distance
    (``link_factor`` x the largest face size of the part and its ligament) beyond the crack's length
    just before it joined (the module docstring has the fields). Events in the order they linked."""
    n = len(t)
    ahead = tj > t
    if not ahead.any():
        return [], []
    r = np.linalg.norm(q - q0, axis=1)
    i, j = pairs[:, 0], pairs[:, 1]
    lab = _components(n, pairs[ahead[i] & ahead[j] & (tj[i] == tj[j])])
    idx = np.flatnonzero(ahead)
    _, g, count = np.unique(lab[idx], return_inverse=True, return_counts=True)
    group = np.full(n, -1)
    group[idx] = g
    tau = np.empty(count.size)
    tau[g] = tj[idx]
    r_far = np.full(count.size, -np.inf)
    np.maximum.at(r_far, g, r[idx])
    h_max = np.zeros(count.size)
    np.maximum.at(h_max, g, h[idx])
    # the ligament of a part: the faces linked to it that failed when it joined
    lig = np.vstack([np.c_[group[a[m]], b[m]] for a, b in ((i, j), (j, i))
                     for m in [ahead[a] & ~ahead[b] & (t[b] == tj[a])]])
    np.maximum.at(h_max, lig[:, 0], h[lig[:, 1]])
    o = np.argsort(tj, kind="stable")
    tj_o, L_o = tj[o], np.maximum.accumulate(r[o])  # L_o[k]: the crack's length once face o[k] joined

    def length_at(time, side: str = "right"):  # the crack's length at ``time`` ("left": just before it)
        k = np.searchsorted(tj_o, time, side=side) - 1
        return np.where(k >= 0, L_o[np.maximum(k, 0)], 0.0)

    before = length_at(tau, "left")
    is_event = (count >= min_faces) & (r_far - before > link_factor * h_max * (1 + 1e-9))
    events, members = [], []
    for e in np.flatnonzero(is_event)[np.argsort(tau[is_event], kind="stable")]:  # few: one per event
        part = np.flatnonzero(group == e)
        ligament = np.unique(lig[lig[:, 0] == e, 1])
        t_nuc = float(t[part].min())
        nuc = part[t[part] == t_nuc]
        crack_before = tj < tau[e]
        q_lig, q_nuc = q[ligament].mean(axis=0), q[nuc].mean(axis=0)
        events.append({
            "time_s": float(tau[e]), "point_m": xyz[ligament].mean(axis=0).tolist(),
            "radius_m": float(np.linalg.norm(q_lig - q0)),
            "gap_m": float(cKDTree(q[crack_before]).query(q[part])[0].min()) if crack_before.any() else math.nan,
            "nucleation_time_s": t_nuc, "nucleation_point_m": xyz[nuc].mean(axis=0).tolist(),
            "ahead_m": float(np.linalg.norm(q_nuc - q0) - length_at(t_nuc)),
            "n_faces": int(part.size), "part_radius_m": [float(r[part].min()), float(r[part].max())],
            "length_before_m": float(before[e]), "length_after_m": float(length_at(tau[e])),
            "length_jump_m": float(length_at(tau[e]) - before[e]),
        })
        members.append(part)
    return events, members


def _stretch(t, length, window: float, min_growth: float, kind: str, event, sign: float = 1.0,
             start: float | None = None) -> tuple[dict, dict]:
    """(descriptor, speeds) of one continuous stretch: ``t`` increasing (one value per failure
    time), ``length`` the running maximum of ``sign`` x the distance from the crack's start (sign -1:
    a near end, growing back towards the start; its ``length_m`` are given as distances), ``start``
    as :func:`tip_speed`'s."""
    v = tip_speed(t, length, window, min_growth, start)
    v["length_m"] = sign * v["length_m"]
    growth = float(length[-1] - (length[0] if start is None else start)) if len(length) else 0.0
    return ({"kind": kind, "event": event, "start_time_s": float(t[0]), "end_time_s": float(t[-1]),
             "growth_m": growth, "window_m": min(window, growth) if len(v["time_s"]) else math.nan}, v)


def _per_time(t, length):
    """The last value of each failure time of ``t`` (increasing) and ``length``."""
    last = np.r_[t[1:] != t[:-1], True]
    return t[last], length[last]


def _speed_columns(stretches: list) -> dict:
    """The stretches' speeds one after the other (those with a speed), a row of NaN (``stretch``
    -1) between two, so that a line plot of time_s against speed_m_s does not join them."""
    keys = ("time_s", "length_m", "speed_m_s")
    cols = {k: [] for k in keys + ("stretch",)}
    for m, (_, v) in enumerate(stretches):
        if not len(v["time_s"]):
            continue
        if cols["stretch"]:
            for k in keys:
                cols[k].append([np.nan])
            cols["stretch"].append([-1])
        for k in keys:
            cols[k].append(v[k])
        cols["stretch"].append(np.full(len(v["time_s"]), m))
    return {k: (np.concatenate(c) if c else np.zeros(0)).astype(np.int64 if k == "stretch" else float)
            for k, c in cols.items()}


def crack_kinematics(xyz, t, h, axes: np.ndarray, *, fit_length: float | None = None, notch_direction=None,
                     smoothing_faces: float = SMOOTHING_FACES, shell_faces: float = BRANCH_SHELL_FACES,
                     link_factor: float = LINK_FACTOR, c_R: float | None = None) -> tuple[dict, dict]:
    """(numbers, series) of one crack's faces (any order)."""
    order = np.argsort(t, kind="stable")
    xyz, t, h = xyz[order], t[order], h[order]
    pairs = link_pairs(xyz, h, link_factor)
    root = initiation_face(t, pairs)
    tj = join_times(t, pairs, root)
    grown = tj <= t
    q = xyz @ axes[:2].T
    first = grown & (t == t[root])
    p0, q0 = xyz[first].mean(axis=0), q[first].mean(axis=0)
    r = np.linalg.norm(q - q0, axis=1)
    hc = float(np.median(h))
    link = link_factor * hc
    o = np.lexsort((t, tj))  # the faces in the order they joined the crack
    length = np.maximum.accumulate(r[o])
    L = float(length[-1])
    fit = L if fit_length is None else float(fit_length)
    d, n_fit, rms = fit_direction(q, q0, fit)
    angle = math.degrees(math.atan2(d[1], d[0]))
    out = {
        "n_faces": int(len(t)), "n_grown_faces": int(grown.sum()), "face_size_m": hc,
        "initiation_time_s": float(t[root]), "initiation_point_m": p0.tolist(), "end_time_s": float(t[-1]),
        "direction": (d[0] * axes[0] + d[1] * axes[1]).tolist(), "angle_deg": angle,
        "fit_length_m": fit, "fit_faces": n_fit, "fit_rms_offset_m": rms,
    }
    if notch_direction is not None:
        nd = np.asarray(notch_direction, float) @ axes[:2].T
        if np.linalg.norm(nd) > 0:
            out["angle_to_notch_deg"] = float((angle - math.degrees(math.atan2(nd[1], nd[0])) + 180.0) % 360.0 - 180.0)
        else:
            out["angle_to_notch_deg"] = math.nan  # the notch direction is normal to the plane
    events, parts = coalescence_events(q, q0, xyz, t, tj, h, pairs, link_factor)
    # tip speed over the continuous stretches: the crack's front from its start to the first
    # coalescence; after each, the front from the part's far end (from its nucleation, through the
    # link, to the next coalescence); each part's near end from its nucleation to its link
    w = smoothing_faces * hc
    links = np.array([e["time_s"] for e in events])
    stretch_of = np.searchsorted(links, tj, side="right")  # a grown face: the stretch it grew in
    stretches = []
    for k in range(len(events) + 1):  # one per coalescence
        on = grown & (stretch_of == k)
        if k:
            on[parts[k - 1]] = True
        idx = np.flatnonzero(on)  # increasing failure time
        if not idx.size:
            continue
        tv, Lv = _per_time(t[idx], np.maximum.accumulate(r[idx]))
        stretches.append(_stretch(tv, Lv, w, link, "front", k - 1 if k else None, start=None if k else 0.0))
    for k, (e, part) in enumerate(zip(events, parts)):
        near = _stretch(*_per_time(t[part], np.maximum.accumulate(-r[part])), w, link, "ahead_near_end", k, -1.0)
        stretches.append(near)
    for k, (e, part) in enumerate(zip(events, parts)):  # its ends before the link
        t_end = e["time_s"]
        vs = np.concatenate([v["speed_m_s"][v["time_s"] <= t_end] for st, v in stretches if st["event"] == k])
        e["speed_max_m_s"] = float(np.nanmax(vs)) if np.isfinite(vs).any() else math.nan
    v_all = np.concatenate([s[1]["speed_m_s"] for s in stretches]) if stretches else np.zeros(0)
    vmax = float(np.nanmax(v_all)) if np.isfinite(v_all).any() else math.nan
    bevents, fronts = branching_events(q[o], xyz[o], tj[o], h[o], r[o], shell_faces * hc, link_factor)
    out.update({
        "length_final_m": L,
        "speed_max_m_s": vmax,
        "speed_mean_m_s": float(L / (t[-1] - t[root])) if t[-1] > t[root] else math.nan,
        "speed_smoothing_m": min(w, L),
        "speed_max_over_rayleigh": vmax / c_R if c_R else math.nan,
        "n_branching_events": len(bevents), "branching_events": bevents,
        "n_coalescence_events": len(events), "coalescence_events": events,
    })
    cols = _speed_columns(stretches)
    tu, Lu = _per_time(tj[o], length)
    series = {"length": {"time_s": tu, "length_m": Lu}, "speed": cols, "stretches": [s[0] for s in stretches],
              "fronts_per_shell": fronts, "shell_m": shell_faces * hc}
    return out, series


# ============================================================================ a whole log
def material_speeds(material: dict | None) -> dict:
    """Rayleigh, shear and dilatational speeds (m/s) of a scenario's [material] (3-D / plane strain)."""
    if not material:
        return {}
    E, nu, rho = (float(material[k]) for k in ("young_modulus", "poisson_ratio", "density"))
    cL, cS = lame_speeds(E, nu, rho)
    return {"rayleigh_speed_m_s": rayleigh_speed(E, nu, rho), "shear_speed_m_s": cS, "dilatational_speed_m_s": cL}


def analyse(log: FailureLog, *, plane=None, notch_direction=None, fit_length: float | None = None,
            link_factor: float = LINK_FACTOR, link_time: float | None = None, min_faces: int = MIN_CRACK_FACES,
            smoothing_faces: float = SMOOTHING_FACES, material: dict | None = None) -> tuple[dict, dict]:
    """(block, series): the summary block (module docstring) and the per-face / per-crack series
    (for the figures and crack_analytics.json)."""
    t = np.asarray(log.time, float)
    xyz = np.asarray(log.xyz, float).reshape(-1, 3)
    h = np.asarray(log.face_size, float)
    bounds = log.bounds if log.bounds is not None else (np.array([xyz.min(0), xyz.max(0)]) if len(t) else None)
    name, axes = plane_axes(plane, bounds)
    speeds = material_speeds(material)
    c_R = speeds.get("rayleigh_speed_m_s")
    label = cluster_faces(xyz, t, h, link_factor, link_time)
    sizes = np.bincount(label) if len(t) else np.zeros(0, np.int64)
    big = np.flatnonzero(sizes >= min_faces)
    listed = np.sort(big[np.argsort(-sizes[big], kind="stable")[:MAX_LISTED]])
    cracks, crack_series = [], []
    for c in listed:  # one call per crack (few), vectorised within
        on = label == c
        res, ser = crack_kinematics(xyz[on], t[on], h[on], axes, fit_length=fit_length,
                                    notch_direction=notch_direction, smoothing_faces=smoothing_faces,
                                    link_factor=link_factor, c_R=c_R)
        cracks.append({"id": int(c), **res})
        crack_series.append({"id": int(c), **ser})
    vmax = [c["speed_max_m_s"] for c in cracks if math.isfinite(c["speed_max_m_s"])]
    key = "angle_to_notch_deg" if notch_direction is not None else "angle_deg"
    block = {
        "source": log.source, "n_failed_faces": int(len(t)),
        "n_cracks": int(big.size), "n_cracks_listed": len(cracks),
        "n_small_clusters": int((sizes < min_faces).sum()), "faces_in_small_clusters": int(sizes[sizes < min_faces].sum()),
        "plane": name, "plane_normal": axes[2].tolist(),
        "notch_direction": None if notch_direction is None else [float(x) for x in notch_direction],
        "crack_angle_deg": [c[key] for c in cracks],
        "crack_angle_measured": "to the notch direction" if notch_direction is not None
        else f"in the {name} plane from its first axis",
        "crack_speed_max_m_s": max(vmax) if vmax else math.nan,
        **speeds,
        "crack_speed_max_over_rayleigh": max(vmax) / c_R if vmax and c_R else math.nan,
        "n_branching_events": int(sum(c["n_branching_events"] for c in cracks)),
        "n_coalescence_events": int(sum(c["n_coalescence_events"] for c in cracks)),
        "cracks": cracks,
        "method": {"link_factor": link_factor, "link_time_s": link_time, "min_crack_faces": min_faces,
                   "face_size": "sqrt(2 x face area)", "fit_length_m": fit_length,
                   "speed_smoothing_faces": smoothing_faces, "branch_shell_faces": BRANCH_SHELL_FACES,
                   "branch_persist_shells": BRANCH_PERSIST, "min_front_faces": MIN_FRONT_FACES,
                   "initiation_faces": INITIATION_FACES, "coalescence_min_faces": COALESCENCE_MIN_FACES},
    }
    series = {"time": t, "q": xyz @ axes[:2].T, "label": label, "axes": axes, "plane": name, "cracks": crack_series}
    return block, series


# ============================================================================ a run folder
def read_failure_log(run_dir) -> tuple[FailureLog | None, dict]:
    """(the failure log of a run folder or None when nothing failed, its scenario document)."""
    import h5py

    path = Path(run_dir) / "results.h5"
    with h5py.File(path, "r", locking=False) as f:
        raw = f["scenario"][()]
        doc = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
        group = next((g for g in ("deletions", "insertions") if g in f and len(f[g].get("time", ())) > 0), None)
        if group is None:
            return None, doc
        g = f[group]
        t = g["time"][...]
        xyz = np.stack([g["x"][...], g["y"][...], g["z"][...]], axis=1)
        points, tets = f["mesh/points"][...], f["mesh/tets"][...]
        h = np.full(len(t), np.nan)
        if "tet_a" in g and "tet_b" in g:
            ta, tb = g["tet_a"][...].astype(np.int64), g["tet_b"][...].astype(np.int64)
            ok = (ta >= 0) & (tb >= 0) & (ta < len(tets)) & (tb < len(tets))
            h[ok] = face_sizes(points, tets, ta[ok], tb[ok])
    bad = ~np.isfinite(h)
    if bad.all():
        h[:] = spacing_face_size(xyz)
    elif bad.any():
        h[bad] = np.median(h[~bad])
    return FailureLog(t, xyz, h, group, np.array([points.min(0), points.max(0)])), doc


def report(run_dir, *, plane=None, notch_direction="auto", fit_length=None, link_factor: float = LINK_FACTOR,
           link_time=None, min_faces: int = MIN_CRACK_FACES, figures: bool = True, merge_summary: bool = True,
           log=print) -> dict | None:
    """Crack analytics of a finished run folder: ``crack_analytics.json`` (the block and the
    series), the figures (``figures``), the ``fracture.crack_analytics`` block of summary.json
    (``merge_summary``). ``notch_direction``: a vector, None, or "auto" (from the mesh generator).
    Returns the block, or None when the run has no failed faces."""
    run_dir = Path(run_dir)
    flog, doc = read_failure_log(run_dir)
    if flog is None:
        return None
    if isinstance(notch_direction, str):
        notch_direction = NOTCH_DIRECTIONS.get((doc.get("mesh") or {}).get("generator"))
    block, series = analyse(flog, plane=plane, notch_direction=notch_direction, fit_length=fit_length,
                            link_factor=link_factor, link_time=link_time, min_faces=min_faces,
                            material=doc.get("material"))
    figs = []
    if figures and block["n_cracks"]:
        from gdem_fracture.report import crack_plots

        try:
            figs = crack_plots.plot_cracks(run_dir, block, series)
        except Exception as exc:  # a figure must not lose the numbers
            block["figures_error"] = f"{type(exc).__name__}: {exc}"
    block["figures"] = [Path(p).name for p in figs]
    full = dict(block, series=[_series_json(c) for c in series["cracks"]])
    (run_dir / REPORT_NAME).write_text(json.dumps(jsonable(full), indent=1) + "\n")
    if merge_summary and (run_dir / "summary.json").exists():
        summ = json.loads((run_dir / "summary.json").read_text())
        summ["fracture"] = dict(summ.get("fracture") or {}, crack_analytics=jsonable(block))
        (run_dir / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    return jsonable(block)


def _series_json(c: dict) -> dict:
    return {"id": c["id"], "length": c["length"], "speed": c["speed"], "stretches": c["stretches"],
            "shell_m": c["shell_m"], "fronts_per_shell": c["fronts_per_shell"]}


def crack_summary(out, summary: dict, plots: bool = False, log=print) -> dict:
    """End-of-run hook of ``gdem run`` (after the fracture report, before summary.json is
    written): for a run that deleted bonds or inserted faces, ``summary`` with
    ``fracture.crack_analytics`` (and crack_analytics.json, the figures with ``plots``); other runs:
    ``summary`` unchanged. Never raises: a failure is recorded as ``crack_analytics.error``."""
    if not (summary.get("n_bonds_deleted") or (summary.get("adaptive") or {}).get("inserted_faces")):
        return summary
    try:
        block = report(out, figures=plots, merge_summary=False, log=log)
    except Exception as exc:
        log(f"gdem: warning: the crack analytics failed ({type(exc).__name__}: {exc})")
        block = {"error": f"{type(exc).__name__}: {exc}"}
    if block is None:
        return summary
    for line in describe(block):
        log(f"  {line}")
    return dict(summary, fracture=dict(summary.get("fracture") or {}, crack_analytics=block))


def describe(block: dict) -> list[str]:
    """One line for the run's log."""
    if "error" in block:
        return []
    n = block["n_cracks"]
    angles = ", ".join(f"{a:.1f}" for a in block["crack_angle_deg"][:5] if a is not None)
    v, cR = block.get("crack_speed_max_m_s"), block.get("rayleigh_speed_m_s")
    speed = f"max tip speed {v:.4g} m/s" if v is not None else "no tip speed (too short)"
    if v is not None and cR:
        speed += f" = {v / cR:.2f} c_R (c_R = {cR:.4g} m/s)"
    return [f"cracks: {n} from {block['n_failed_faces']} failed faces ({block['source']}); angle(s) "
            f"{angles or 'n/a'} deg {block['crack_angle_measured']}; {speed}; "
            f"{block['n_branching_events']} branching event(s); {block.get('n_coalescence_events', 0)} "
            "coalescence event(s)"]


def _vector(text: str):
    if text.lower() in ("none", "off", ""):
        return None
    if text.lower() == "auto":
        return "auto"
    parts = [float(p) for p in text.replace(",", " ").split()]
    if len(parts) != 3:
        raise ValueError(f"{text!r}: give three components, e.g. 1,0,0")
    return parts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gdem_fracture.analysis.cracks",
                                 description="Crack analytics of finished run folders (from the deletion or "
                                             "insertion log): cracks, angles, length, tip speed, branching.")
    ap.add_argument("runs", nargs="+", metavar="RUN_DIR", help="finished run folders")
    ap.add_argument("--plane", help="measuring plane: two axes (xy: angle from +x towards +y) or a normal "
                                    "'nx,ny,nz' (default: normal to the body's smallest extent)")
    ap.add_argument("--notch-direction", default="auto", help="'nx,ny,nz', 'none' or 'auto' (from the mesh "
                                                              "generator: dcb +x, notched_beam +y)")
    ap.add_argument("--fit-length", type=float, help="fit the direction over this distance (m) from the "
                                                     "initiation point (default: the whole crack)")
    ap.add_argument("--link-factor", type=float, default=LINK_FACTOR, help="link distance / face size (1.5)")
    ap.add_argument("--link-time", type=float, help="link only faces failed at most this far apart (s)")
    ap.add_argument("--min-faces", type=int, default=MIN_CRACK_FACES, help="smallest crack (faces)")
    ap.add_argument("--no-figures", action="store_true", help="numbers only")
    ap.add_argument("--no-summary", action="store_true", help="leave summary.json alone")
    args = ap.parse_args(argv)
    code = 0
    for r in args.runs:
        run = Path(r)
        try:
            if not run.is_dir():
                raise FileNotFoundError(f"{r}: no such run folder")
            if not (run / "results.h5").is_file():
                raise FileNotFoundError(f"{r}: no results.h5 in this folder (not a run folder?)")
            plane = args.plane
            if plane and ("," in plane or " " in plane.strip()):
                plane = _vector(plane)
            block = report(run, plane=plane, notch_direction=_vector(args.notch_direction),
                           fit_length=args.fit_length, link_factor=args.link_factor, link_time=args.link_time,
                           min_faces=args.min_faces, figures=not args.no_figures, merge_summary=not args.no_summary)
        except (OSError, ValueError, KeyError) as exc:
            if isinstance(exc, FileNotFoundError) and len(exc.args) == 1:
                msg = exc.args[0]
            elif isinstance(exc, OSError):
                msg = f"{r}: cannot read results.h5 ({exc})"
            else:
                msg = f"{r}: {exc}"
            print(f"gdem: error: {msg}".replace("\n", " "), file=sys.stderr)
            code = 2
            continue
        if block is None:
            print(f"{r}: no failed faces (no /deletions or /insertions in results.h5): nothing to analyse")
            continue
        print(f"{r}: {describe(block)[0] if describe(block) else block}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
