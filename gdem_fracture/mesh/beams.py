"""Built-in fracture geometries meshed with gmsh: a notched beam in three-point bending
(Petersson 1981) and a mode-I double cantilever beam (DCB).

Both are a 2-D profile in the x-y plane (z = 0) extruded along z:

* full 3-D (``layers...=None``): the extruded volumes are meshed with gmsh's
  unstructured HXT Delaunay mesher plus its and Netgen's optimisers; a mesh whose worst
  radius ratio is still below MIN_QUALITY is remeshed with the classic Delaunay and
  Frontal algorithms (the classic Delaunay left a 0.0008 sliver in a 1 mm DCB);
* pseudo-2-D (``layers...=n``): the 2-D triangulation is extruded in ``n`` layers;
  gmsh splits every prism into 3 tets (Recombine off) with a conforming diagonal
  choice, so every node lies at z in {0, t/n, ..., t}. The tets are then as long as
  a layer: their quality is set by layer height / in-plane size (Petersson beam,
  t = 50 mm, band 4 mm: radius ratio >= 0.07 with 1 layer, >= 0.25 with 4 layers; a
  thin plane-strain slab, thickness ~ band size, gives >= 0.35 with 1 layer and the
  reference loads scale with the thickness).

Internal planes that a crack must follow (the beam's ligament, the DCB mid-plane)
are the common face of two volumes (the profile is made of two polygons sharing the
line), which is equivalent to a surface embedded in one volume: the mesh is
conforming across it and its triangles lie exactly on the plane. Node coordinates on
axis-aligned planar entities are snapped to the exact plane value (removing gmsh's
1e-17 round-off), and in the layered case z is snapped to the layer heights.

gmsh settings are fixed (single thread, no user config files, fixed random seed) so
the same inputs always give the same mesh. All lengths are SI metres.

Groups are returned as :class:`PhysicalGroup` s: dim 2 = (n, 3) mesh-node triangles
(boundary ones oriented outward; internal ones with the normal along +x for the
ligament, +y for the DCB mid-plane), dim 0 = mesh-node indices, dim 3 = tet indices.
Dim-0 groups refer to nodes of the *conforming* mesh: once the engine splits the mesh
into particles, a node has one copy per tet around it, so a node set on an internal
plane (e.g. the crack) would load both flanks. The DCB load sets therefore exclude
the mid-plane nodes.
"""
from __future__ import annotations

import math

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.mesh.checks import orient_face_groups, orient_tets
from gdem_fracture.mesh.ordering import compact_points
from gdem_fracture.mesh.quality import mesh_quality, radius_ratio
from gdem_fracture.mesh.gmsh_common import fixed_settings, mesh_nodes
from gdem_fracture.mesh.gmsh_session import GmshSession
from gdem_fracture.mesh.tet_mesh import PhysicalGroup, TetMesh

_MODEL = "gdem_beams"
#: relative (to the bounding-box size) tolerance for "on a plane / at a coordinate"
_REL_TOL = 1e-9
#: 3-D meshes whose worst radius ratio is below this are remeshed with another algorithm
MIN_QUALITY = 0.1
#: gmsh 3-D algorithms tried in turn: HXT (fast, no slivers here), Delaunay, Frontal
_ALGORITHMS_3D = (10, 1, 4)


