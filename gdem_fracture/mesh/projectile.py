"""A projectile scene meshed with gmsh: a sphere (or a flat-ended cylinder) above a rectangular
plate, two separate bodies in one mesh (issue 15, item 5). The fragment analysis of such a scene is
:mod:`gdem_fracture.analysis.fragments`.

Geometry of :func:`build_projectile_on_plate` (SI metres): the plate spans
-length/2 <= x <= length/2, -width/2 <= y <= width/2, -thickness <= z <= 0 (its struck face is
z = 0); the projectile is on the z axis with its lowest point ``gap`` above the plate: a sphere of
diameter D = ``projectile_diameter`` centred at z = gap + D/2, or, with ``projectile_length`` L,
a cylinder of diameter D from z = gap to z = gap + L (its flat end down). The two volumes are
meshed in one gmsh model (OCC kernel) but share no point, curve or surface: the mesh has no node,
edge or face common to both (the engine bonds only faces shared by two tets, so no bond joins
them; general contact ``[contact]`` is the only force between them).

Element sizes: ``element_size`` in the plate away from the impact; ``impact_element_size``
(default ``element_size``) within ``refine_radius`` (default 1.5 D) of the impact point
(0, 0, 0), growing linearly to ``element_size`` over another ``refine_radius``; the projectile
has ``projectile_element_size`` (default ``impact_element_size``). gmsh fields: a Distance +
Threshold field restricted to the plate and a Constant field restricted to the projectile, their
minimum the background size; the 3-D mesh is HXT (Delaunay) with gmsh's and Netgen's
optimisers, remeshed with another algorithm if a sliver is left (as
:mod:`gdem_fracture.mesh.beams`). Nodes of the plate's six faces are snapped onto their exact
planes.

Seed: gmsh's ``Mesh.RandomSeed`` = seed + 1 (fixed settings, single thread: the same inputs
give the same mesh). gmsh's mesh of this geometry does not depend on it (checked: the same
nodes for seeds 0 and 1), so ``seed`` acts through ``jitter`` > 0: every node is then moved by
``jitter`` x its shortest edge times a point uniform in the unit ball (numpy generator seeded with
``seed``) -- interior nodes in 3-D, nodes on one face of the plate within that face, nodes on the
plate's edges and corners and on the projectile's surface not at all; a move that would bring a tet
below max(MIN_QUALITY, half its quality) is undone. Each seed then gives other node positions (the
same topology); ``jitter = 0`` gives the same mesh for every seed.

Groups (as the other generators: dim 0 mesh-node indices, dim 2 (n, 3) mesh-node triangles,
boundary ones oriented outward, dim 3 tet indices):

* ``plate``, ``projectile`` (dim 3): the tets of each body;
* ``plate_nodes``, ``projectile_nodes`` (dim 0): their nodes (``[[initial]] nodes =
  { group = "projectile" }`` selects the same nodes through the tets);
* ``projectile_bonds`` (dim 2): the projectile's interior faces, i.e. every bond of the projectile
  (a ``[[bond.regions]]`` selector giving the projectile its own strength); ``plate_bonds``:
  those of the plate;
* ``plate_top`` (z = 0), ``plate_bottom`` (z = -thickness), ``plate_sides`` (the four edge faces
  x = +-length/2, y = +-width/2) and ``projectile_surface`` (dim 2);
* ``plate_side_nodes`` (dim 0): the nodes of the four edge faces (to hold the edges);
  ``plate_bottom_rim`` (dim 0): the nodes of the bottom face within ``rim_width`` (default
  2 element sizes, at most a quarter of the plate's width) of the edges (a simple support frame).
"""
from __future__ import annotations

import math

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.mesh.beams import _expect_nonempty, _finish, _generate, _positive, _REL_TOL, MIN_QUALITY
from gdem_fracture.mesh.checks import FACE_NODES, boundary_faces
from gdem_fracture.mesh.gmsh_common import fixed_settings, mesh_nodes
from gdem_fracture.mesh.gmsh_session import GmshSession
from gdem_fracture.mesh.quality import shortest_edge_at_nodes, undo_bad_moves
from gdem_fracture.mesh.tet_mesh import PhysicalGroup, TetMesh

_MODEL = "gdem_projectile"
#: rounds of undoing jitter moves around tets that lost too much quality
_JITTER_ROUNDS = 20


