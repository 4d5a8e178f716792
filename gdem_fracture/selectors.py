"""Pick node sets and surface-face sets of a mesh by box, plane or physical group."""
from __future__ import annotations

import numpy as np

from gdem_fracture.errors import InputError
from gdem_fracture.mesh.tet_mesh import TetMesh
from gdem_fracture.scene import BoxSelector, GroupSelector, PlaneSelector, Selector


def describe(selector: Selector) -> str:
    if isinstance(selector, BoxSelector):
        return f"box min={list(selector.lo)} max={list(selector.hi)}"
    if isinstance(selector, PlaneSelector):
        return f"plane through {list(selector.point)} normal {list(selector.normal)} tol {selector.tolerance:g}"
    return f"group '{selector.name}'"


def point_mask(mesh: TetMesh, selector: Selector) -> np.ndarray:
    """(n_points,) bool: mesh points picked by ``selector``.

    Boxes are widened by 1e-9 of the mesh's bounding-box diagonal so points that lie
    on a box face up to round-off (gmsh writes 0.49999999999 for 0.5) are inside.
    """
    pts = mesh.points
    if isinstance(selector, BoxSelector):
        tol = 1e-9 * float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
        lo, hi = np.asarray(selector.lo) - tol, np.asarray(selector.hi) + tol
        return np.all((pts >= lo) & (pts <= hi), axis=1)
    if isinstance(selector, PlaneSelector):
        n = np.asarray(selector.normal, dtype=float)
        n = n / np.linalg.norm(n)
        return np.abs((pts - np.asarray(selector.point)) @ n) <= selector.tolerance
    group = _group(mesh, selector)
    mask = np.zeros(mesh.n_points, dtype=bool)
    if group.dim == 3:
        mask[mesh.tets[group.entities].ravel()] = True
    else:
        mask[np.asarray(group.entities).ravel()] = True
    return mask


def face_mask(mesh: TetMesh, faces: np.ndarray, selector: Selector) -> np.ndarray:
    """(n_faces,) bool: surface faces (mesh node triplets, (n, 3)) whose 3 nodes are all picked."""
    if isinstance(selector, GroupSelector):
        group = _group(mesh, selector)
        if group.dim != 2:
            raise InputError(
                f"physical group '{selector.name}' has dimension {group.dim}, a face load needs a surface group",
                "name a surface (dim 2) physical group, or use a box or plane selector",
            )
        key = np.sort(faces, axis=1)
        gkey = np.sort(np.asarray(group.entities), axis=1)
        view = lambda a: np.ascontiguousarray(a, dtype=np.int64).view([("", np.int64)] * 3).ravel()
        return np.isin(view(key), view(gkey))
    picked = point_mask(mesh, selector)
    return picked[faces].all(axis=1)


def _group(mesh: TetMesh, selector: GroupSelector):
    if selector.name not in mesh.groups:
        from difflib import get_close_matches

        names = sorted(mesh.groups)
        near = get_close_matches(selector.name, names, n=1)
        known = f"its groups are {', '.join(names)}" if names else "it has no physical groups"
        problem = f"the mesh has no physical group '{selector.name}' ({known})"
        if near:
            problem += f"; did you mean '{near[0]}'?"
        raise InputError(problem, "name one of the mesh's physical groups (gmsh Physical Surface/Volume), "
                                  "or select by box or plane instead")
    return mesh.groups[selector.name]