# ============================================================================ public
def build_notched_beam(
    span: float = 2.0,
    depth: float = 0.2,
    thickness: float = 0.05,
    notch_depth: float = 0.1,
    notch_width: float = 0.005,
    overhang: float = 0.0,
    element_size: float = 0.02,
    band_size: float = 0.004,
    band_width: float = 0.04,
    layers_through_thickness: int | None = None,
    patch_width: float | None = None,
    optimize: bool = True,
    seed: int = 0,
) -> TetMesh:
    """Three-point-bending beam with a central notch (Petersson's geometry by default).

    x along the span (x = 0 at mid-span, supports at x = -+span/2, the beam runs from
    -span/2 - overhang to span/2 + overhang), y up (bottom y = 0, top y = depth), z
    through the thickness (0 .. thickness). The notch is the slot
    |x| < notch_width/2, 0 <= y < notch_depth. Element size ``element_size`` away
    from the ligament and ``band_size`` in the band |x| <= band_width/2 (all y, all z;
    gmsh Box field, linear transition over another band_width).
    ``layers_through_thickness=n`` gives a pseudo-2-D slab of n tet layers; None a
    full 3-D mesh.

    Groups (dim 2 unless stated):

    * ``support_left`` / ``support_right``: bottom faces whose centroid is within
      ``patch_width/2`` of x = -span/2 / +span/2 (a strip ``patch_width`` wide, default
      2 element sizes, clipped to the beam);
    * ``support_left_line`` / ``support_right_line`` (dim 0): the nodes on the bottom
      line x = -+span/2, y = 0 (for prescribed velocities);
    * ``load_line`` (dim 0): the top mid-span nodes x = 0, y = depth;
      ``load_patch``: top faces with centroid |x| <= patch_width/2;
    * ``notch_faces``: the notch flanks and notch tip face;
    * ``ligament``: the internal faces on x = 0, notch_depth <= y <= depth (normal +x);
    * ``front`` / ``back``: z = 0 / z = thickness (plane-strain constraints);
      ``bottom`` / ``top``: y = 0 / y = depth;
    * ``cmod_points`` (dim 0): the two notch-mouth corner nodes at z = 0, in the order
      (x = -notch_width/2, x = +notch_width/2), so CMOD = u_x[1] - u_x[0];
      ``cmod_left`` / ``cmod_right`` (dim 0): all nodes of the two mouth edges (along z);
    * ``beam`` (dim 3): all tets.
    """
    _positive(span=span, depth=depth, thickness=thickness, notch_depth=notch_depth,
              notch_width=notch_width, element_size=element_size, band_size=band_size,
              band_width=band_width)
    if not (isinstance(overhang, (int, float)) and math.isfinite(overhang) and overhang >= 0):
        raise InputError(f"beam overhang must be >= 0 m, got {overhang!r}", "set overhang >= 0")
    if notch_depth >= depth:
        raise InputError(f"notch depth {notch_depth:g} m must be smaller than the beam depth {depth:g} m",
                         "use notch_depth < depth")
    if notch_width >= 0.5 * span:
        raise InputError(f"notch width {notch_width:g} m is too large for span {span:g} m",
                         "use notch_width < span / 2")
    if band_size > element_size:
        raise InputError(f"band_size {band_size:g} m is larger than element_size {element_size:g} m",
                         "use band_size <= element_size")
    if element_size > depth:
        raise InputError(f"element_size {element_size:g} m is larger than the depth {depth:g} m",
                         "use element_size <= depth")
    layers = _layers(layers_through_thickness, "layers_through_thickness")
    pw = 2.0 * element_size if patch_width is None else float(patch_width)
    _positive(patch_width=pw)

    X = 0.5 * span + overhang
    s2, w2, a, d = 0.5 * span, 0.5 * notch_width, notch_depth, depth
    left = [(-X, 0.0)] + ([(-s2, 0.0)] if overhang > 0 else []) + [
        (-w2, 0.0), (-w2, a), (0.0, a), (0.0, d), (-X, d)]
    right = [(x if x == 0.0 else -x, y) for x, y in reversed(left)]
    # profile size: Box field around the ligament band
    field = dict(VIn=band_size, VOut=element_size, XMin=-0.5 * band_width, XMax=0.5 * band_width,
                 YMin=-d, YMax=2 * d, ZMin=-thickness, ZMax=2 * thickness, Thickness=band_width)

    raw = _mesh_profile([left, right], thickness, layers, element_size, band_size, field, optimize, seed)
    P = raw["points"]
    tol = _REL_TOL * max(2 * X, d, thickness)

    ent = raw["faces"]  # list of (bbox, triangles)
    def surf(pred):
        tris = [t for bb, t in ent if pred(bb)]
        return np.concatenate(tris) if tris else np.empty((0, 3), np.int64)

    flat = lambda bb, k, v: abs(bb[k] - v) <= tol and abs(bb[k + 3] - v) <= tol
    groups: dict[str, PhysicalGroup] = {}
    bottom = surf(lambda bb: flat(bb, 1, 0.0))
    top = surf(lambda bb: flat(bb, 1, d))
    groups["front"] = PhysicalGroup("front", 2, surf(lambda bb: flat(bb, 2, 0.0)))
    groups["back"] = PhysicalGroup("back", 2, surf(lambda bb: flat(bb, 2, thickness)))
    groups["bottom"] = PhysicalGroup("bottom", 2, bottom)
    groups["top"] = PhysicalGroup("top", 2, top)
    groups["ligament"] = PhysicalGroup("ligament", 2, surf(lambda bb: flat(bb, 0, 0.0)))
    groups["notch_faces"] = PhysicalGroup("notch_faces", 2, surf(
        lambda bb: flat(bb, 0, -w2) or flat(bb, 0, w2)
        or (flat(bb, 1, a) and bb[0] >= -w2 - tol and bb[3] <= w2 + tol)))
    cx_bot = P[bottom].mean(axis=1)[:, 0]
    cx_top = P[top].mean(axis=1)[:, 0]
    for name, xs in (("support_left", -s2), ("support_right", s2)):
        groups[name] = PhysicalGroup(name, 2, bottom[np.abs(cx_bot - xs) <= 0.5 * pw + tol])
    groups["load_patch"] = PhysicalGroup("load_patch", 2, top[np.abs(cx_top) <= 0.5 * pw + tol])

    at = lambda x, y: np.flatnonzero((np.abs(P[:, 0] - x) <= tol) & (np.abs(P[:, 1] - y) <= tol))
    for name, (x, y) in (("support_left_line", (-s2, 0.0)), ("support_right_line", (s2, 0.0)),
                         ("load_line", (0.0, d)), ("cmod_left", (-w2, 0.0)), ("cmod_right", (w2, 0.0))):
        groups[name] = PhysicalGroup(name, 0, _sort_by(P, at(x, y), 2))
    front0 = lambda idx: idx[np.abs(P[idx, 2]) <= tol]
    groups["cmod_points"] = PhysicalGroup("cmod_points", 0, np.concatenate(
        [front0(groups["cmod_left"].entities), front0(groups["cmod_right"].entities)]))
    groups["beam"] = PhysicalGroup("beam", 3, np.arange(raw["tets"].shape[0], dtype=np.int64))

    src = (f"notched_beam(span={span:g}, depth={depth:g}, thickness={thickness:g}, notch "
           f"{notch_depth:g} x {notch_width:g}, overhang={overhang:g}, element_size={element_size:g}, "
           f"band {band_size:g} over {band_width:g}, "
           + (f"{layers} layers)" if layers else "3-D)"))
    mesh = _finish(raw, groups, src, internal={"ligament": 0})
    _expect_nonempty(mesh, src)
    return mesh