def build_projectile_on_plate(
    length: float = 0.08,
    width: float = 0.08,
    thickness: float = 0.006,
    projectile_diameter: float = 0.01,
    projectile_length: float | None = None,
    gap: float = 0.0005,
    element_size: float = 0.003,
    impact_element_size: float | None = None,
    refine_radius: float | None = None,
    projectile_element_size: float | None = None,
    rim_width: float | None = None,
    jitter: float = 0.0,
    optimize: bool = True,
    seed: int = 0,
) -> TetMesh:
    """A projectile above a ``length`` x ``width`` x ``thickness`` plate, ``gap`` apart: a sphere of
    diameter ``projectile_diameter``, or (``projectile_length`` given) a flat-ended cylinder of that
    diameter and length, its axis along z (module doc: coordinates, element sizes, seed, groups)."""
    _positive(length=length, width=width, thickness=thickness, projectile_diameter=projectile_diameter, gap=gap,
              element_size=element_size)
    if projectile_length is not None:
        _positive(projectile_length=projectile_length)
    h_in = float(element_size if impact_element_size is None else impact_element_size)
    h_p = float(h_in if projectile_element_size is None else projectile_element_size)
    r_in = float(1.5 * projectile_diameter if refine_radius is None else refine_radius)
    rim = float(min(2.0 * element_size, 0.25 * min(length, width)) if rim_width is None else rim_width)
    _positive(impact_element_size=h_in, projectile_element_size=h_p, refine_radius=r_in, rim_width=rim)
    if h_in > element_size:
        raise InputError(f"impact_element_size {h_in:g} m is larger than element_size {element_size:g} m",
                         "use impact_element_size <= element_size (a finer mesh under the impact)")
    if element_size > min(length, width) or h_in > thickness:
        raise InputError(f"element sizes {element_size:g} / {h_in:g} m do not fit the plate "
                         f"({length:g} x {width:g} x {thickness:g} m)",
                         "use element_size < the plate's length and width, impact_element_size <= its thickness")
    if h_p > 0.5 * min(projectile_diameter, projectile_length or projectile_diameter):
        raise InputError(f"projectile_element_size {h_p:g} m is more than half the projectile's diameter "
                         f"{projectile_diameter:g} m (or length)",
                         "use projectile_element_size <= projectile_diameter / 2")
    if projectile_diameter > min(length, width):
        raise InputError(f"the projectile ({projectile_diameter:g} m) is wider than the plate",
                         "use a smaller projectile_diameter")
    if 2.0 * rim >= min(length, width):
        raise InputError(f"rim_width {rim:g} m leaves nothing of the plate's bottom inside the rim",
                         "use rim_width < min(length, width) / 2")
    if isinstance(jitter, bool) or not (isinstance(jitter, (int, float)) and math.isfinite(jitter)
                                        and 0.0 <= jitter < 0.5):
        raise InputError(f"jitter must be a fraction of the local edge length in [0, 0.5), got {jitter!r}",
                         "set jitter = 0.2 (or 0 for none)")
    L2, W2, t, R = 0.5 * float(length), 0.5 * float(width), float(thickness), 0.5 * float(projectile_diameter)
    Lp = None if projectile_length is None else float(projectile_length)
    top = float(gap) + (2 * R if Lp is None else Lp)
    raw = _mesh_bodies(L2, W2, t, R, float(gap), Lp, float(element_size), h_in, r_in, h_p, optimize, int(seed))
    P, tets, body = raw["points"], raw["tets"], raw["body"]
    tol = _REL_TOL * max(2 * L2, 2 * W2, t + top)
    if jitter > 0.0:
        # which components of each node may move: all for interior nodes; the two in-plane ones
        # for a node on one face of the plate; none on the plate's edges and corners and on the
        # projectile's surface (which keeps its shape)
        allow = np.ones_like(P)
        planes = [(0, -L2), (0, L2), (1, -W2), (1, W2), (2, -t), (2, 0.0)]
        on = np.stack([np.abs(P[:, k] - v) <= tol for k, v in planes], axis=1)
        for j, (k, _) in enumerate(planes):
            allow[on[:, j], k] = 0.0
        allow[on.sum(axis=1) >= 2] = 0.0
        proj_surface = np.unique(boundary_faces(tets[body == 1])[0])
        allow[proj_surface] = 0.0
        P = raw["points"] = _jitter(P, tets, allow, float(jitter), int(seed))

    plate_t = np.flatnonzero(body == 0)
    proj_t = np.flatnonzero(body == 1)
    groups: dict[str, PhysicalGroup] = {
        "plate": PhysicalGroup("plate", 3, plate_t.astype(np.int64)),
        "projectile": PhysicalGroup("projectile", 3, proj_t.astype(np.int64)),
        "plate_nodes": PhysicalGroup("plate_nodes", 0, np.unique(tets[plate_t])),
        "projectile_nodes": PhysicalGroup("projectile_nodes", 0, np.unique(tets[proj_t])),
    }
    for name, ids in (("plate_bonds", plate_t), ("projectile_bonds", proj_t)):
        groups[name] = PhysicalGroup(name, 2, _interior_triangles(tets[ids]))
    faces, ftet, _ = boundary_faces(tets)
    fb = body[ftet]
    on_plane = lambda k, v: np.all(np.abs(P[faces][:, :, k] - v) <= tol, axis=1)
    plate_f = fb == 0
    groups["plate_top"] = PhysicalGroup("plate_top", 2, faces[plate_f & on_plane(2, 0.0)])
    groups["plate_bottom"] = PhysicalGroup("plate_bottom", 2, faces[plate_f & on_plane(2, -t)])
    sides = plate_f & (on_plane(0, -L2) | on_plane(0, L2) | on_plane(1, -W2) | on_plane(1, W2))
    groups["plate_sides"] = PhysicalGroup("plate_sides", 2, faces[sides])
    groups["projectile_surface"] = PhysicalGroup("projectile_surface", 2, faces[fb == 1])
    groups["plate_side_nodes"] = PhysicalGroup("plate_side_nodes", 0, np.unique(faces[sides]))
    x, y = P[:, 0], P[:, 1]
    bottom_nodes = np.unique(groups["plate_bottom"].entities)
    near_edge = (np.abs(x[bottom_nodes]) >= L2 - rim - tol) | (np.abs(y[bottom_nodes]) >= W2 - rim - tol)
    groups["plate_bottom_rim"] = PhysicalGroup("plate_bottom_rim", 0, bottom_nodes[near_edge])

    shape = f"sphere {2 * R:g}" if Lp is None else f"cylinder {2 * R:g} x {Lp:g}"
    src = (f"projectile_on_plate(plate {2 * L2:g} x {2 * W2:g} x {t:g}, {shape} at gap {gap:g}, "
           f"element_size={element_size:g}, impact {h_in:g} within {r_in:g}, projectile {h_p:g}, "
           + (f"jitter {jitter:g}, " if jitter > 0 else "") + f"seed {int(seed)})")
    mesh = _finish(raw, groups, src, internal={})
    _expect_nonempty(mesh, src)
    return mesh


