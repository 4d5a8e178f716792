"""Built-in plate geometries meshed with gmsh: the edge-notched plate of Kalthoff & Winkler's
impact experiment (Kalthoff & Winkler 1987, Kalthoff 2000).

The plate is a 2-D profile in the x-y plane (z = 0) extruded along z, meshed as the beams of
:mod:`gdem_fracture.mesh.beams` (same gmsh settings, same full 3-D / pseudo-2-D slab choice,
same snapping of nodes onto axis-aligned planes, same group conventions: dim 2 = (n, 3)
mesh-node triangles oriented outward, dim 0 = mesh-node indices, dim 3 = tet indices).

Mesh bias: a particle / bond model lets cracks run along the mesh's faces only, so a crack
angle measured on one mesh carries the bias of that mesh. The profile is triangulated with
gmsh's 2-D Delaunay (not the beams' Frontal-Delaunay, whose lattice of aligned equilateral
triangles offers straight edge lines at 90 deg to the notch). gmsh's random seed alone does
not change these meshes (checked: the same nodes for seeds 0, 1, 2), so ``seed`` acts through
``jitter`` > 0:

* the element size is multiplied by ``1 + _SIZE_AMPLITUDE x jitter x g(x, y)``, g a smooth
  random field (a sum of _SIZE_MODES plane waves of random direction, phase and wavelength
  4-10 element sizes, unit rms) drawn with ``seed``: each seed gives another mesh topology;
* every node off the profile's outline is then moved in x-y by ``jitter`` x its shortest edge
  times a point uniform in the unit disc (drawn with ``seed``); a move that would bring a tet
  below half its quality (or below MIN_QUALITY) is undone.

Node z coordinates are never moved (the slab's layers stay planar); ``jitter = 0`` gives the
same mesh for every seed.
"""
from __future__ import annotations

import math

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.mesh.beams import (_collect_mesh, _expect_nonempty, _finish, _generate, _layers, _positive,
                                      _REL_TOL, _sort_by, MIN_QUALITY)
from gdem_fracture.mesh.gmsh_common import fixed_settings
from gdem_fracture.mesh.gmsh_session import GmshSession
from gdem_fracture.mesh.quality import shortest_edge_at_nodes, undo_bad_moves
from gdem_fracture.mesh.tet_mesh import PhysicalGroup, TetMesh

_MODEL = "gdem_plates"
#: rounds of undoing jitter moves around tets that lost too much quality
_JITTER_ROUNDS = 20
#: gmsh 2-D algorithm of the plate: Delaunay. Frontal-Delaunay (6, the beams') meshes a uniform
#: region as a lattice of equilateral triangles aligned with the boundary, with straight lines of
#: edges at 30, 90 and 150 deg to the notch: a crack path along them at 90 deg is free of kinks
#: (measured: a 1.5 mm plate cracked at 78-83 deg near the tips); Delaunay's edge directions
#: are spread evenly (within +-10 % per 15 deg bin)
_ALGORITHM_2D = 5
#: the random size field (jitter > 0): modes per field, wavelengths in element sizes
_SIZE_MODES = 8
_SIZE_WAVELENGTH = (4.0, 10.0)
#: its rms relative amplitude per unit jitter (0.5: jitter 0.25 gives +-12.5 % rms, ~5 % more tets)
_SIZE_AMPLITUDE = 0.5