def build_dcb(
    length: float = 0.1,
    arm_thickness: float = 0.0015,
    width: float = 0.02,
    crack_length: float = 0.035,
    # the keywords shared with build_notched_beam / build_rod: public signatures, alike by design
    element_size: float | None = None,
    layers_through_width: int | None = None,
    optimize: bool = True,
    seed: int = 0,
) -> TetMesh:
    """Mode-I double cantilever beam: x along the beam (x = 0 the loaded end), two
    arms of thickness h = ``arm_thickness`` (lower 0 <= y <= h, upper h <= y <= 2h),
    z through the ``width`` (0 .. B). The mid-plane y = h is a mesh plane (conforming
    across it); its part x <= crack_length is the initial crack.

    ``element_size`` defaults to h / 3 (3 elements through each arm). Uniform size.
    ``layers_through_width=n`` gives a pseudo-2-D slab of n layers; None full 3-D.

    Groups:

    * ``crack`` (dim 2): mid-plane faces with x <= crack_length -- the engine must NOT
      bond across them (skip bonds on faces of this group); normal +y;
    * ``interface`` (dim 2): mid-plane faces with x >= crack_length (bonded, the crack
      path); normal +y;
    * ``load_top`` / ``load_bottom`` (dim 0): the loaded-end (x = 0) face nodes of the
      upper (y > h) / lower (y < h) arm; the mid-plane nodes are excluded so that a
      prescribed velocity does not act on both crack flanks;
    * ``load_top_line`` / ``load_bottom_line`` (dim 0): x = 0 nodes on the outer edge
      y = 2h / y = 0 (if a line load is preferred);
    * ``end_fixed`` (dim 0): all nodes at x = length;
    * ``front`` / ``back`` (dim 2): z = 0 / z = width (plane-strain constraints);
      ``end_load_face`` (dim 2): the x = 0 faces;
    * ``upper_arm`` / ``lower_arm`` (dim 3) and ``dcb`` (dim 3, all tets).
    """
    _positive(length=length, arm_thickness=arm_thickness, width=width, crack_length=crack_length)
    h = float(arm_thickness)
    es = h / 3.0 if element_size is None else element_size
    _positive(element_size=es)
    if crack_length >= length:
        raise InputError(f"DCB crack length {crack_length:g} m must be shorter than the beam {length:g} m",
                         "use crack_length < length")
    if es > 2 * h:
        raise InputError(f"DCB element_size {es:g} m is larger than the total thickness {2 * h:g} m",
                         "use element_size <= 2 * arm_thickness")
    layers = _layers(layers_through_width, "layers_through_width")
    L, a0 = float(length), float(crack_length)
    lower = [(0.0, 0.0), (L, 0.0), (L, h), (a0, h), (0.0, h)]
    upper = [(0.0, h), (a0, h), (L, h), (L, 2 * h), (0.0, 2 * h)]
    raw = _mesh_profile([lower, upper], width, layers, es, es, None, optimize, seed)
    P = raw["points"]
    tol = _REL_TOL * max(L, 2 * h, width)
    ent = raw["faces"]
    flat = lambda bb, k, v: abs(bb[k] - v) <= tol and abs(bb[k + 3] - v) <= tol

    def surf(pred):
        tris = [t for bb, t in ent if pred(bb)]
        return np.concatenate(tris) if tris else np.empty((0, 3), np.int64)

    groups: dict[str, PhysicalGroup] = {}
    groups["crack"] = PhysicalGroup("crack", 2, surf(lambda bb: flat(bb, 1, h) and bb[3] <= a0 + tol))
    groups["interface"] = PhysicalGroup("interface", 2, surf(lambda bb: flat(bb, 1, h) and bb[0] >= a0 - tol))
    groups["front"] = PhysicalGroup("front", 2, surf(lambda bb: flat(bb, 2, 0.0)))
    groups["back"] = PhysicalGroup("back", 2, surf(lambda bb: flat(bb, 2, width)))
    groups["end_load_face"] = PhysicalGroup("end_load_face", 2, surf(lambda bb: flat(bb, 0, 0.0)))
    end0 = np.abs(P[:, 0]) <= tol
    y = P[:, 1]
    groups["load_top"] = PhysicalGroup("load_top", 0, np.flatnonzero(end0 & (y > h + tol)))
    groups["load_bottom"] = PhysicalGroup("load_bottom", 0, np.flatnonzero(end0 & (y < h - tol)))
    groups["load_top_line"] = PhysicalGroup(
        "load_top_line", 0, _sort_by(P, np.flatnonzero(end0 & (np.abs(y - 2 * h) <= tol)), 2))
    groups["load_bottom_line"] = PhysicalGroup(
        "load_bottom_line", 0, _sort_by(P, np.flatnonzero(end0 & (np.abs(y) <= tol)), 2))
    groups["end_fixed"] = PhysicalGroup("end_fixed", 0, np.flatnonzero(np.abs(P[:, 0] - L) <= tol))
    vols = raw["tet_volume_entity"]  # profile polygon index of each tet: 0 lower, 1 upper
    groups["lower_arm"] = PhysicalGroup("lower_arm", 3, np.flatnonzero(vols == 0))
    groups["upper_arm"] = PhysicalGroup("upper_arm", 3, np.flatnonzero(vols == 1))
    groups["dcb"] = PhysicalGroup("dcb", 3, np.arange(raw["tets"].shape[0], dtype=np.int64))

    src = (f"dcb(length={L:g}, arm_thickness={h:g}, width={width:g}, crack_length={a0:g}, "
           f"element_size={es:g}, " + (f"{layers} layers)" if layers else "3-D)"))
    mesh = _finish(raw, groups, src, internal={"crack": 1, "interface": 1})
    _expect_nonempty(mesh, src)
    return mesh