def _interior_triangles(tets: np.ndarray) -> np.ndarray:
    """(n, 3) the faces shared by two of ``tets`` (one row per face)."""
    f = np.sort(tets[:, FACE_NODES].reshape(-1, 3), axis=1)
    u, counts = np.unique(f, axis=0, return_counts=True)
    return u[counts == 2].astype(np.int64)


def _mesh_bodies(L2, W2, t, R, gap, Lp, h_out, h_in, r_in, h_p, optimize, seed) -> dict:
    """gmsh: the plate box and the projectile (a sphere, or with ``Lp`` a cylinder), two volumes with
    nothing in common. Returns ``points`` (n, 3), ``tets`` (T, 4), ``body`` (T,) 0 plate /
    1 projectile, ``faces`` [] and ``tet_volume_entity``."""
    import gmsh

    with GmshSession(_MODEL):
        fixed_settings(seed, optimize, algorithm_3d=10, extend_from_boundary=False)
        opt = gmsh.option.setNumber
        opt("Mesh.MeshSizeMin", min(h_in, h_p))
        opt("Mesh.MeshSizeMax", max(h_out, h_p))
        opt("Mesh.RecombineAll", 0)
        opt("Mesh.Recombine3DAll", 0)
        occ = gmsh.model.occ
        plate = occ.addBox(-L2, -W2, -t, 2 * L2, 2 * W2, t)
        if Lp is None:
            proj = occ.addSphere(0.0, 0.0, gap + R, R)
        else:
            proj = occ.addCylinder(0.0, 0.0, gap, 0.0, 0.0, Lp, R)
        occ.synchronize()
        f = gmsh.model.mesh.field
        d = f.add("Distance")
        p0 = occ.addPoint(0.0, 0.0, 0.0)  # the impact point (a field input only: not in any volume)
        occ.synchronize()
        f.setNumbers(d, "PointsList", [p0])
        th = f.add("Threshold")
        f.setNumber(th, "InField", d)
        f.setNumber(th, "SizeMin", h_in)
        f.setNumber(th, "SizeMax", h_out)
        f.setNumber(th, "DistMin", r_in)
        f.setNumber(th, "DistMax", 2.0 * r_in)
        plate_surfaces = [tag for dim, tag in gmsh.model.getBoundary([(3, plate)], oriented=False) if dim == 2]
        proj_surfaces = [tag for dim, tag in gmsh.model.getBoundary([(3, proj)], oriented=False) if dim == 2]
        rp = f.add("Restrict")
        f.setNumber(rp, "InField", th)
        f.setNumbers(rp, "VolumesList", [plate])
        f.setNumbers(rp, "SurfacesList", plate_surfaces)
        f.setNumbers(rp, "CurvesList", _curves(plate_surfaces))
        cs = f.add("Constant")
        f.setNumber(cs, "VIn", h_p)
        rs = f.add("Restrict")
        f.setNumber(rs, "InField", cs)
        f.setNumbers(rs, "VolumesList", [proj])
        f.setNumbers(rs, "SurfacesList", proj_surfaces)
        f.setNumbers(rs, "CurvesList", _curves(proj_surfaces))
        m = f.add("Min")
        f.setNumbers(m, "FieldsList", [rp, rs])
        f.setAsBackgroundMesh(m)
        _generate(0)
        types = set(int(k) for k in gmsh.model.mesh.getElementTypes(3))
        if types != {4}:
            raise RuntimeError(f"gmsh produced volume element types {sorted(types)}, expected tets only")
        index, points = mesh_nodes()
        tets, body = [], []
        for k, v in enumerate((plate, proj)):
            _, tn = gmsh.model.mesh.getElementsByType(4, v)
            tt = index[tn.astype(np.int64).reshape(-1, 4)]
            tets.append(tt)
            body.append(np.full(tt.shape[0], k, np.int64))
        tets, body = np.concatenate(tets), np.concatenate(body)
        scale = max(2 * L2, 2 * W2, t + gap + (2 * R if Lp is None else Lp))
        tol = _REL_TOL * scale
        for tag in plate_surfaces:  # snap the box faces' nodes onto their exact planes
            bb = np.array(gmsh.model.getBoundingBox(2, tag), dtype=np.float64)
            nodes = gmsh.model.mesh.getNodes(2, tag, includeBoundary=True)[0].astype(np.int64)
            for k, exact in enumerate(((-L2, L2), (-W2, W2), (-t, 0.0))):
                if bb[k + 3] - bb[k] <= 1e3 * tol:
                    v = min(exact, key=lambda e: abs(e - bb[k]))
                    points[index[nodes], k] = v
    if np.intersect1d(np.unique(tets[body == 0]), np.unique(tets[body == 1])).size:
        raise RuntimeError("gmsh joined the projectile and the plate (a shared node)")
    return {"points": points, "tets": tets, "body": body, "faces": [], "tet_volume_entity": body}


def _curves(surfaces) -> list[int]:
    import gmsh

    out = set()
    for s in surfaces:
        out.update(abs(tag) for dim, tag in gmsh.model.getBoundary([(2, s)], oriented=False) if dim == 1)
    return sorted(out)


def _jitter(points: np.ndarray, tets: np.ndarray, allow: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """``points`` with every node moved by ``fraction`` x its shortest edge times a point uniform in
    the unit ball (numpy generator seeded with ``seed``), only along the components ``allow``
    (n, 3) (1 free, 0 held) permits; moves whose tets would fall below max(MIN_QUALITY, half their
    quality) are undone."""
    P0 = np.asarray(points, np.float64)
    n = P0.shape[0]
    hmin = shortest_edge_at_nodes(P0, tets)
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    r = np.cbrt(rng.random(n)) * fraction * np.where(np.isfinite(hmin), hmin, 0.0)
    d *= r[:, None] * allow
    return undo_bad_moves(P0, d, tets, MIN_QUALITY, _JITTER_ROUNDS)


__all__ = ["build_projectile_on_plate"]