def build_notched_plate(
    length: float = 0.1,
    width: float = 0.2,
    thickness: float = 0.009,
    notch_length: float = 0.05,
    notch_width: float = 0.0015,
    notch_spacing: float = 0.05,
    element_size: float = 0.004,
    band_size: float | None = None,
    band_width: float = 0.04,
    layers_through_thickness: int | None = None,
    jitter: float = 0.0,
    optimize: bool = True,
    seed: int = 0,
    notches: int = 2,
) -> TetMesh:
    """Plate with two parallel edge notches (Kalthoff-Winkler's geometry by default: a
    100 mm x 200 mm plate, two 50 mm notches 50 mm apart from the impacted edge), or with
    ``notches = 1`` one edge notch on the centre line y = 0 (a single-edge-notched plate: pulled
    along y its mode-I crack should run straight along x; ``notch_spacing`` is then unused).

    x along the notches (the impacted edge is x = 0, the far edge x = ``length``), y along
    the impacted edge (the plate spans -width/2 <= y <= width/2, symmetric about y = 0), z
    through the thickness (0 .. thickness). The notches are the slots
    0 <= x < notch_length, |y -+ notch_spacing/2| < notch_width/2 (``notch_spacing`` is the
    distance between the notches' centre lines); their tips are flat (the face
    x = notch_length between the two tip corners). Element size ``element_size``, and
    ``band_size`` (if given) in the band |x - notch_length| <= band_width/2 across the whole
    plate (the cracks' start; gmsh Box field, linear transition over another band_width).
    ``layers_through_thickness=n`` gives a pseudo-2-D slab of n tet layers; None full 3-D.
    ``jitter`` (a fraction of the local edge length, < 0.5) and ``seed``: see the module doc.

    Groups (dim 2 unless stated):

    * ``impact`` (dim 0): the nodes of the impacted edge segment between the notches,
      x = 0, |y| <= notch_spacing/2 - notch_width/2 (the notch mouth corners included);
      ``impact_faces``: the x = 0 faces of that segment;
    * ``impact_edge`` (dim 0): all nodes on x = 0; ``left``: all x = 0 faces;
    * ``notch_faces``: the flanks and tip faces of both notches; ``notch_upper_faces`` /
      ``notch_lower_faces``: those of the notch at y > 0 / y < 0;
    * ``notch_tips`` (dim 0): the nodes of both tip faces (x = notch_length);
      ``notch_tip_upper`` / ``notch_tip_lower`` (dim 0): those of one notch, sorted by z;
    * ``right`` / ``top`` / ``bottom``: x = length / y = width/2 / y = -width/2;
    * ``front`` / ``back``: z = 0 / z = thickness;
    * ``plate`` (dim 3): all tets.

    With one notch: ``left``, ``impact_edge``, ``right``, ``top``, ``bottom``, ``front``, ``back``,
    ``notch_faces``, ``notch_tips`` (sorted by z) and ``plate``.
    """
    _positive(length=length, width=width, thickness=thickness, notch_length=notch_length,
              notch_width=notch_width, notch_spacing=notch_spacing, element_size=element_size,
              band_width=band_width)
    if band_size is not None:
        _positive(band_size=band_size)
        if band_size > element_size:
            raise InputError(f"band_size {band_size:g} m is larger than element_size {element_size:g} m",
                             "use band_size <= element_size")
    if notch_length >= length:
        raise InputError(f"notch length {notch_length:g} m must be shorter than the plate length {length:g} m",
                         "use notch_length < length")
    if notches not in (1, 2) or isinstance(notches, bool):
        raise InputError(f"notches must be 1 or 2, got {notches!r}", "set notches = 2 (Kalthoff-Winkler) or 1")
    if notches == 1 and notch_width >= width:
        raise InputError(f"notch width {notch_width:g} m must be smaller than the plate width {width:g} m",
                         "use notch_width < width")
    if notches == 2 and notch_width >= notch_spacing:
        raise InputError(f"notch width {notch_width:g} m must be smaller than the notch spacing "
                         f"{notch_spacing:g} m (the notches would overlap)", "use notch_width < notch_spacing")
    if notches == 2 and notch_spacing + notch_width >= width:
        raise InputError(f"the notches (spacing {notch_spacing:g} m, width {notch_width:g} m) do not fit in "
                         f"the plate width {width:g} m", "use notch_spacing + notch_width < width")
    if element_size > min(length, width):
        raise InputError(f"element_size {element_size:g} m is larger than the plate", "use a smaller element_size")
    if isinstance(jitter, bool) or not (isinstance(jitter, (int, float)) and math.isfinite(jitter)
                                        and 0.0 <= jitter < 0.5):
        raise InputError(f"jitter must be a fraction of the local edge length in [0, 0.5), got {jitter!r}",
                         "set jitter = 0.2 (or 0 for none)")
    layers = _layers(layers_through_thickness, "layers_through_thickness")

    L, W2, a, w2, s2 = float(length), 0.5 * float(width), float(notch_length), 0.5 * float(notch_width), \
        0.5 * float(notch_spacing)
    yu0, yu1 = s2 - w2, s2 + w2   # upper notch: yu0 < y < yu1
    yl0, yl1 = -s2 - w2, -s2 + w2  # lower notch
    if notches == 1:
        yu0, yu1 = -w2, w2
        profile = [(0.0, -W2), (L, -W2), (L, W2), (0.0, W2), (0.0, yu1), (a, yu1), (a, yu0), (0.0, yu0)]
    else:
        profile = [(0.0, -W2), (L, -W2), (L, W2), (0.0, W2),
                   (0.0, yu1), (a, yu1), (a, yu0), (0.0, yu0),
                   (0.0, yl1), (a, yl1), (a, yl0), (0.0, yl0)]
    if band_size is not None:
        h_min = float(band_size)
        field = dict(VIn=band_size, VOut=element_size, XMin=a - 0.5 * band_width, XMax=a + 0.5 * band_width,
                     YMin=-2 * W2, YMax=2 * W2, ZMin=-thickness, ZMax=2 * thickness, Thickness=band_width)
    else:
        h_min, field = float(element_size), None
    raw = _mesh_plate(profile, thickness, layers, element_size, h_min, field, float(jitter), optimize, int(seed))
    P = raw["points"]
    tol = _REL_TOL * max(L, 2 * W2, thickness)
    ent = raw["faces"]
    if jitter > 0.0:
        outline = [t for bb, t in ent if not (bb[5] - bb[2] <= tol)]  # all but the z = const planes
        fixed = np.unique(np.concatenate(outline)) if outline else np.empty(0, np.int64)
        P = raw["points"] = _jitter(P, raw["tets"], fixed, float(jitter), int(seed))

    def surf(pred):
        tris = [t for bb, t in ent if pred(bb)]
        return np.concatenate(tris) if tris else np.empty((0, 3), np.int64)

    flat = lambda bb, k, v: abs(bb[k] - v) <= tol and abs(bb[k + 3] - v) <= tol
    within = lambda bb, k, lo, hi: bb[k] >= lo - tol and bb[k + 3] <= hi + tol
    groups: dict[str, PhysicalGroup] = {}
    left = surf(lambda bb: flat(bb, 0, 0.0))
    groups["left"] = PhysicalGroup("left", 2, left)
    if notches == 2:
        groups["impact_faces"] = PhysicalGroup("impact_faces", 2, surf(
            lambda bb: flat(bb, 0, 0.0) and within(bb, 1, yl1, yu0)))
    groups["right"] = PhysicalGroup("right", 2, surf(lambda bb: flat(bb, 0, L)))
    groups["top"] = PhysicalGroup("top", 2, surf(lambda bb: flat(bb, 1, W2)))
    groups["bottom"] = PhysicalGroup("bottom", 2, surf(lambda bb: flat(bb, 1, -W2)))
    groups["front"] = PhysicalGroup("front", 2, surf(lambda bb: flat(bb, 2, 0.0)))
    groups["back"] = PhysicalGroup("back", 2, surf(lambda bb: flat(bb, 2, float(thickness))))

    def notch(y0, y1):
        return surf(lambda bb: (flat(bb, 1, y0) or flat(bb, 1, y1)) and within(bb, 0, 0.0, a)
                    or flat(bb, 0, a) and within(bb, 1, y0, y1))
    x, y = P[:, 0], P[:, 1]
    x0 = np.abs(x) <= tol
    tip = np.abs(x - a) <= tol
    if notches == 1:
        groups["notch_faces"] = PhysicalGroup("notch_faces", 2, notch(yu0, yu1))
        groups["impact_edge"] = PhysicalGroup("impact_edge", 0, np.flatnonzero(x0))
        groups["notch_tips"] = PhysicalGroup("notch_tips", 0, _sort_by(
            P, np.flatnonzero(tip & (y >= yu0 - tol) & (y <= yu1 + tol)), 2))
    else:
        up, lo = notch(yu0, yu1), notch(yl0, yl1)
        groups["notch_upper_faces"] = PhysicalGroup("notch_upper_faces", 2, up)
        groups["notch_lower_faces"] = PhysicalGroup("notch_lower_faces", 2, lo)
        groups["notch_faces"] = PhysicalGroup("notch_faces", 2, np.concatenate([up, lo]))
        groups["impact"] = PhysicalGroup("impact", 0, np.flatnonzero(x0 & (y >= yl1 - tol) & (y <= yu0 + tol)))
        groups["impact_edge"] = PhysicalGroup("impact_edge", 0, np.flatnonzero(x0))
        tu = _sort_by(P, np.flatnonzero(tip & (y >= yu0 - tol) & (y <= yu1 + tol)), 2)
        tl = _sort_by(P, np.flatnonzero(tip & (y >= yl0 - tol) & (y <= yl1 + tol)), 2)
        groups["notch_tip_upper"] = PhysicalGroup("notch_tip_upper", 0, tu)
        groups["notch_tip_lower"] = PhysicalGroup("notch_tip_lower", 0, tl)
        groups["notch_tips"] = PhysicalGroup("notch_tips", 0, np.concatenate([tu, tl]))
    groups["plate"] = PhysicalGroup("plate", 3, np.arange(raw["tets"].shape[0], dtype=np.int64))

    notch_text = f"one notch {a:g} x {2 * w2:g}" if notches == 1 else f"notches {a:g} x {2 * w2:g} at +-{s2:g}"
    src = (f"notched_plate(length={L:g}, width={2 * W2:g}, thickness={thickness:g}, {notch_text}, "
           f"element_size={element_size:g}, "
           + (f"band {band_size:g} over {band_width:g}, " if band_size is not None else "")
           + (f"jitter {jitter:g}, " if jitter > 0 else "") + f"seed {int(seed)}, "
           + (f"{layers} layers)" if layers else "3-D)"))
    mesh = _finish(raw, groups, src, internal={})
    _expect_nonempty(mesh, src)
    return mesh