def mesh_report(mesh: TetMesh) -> dict:
    """Size and quality summary of a mesh (JSON-friendly): counts, volume, radius-ratio
    quality (min / 1st percentile / mean / count below 0.1), edge range, groups sizes."""
    q = mesh_quality(mesh)
    return {
        "source": mesh.source,
        "n_points": mesh.n_points,
        "n_tets": mesh.n_tets,
        "volume": float(mesh.volumes().sum()),
        "quality_metric": q["metric"],
        "quality_min": q["min"],
        "quality_p01": q["p01"],
        "quality_mean": q["mean"],
        "n_below_0_1": q["n_below_0_1"],
        "min_edge": q["min_edge"],
        "max_edge": q["max_edge"],
        "groups": {n: [g.dim, int(len(g.entities))] for n, g in mesh.groups.items()},
    }


# ============================================================================ inputs
def _positive(**kw) -> None:
    for name, v in kw.items():
        if isinstance(v, bool) or not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive length in metres, got {v!r}", f"set {name} > 0")


def _layers(n, name) -> int:
    if n is None:
        return 0
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 or n > 1000:
        raise InputError(f"{name} must be None (full 3-D) or an integer 1..1000, got {n!r}",
                         f"set {name} to a number of tet layers, or leave it unset for 3-D")
    return int(n)


