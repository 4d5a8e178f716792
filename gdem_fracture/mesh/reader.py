"""Read an external linear-tet mesh file (via meshio) into a TetMesh.

Supported: gmsh ``.msh`` (2.2 and 4.1), Abaqus ``.inp``, Medit ``.mesh``, VTK ``.vtu``
and legacy ``.vtk``. Only 4-node ``tetra`` cells make the body; triangles and vertices
only serve named groups. Named groups come from gmsh physical groups (``field_data``
plus ``gmsh:physical`` tags or meshio ``cell_sets``), Abaqus ELSETs (cell sets) and
NSETs (point sets, dim 0). gmsh dim-1 (line) groups are not kept.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.mesh.checks import orient_face_groups, orient_tets
from gdem_fracture.mesh.ordering import compact_points
from gdem_fracture.mesh.tet_mesh import PhysicalGroup, TetMesh

SUPPORTED = {".msh": "gmsh", ".inp": "abaqus", ".mesh": "medit", ".vtu": "vtu", ".vtk": "vtk"}
_SUPPORTED_TEXT = ", ".join(SUPPORTED)
_VOLUME_CELLS = {"tetra", "tetra10", "hexahedron", "hexahedron20", "hexahedron27", "wedge",
                 "wedge15", "pyramid", "pyramid13", "pyramid14"}
_CELL_DIM = {"vertex": 0, "triangle": 2, "tetra": 3}
_NO_TETS_FIX = "mesh the volume with 4-node tets (gmsh -3), second-order tets are not supported"


def read_mesh(path, scale: float = 1.0, fix_orientation: bool = False) -> TetMesh:
    """Read ``path`` and return a compact TetMesh with coordinates multiplied by ``scale``.

    Inverted tets are flipped (two nodes swapped) if ``fix_orientation``; otherwise they
    are kept as read and ``check_mesh`` rejects them. Raises InputError for a missing,
    unreadable or unsupported file, or one without linear tets.
    """
    path = Path(path)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not (np.isfinite(scale) and scale > 0):
        raise InputError(f"mesh scale must be a positive number, got {scale!r}",
                         "set mesh.scale, e.g. 0.001 for a file in mm")
    return mesh_from_meshio(_read_meshio(path), scale=scale, fix_orientation=fix_orientation, source=path)


def mesh_from_meshio(raw, scale: float = 1.0, fix_orientation: bool = False, source="<meshio.Mesh>") -> TetMesh:
    """A TetMesh from a ``meshio.Mesh`` (its tetra blocks; named groups from cell sets, gmsh
    physical tags or point sets), coordinates multiplied by ``scale``."""
    path = Path(str(source))
    types = [c.type for c in raw.cells]
    _check_cell_types(path, types)

    points = np.asarray(raw.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"mesh file {path} is not 3-D (points have shape {points.shape})",
                         "write a 3-D volume mesh")
    points = points * float(scale)

    blocks = [np.asarray(c.data, dtype=np.int64) for c in raw.cells]
    tet_blocks = [i for i, t in enumerate(types) if t == "tetra"]
    tets = np.concatenate([blocks[i] for i in tet_blocks])
    # global tet index of each row of each tetra block
    tet_offset = dict(zip(tet_blocks, np.cumsum([0] + [len(blocks[i]) for i in tet_blocks])[:-1]))

    groups, tets = _groups(raw, types, blocks, tets, tet_offset)
    mesh = compact_points(TetMesh(points, tets, groups, str(source)))
    if fix_orientation:
        mesh, _ = orient_tets(mesh)
    if np.all(mesh.volumes() > 0):  # else check_mesh rejects the mesh anyway
        orient_face_groups(mesh)
    return mesh


def _check_cell_types(path: Path, types: list[str]) -> None:
    """Reject files without linear tets, with second-order tets or other volume cells."""
    found = ", ".join(dict.fromkeys(types)) or "no cells"
    quadratic = sorted({t for t in types if t.startswith("tetra") and t != "tetra"})
    note = (f"; {', '.join(quadratic)} cells are second-order tetrahedra, which are not supported"
            if quadratic else "")
    if "tetra" not in types:
        raise InputError(f"mesh file {path} has no linear tetrahedra (found: {found}){note}",
                         _NO_TETS_FIX)
    if quadratic:
        raise InputError(f"mesh file {path} mixes linear and second-order tetrahedra "
                         f"(found: {found}){note}", _NO_TETS_FIX)
    other_vol = sorted({t for t in types if t in _VOLUME_CELLS and t != "tetra"})
    if other_vol:
        raise InputError(
            f"mesh file {path} has non-tetrahedral volume cells ({', '.join(other_vol)}); "
            f"the engine needs a pure linear-tet mesh (found: {found})", _NO_TETS_FIX)


def _read_meshio(path: Path):
    import meshio

    ext = path.suffix.lower()
    if ext not in SUPPORTED:
        raise InputError(f"mesh file {path} has unsupported extension {ext or '(none)'!r}",
                         f"use one of {_SUPPORTED_TEXT}")
    if not path.exists():
        raise InputError(f"mesh file {path} does not exist (working directory {os.getcwd()})",
                         "check the path; relative paths are relative to the scenario file")
    if not path.is_file():
        raise InputError(f"mesh file {path} is not a file", "give the path of a mesh file")
    # the format's own reader: meshio.read() calls sys.exit() on a ReadError
    reader = getattr(meshio, SUPPORTED[ext]).read
    try:
        return reader(str(path))
    except Exception as exc:  # meshio raises many types (ReadError, ValueError, KeyError, ...)
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"cannot read mesh file {path} as {SUPPORTED[ext]} ({msg[:200]})",
                         f"write the file with gmsh/meshio in one of {_SUPPORTED_TEXT}") from None


def _groups(raw, types, blocks, tets, tet_offset):
    """Named groups of the file, and the tets with gmsh's per-group duplicates removed.

    Returns ``(groups, tets)``; groups reference the returned tets and the file's points.
    """
    members: dict[str, tuple[int, list]] = {}  # name -> (dim, [entity arrays])

    def add(name, dim, arr):
        d, lst = members.setdefault(name, (dim, []))
        if d == dim:
            lst.append(arr)

    def block_entities(i, rows):
        dim = _CELL_DIM[types[i]]
        if dim == 3:
            return dim, tet_offset[i] + rows
        if dim == 2:
            return dim, blocks[i][rows]
        return dim, blocks[i][rows].ravel()

    cell_sets = {k: v for k, v in raw.cell_sets.items() if not k.startswith("gmsh:")}
    phys = raw.cell_data.get("gmsh:physical")
    tet_tag = None
    if cell_sets:  # gmsh 4.1 (all physical tags of an entity), Abaqus ELSET, ...
        for name, per_block in cell_sets.items():
            for i, rows in enumerate(per_block):
                if rows is None or len(rows) == 0 or types[i] not in _CELL_DIM:
                    continue
                add(name, *block_entities(i, np.asarray(rows, dtype=np.int64)))
    elif phys is not None and len(phys) == len(types) and raw.field_data:  # gmsh 2.2
        tags = [np.asarray(p).astype(np.int64).ravel() for p in phys]
        tet_tag = np.concatenate([tags[i] for i in tet_offset])
        for name, (tag, dim) in ((n, tuple(int(x) for x in v[:2])) for n, v in raw.field_data.items()):
            for i, t in enumerate(types):
                if _CELL_DIM.get(t) == dim:
                    rows = np.flatnonzero(tags[i] == tag)
                    if rows.size:
                        add(name, *block_entities(i, rows))
    for name, pts in raw.point_sets.items():  # Abaqus NSET
        if not name.startswith("gmsh:"):
            add(name, 0, np.asarray(pts, dtype=np.int64).ravel())

    new_index = None
    if tet_tag is not None:
        tets, new_index = _merge_group_copies(tets, tet_tag)

    groups = {}
    for name, (dim, arrs) in members.items():
        e = np.concatenate(arrs) if arrs else np.empty(0, np.int64)
        if dim == 3:
            if new_index is not None:
                e = new_index[e]
            e = np.unique(e)
        elif dim == 0:
            e = np.unique(e)
        else:
            e = e.reshape(-1, 3)
        groups[name] = PhysicalGroup(name, dim, e)
    return groups, tets


def _merge_group_copies(tets: np.ndarray, tag: np.ndarray):
    """gmsh MSH 2 writes a tet once per physical group it belongs to. Drop a row that
    repeats an earlier row node for node with a *different* physical tag (a genuine
    duplicate with the same tag is kept so that check_mesh reports it).

    Returns ``(kept_tets, new_index)`` with new_index (n_rows,) mapping every input
    row to its kept row (copies map to the first occurrence).
    """
    n = tets.shape[0]
    order = np.lexsort((np.arange(n),) + tuple(tets.T[::-1]))
    s = tets[order]
    start = np.ones(n, dtype=bool)
    start[1:] = np.any(s[1:] != s[:-1], axis=1)
    run = np.cumsum(start) - 1
    first = order[np.flatnonzero(start)][run]  # first occurrence (lowest row) of each run
    drop = np.zeros(n, dtype=bool)
    drop[order] = tag[order] != tag[first]
    keep_id = np.cumsum(~drop) - 1
    new_index = np.where(drop, 0, keep_id)
    rep = np.empty(n, dtype=np.int64)
    rep[order] = first
    new_index[drop] = keep_id[rep[drop]]
    return tets[~drop], new_index