def _size_field_expr(h_ref: str, jitter: float, seed: int, h: float) -> str:
    """gmsh MathEval expression ``h_ref * (1 + jitter * g(x, y))``, g a sum of random plane waves
    (unit rms) drawn with ``seed``."""
    rng = np.random.default_rng([seed, 7919])
    terms = []
    for _ in range(_SIZE_MODES):
        th, ph = rng.random() * 2 * math.pi, rng.random() * 2 * math.pi
        lam = (_SIZE_WAVELENGTH[0] + (_SIZE_WAVELENGTH[1] - _SIZE_WAVELENGTH[0]) * rng.random()) * h
        k = 2 * math.pi / lam
        # mathex refuses "+ -3*y": negative factors in parentheses
        terms.append(f"sin(({k * math.cos(th):.9f})*x + ({k * math.sin(th):.9f})*y + {ph:.9f})")
    amp = _SIZE_AMPLITUDE * jitter * math.sqrt(2.0 / _SIZE_MODES)  # each sine has rms 1/sqrt(2)
    return f"{h_ref}*(1 + {amp:.9f}*({' + '.join(terms)}))"


def _mesh_plate(profile, thickness, layers, h_max, h_min, box_field, jitter, optimize, seed) -> dict:
    """As :func:`gdem_fracture.mesh.beams._mesh_profile` for one polygon, with the plate's 2-D
    algorithm and (``jitter`` > 0) the seeded random size field. Returns the same dict."""
    import gmsh

    with GmshSession(_MODEL):
        fixed_settings(seed, optimize, algorithm_3d=10, extend_from_boundary=not (box_field or jitter > 0))
        opt = gmsh.option.setNumber
        opt("Mesh.Algorithm", _ALGORITHM_2D)
        opt("Mesh.MeshSizeMin", h_min * (1 - 2 * jitter) if jitter > 0 else h_min)
        opt("Mesh.MeshSizeMax", h_max * (1 + 2 * jitter))
        opt("Mesh.RecombineAll", 0)
        opt("Mesh.Recombine3DAll", 0)
        geo = gmsh.model.geo
        ids = [geo.addPoint(float(x), float(y), 0.0) for x, y in profile]
        loop = [geo.addLine(ids[i], ids[(i + 1) % len(ids)]) for i in range(len(ids))]
        surface = geo.addPlaneSurface([geo.addCurveLoop(loop)])
        kw = dict(numElements=[layers], heights=[1.0], recombine=False) if layers else {}
        out = geo.extrude([(2, surface)], 0.0, 0.0, float(thickness), **kw)
        volumes = [tag for dim, tag in out if dim == 3]
        geo.synchronize()
        f = gmsh.model.mesh.field
        ref = f"{float(h_max):.12g}"
        background = None
        if box_field:
            b = f.add("Box")
            for k, v in box_field.items():
                f.setNumber(b, k, float(v))
            background, ref = b, f"F{b}"
        if jitter > 0:
            m = f.add("MathEval")
            f.setString(m, "F", _size_field_expr(ref, jitter, seed, h_min))
            background = m
        if background is not None:
            f.setAsBackgroundMesh(background)
        _generate(layers)
        return _collect_mesh(volumes, [profile], thickness, layers)


def _jitter(points: np.ndarray, tets: np.ndarray, fixed: np.ndarray, fraction: float, seed: int) -> np.ndarray:
    """``points`` with every node not in ``fixed`` moved in x-y by ``fraction`` x its shortest
    edge times a point uniform in the unit disc (numpy generator seeded with ``seed``); moves
    whose tets would fall below max(MIN_QUALITY, half their quality) are undone."""
    P0 = np.asarray(points, np.float64)
    n = P0.shape[0]
    hmin = shortest_edge_at_nodes(P0, tets)
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.random(n)) * fraction * np.where(np.isfinite(hmin), hmin, 0.0)
    phi = rng.random(n) * 2.0 * math.pi
    move = np.ones(n, bool)
    move[fixed] = False
    d = np.zeros_like(P0)
    d[:, 0], d[:, 1] = r * np.cos(phi), r * np.sin(phi)
    d[~move] = 0.0
    return undo_bad_moves(P0, d, tets, MIN_QUALITY, _JITTER_ROUNDS)


__all__ = ["build_notched_plate"]