# ============================================================================ gmsh
def _mesh_profile(polygons, thickness, layers, h_max, h_min, box_field, optimize, seed) -> dict:
    """Mesh the extrusion (0..thickness along z) of x-y polygons that share edges.

    Points and lines of the polygons are merged by coordinates, so two polygons with a
    common edge give two volumes with a common (conforming) face. Returns dict with
    ``points`` (n, 3), ``tets`` (T, 4) (gmsh numbering removed), ``faces`` a list of
    (bbox, triangles) per surface entity, ``tet_volume_entity`` (T,) polygon index.
    """
    import gmsh

    with GmshSession(_MODEL):
        # HXT (parallel Delaunay; single thread here)
        fixed_settings(seed, optimize, algorithm_3d=10, extend_from_boundary=not box_field)
        opt = gmsh.option.setNumber
        opt("Mesh.MeshSizeMin", h_min)
        opt("Mesh.MeshSizeMax", h_max)
        opt("Mesh.RecombineAll", 0)
        opt("Mesh.Recombine3DAll", 0)
        geo = gmsh.model.geo
        pts: dict[tuple, int] = {}
        lines: dict[tuple, int] = {}

        def point(xy):
            key = (round(xy[0], 15), round(xy[1], 15))
            if key not in pts:
                pts[key] = geo.addPoint(float(xy[0]), float(xy[1]), 0.0)
            return pts[key]

        def line(p, q):
            if (q, p) in lines:
                return -lines[(q, p)]
            if (p, q) not in lines:
                lines[(p, q)] = geo.addLine(p, q)
            return lines[(p, q)]

        surfaces = []
        for poly in polygons:
            ids = [point(xy) for xy in poly]
            loop = [line(ids[i], ids[(i + 1) % len(ids)]) for i in range(len(ids))]
            surfaces.append(geo.addPlaneSurface([geo.addCurveLoop(loop)]))
        kw = dict(numElements=[layers], heights=[1.0], recombine=False) if layers else {}
        out = geo.extrude([(2, s) for s in surfaces], 0.0, 0.0, float(thickness), **kw)
        volumes = [tag for dim, tag in out if dim == 3]
        geo.synchronize()
        if box_field:
            f = gmsh.model.mesh.field
            b = f.add("Box")
            for k, v in box_field.items():
                f.setNumber(b, k, float(v))
            f.setAsBackgroundMesh(b)
        _generate(layers)
        return _collect_mesh(volumes, polygons, thickness, layers)


def _collect_mesh(volumes, polygons, thickness, layers) -> dict:
    """The generated mesh of the current gmsh model (inside its session): ``points``, ``tets``
    (gmsh numbering removed), ``faces`` (bbox, triangles) per surface entity with the nodes of
    axis-aligned plane entities snapped onto their exact plane, ``tet_volume_entity`` (the
    index in ``volumes`` of each tet's volume); layered meshes get their z snapped to the layers."""
    import gmsh

    types = set(int(t) for t in gmsh.model.mesh.getElementTypes(3))
    if types != {4}:  # 4 = linear tet; 6 = prism, 5 = hexahedron, 7 = pyramid
        raise RuntimeError(f"gmsh produced volume element types {sorted(types)}, expected tets only")

    index, points = mesh_nodes()

    tets, vol_id = [], []
    for k, v in enumerate(volumes):
        _, tn = gmsh.model.mesh.getElementsByType(4, v)
        t = index[tn.astype(np.int64).reshape(-1, 4)]
        tets.append(t)
        vol_id.append(np.full(t.shape[0], k, np.int64))
    tets, vol_id = np.concatenate(tets), np.concatenate(vol_id)

    scale = float(np.ptp(points, axis=0).max())
    tol = _REL_TOL * scale
    faces = []
    for _, tag in gmsh.model.getEntities(2):
        bb = np.array(gmsh.model.getBoundingBox(2, tag), dtype=np.float64)
        _, tri = gmsh.model.mesh.getElementsByType(2, tag)
        tri = index[tri.astype(np.int64).reshape(-1, 3)]
        # snap the nodes of an axis-aligned plane entity onto the exact plane
        for k in range(3):
            if bb[k + 3] - bb[k] <= tol:
                v = _exact(bb[k], polygons, thickness, k)
                bb[k] = bb[k + 3] = v
                points[np.unique(tri), k] = v
        faces.append((bb, tri))
    if layers:
        dz = thickness / layers
        k = np.rint(points[:, 2] / dz)
        if np.abs(points[:, 2] - k * dz).max() > 1e-6 * dz:
            raise RuntimeError("extruded mesh has nodes between the layers")
        points[:, 2] = k * dz
        points[k == layers, 2] = thickness
    return {"points": points, "tets": tets, "faces": faces, "tet_volume_entity": vol_id}


def _generate(layers: int) -> None:
    """gmsh generate(3); in 3-D, if the optimised mesh still has a sliver (radius ratio
    < MIN_QUALITY), remesh with the next 3-D algorithm (HXT, Delaunay, Frontal) and keep
    the best. Layered meshes are structured: their quality is set by the layer height."""
    import gmsh

    best = None
    for alg in ((10,) if layers else _ALGORITHMS_3D):
        gmsh.option.setNumber("Mesh.Algorithm3D", alg)
        gmsh.model.mesh.clear()
        try:
            gmsh.model.mesh.generate(3)
        except Exception as exc:  # gmsh raises a bare Exception with its last error
            if alg == _ALGORITHMS_3D[-1] and best is None:
                raise InputError(f"gmsh failed to mesh the profile ({exc})",
                                 "try another element size") from None
            continue
        if layers:
            return
        index, points = mesh_nodes()
        _, tn = gmsh.model.mesh.getElementsByType(4)
        q = float(np.abs(radius_ratio(points, index[tn.astype(np.int64).reshape(-1, 4)])).min())
        if q >= MIN_QUALITY:
            return
        if best is None or q > best[0]:
            best = (q, alg)
    if best is not None and best[1] != alg:  # the last try was not the best: redo it
        gmsh.option.setNumber("Mesh.Algorithm3D", best[1])
        gmsh.model.mesh.clear()
        gmsh.model.mesh.generate(3)


def _exact(v: float, polygons, thickness: float, axis: int) -> float:
    """The input coordinate (polygon vertex or 0 / thickness) closest to v."""
    if axis == 2:
        cands = np.array([0.0, float(thickness)])
    else:
        cands = np.array(sorted({float(p[axis]) for poly in polygons for p in poly}))
    return float(cands[np.argmin(np.abs(cands - v))])


def _sort_by(points: np.ndarray, idx: np.ndarray, axis: int) -> np.ndarray:
    return idx[np.argsort(points[idx, axis], kind="stable")].astype(np.int64)


def _finish(raw: dict, groups: dict, src: str, internal: dict) -> TetMesh:
    mesh = compact_points(TetMesh(raw["points"], raw["tets"], groups, src))
    mesh, _ = orient_tets(mesh)
    orient_face_groups(mesh)
    for name, axis in internal.items():  # internal planes: normal along +axis
        tri = mesh.groups[name].entities.copy()
        if tri.size:
            p = mesh.points[tri]
            n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
            flip = n[:, axis] < 0
            tri[flip, 1], tri[flip, 2] = tri[flip, 2].copy(), tri[flip, 1].copy()
        mesh.groups[name] = PhysicalGroup(name, 2, tri)
    return mesh


def _expect_nonempty(mesh: TetMesh, src: str) -> None:
    empty = [n for n, g in mesh.groups.items() if len(g.entities) == 0]
    if empty:
        raise InputError(f"mesh {src}: groups {empty} are empty",
                         "use a smaller element size or wider patches")


__all__ = ["build_dcb", "build_notched_beam", "mesh_report"]
