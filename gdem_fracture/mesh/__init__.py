"""Mesh input of the engine: a conforming linear-tet mesh (TetMesh) from the built-in
rod builder or a mesh file, its validity checks, face topology, quality and ordering."""
from gdem_fracture.mesh.checks import (
    FACE_NODES,
    boundary_faces,
    check_mesh,
    face_adjacency,
    orient_tets,
)
from gdem_fracture.mesh.ordering import compact_points, sort_tets
from gdem_fracture.mesh.quality import mesh_quality
from gdem_fracture.mesh.reader import read_mesh
from gdem_fracture.mesh.rod import build_rod
from gdem_fracture.mesh.tet_mesh import PhysicalGroup, TetMesh

# the built-in generators besides the rod: [mesh] generator name -> (module, function)
MESH_BUILDERS = {"notched_beam": ("gdem_fracture.mesh.beams", "build_notched_beam"),
                 "dcb": ("gdem_fracture.mesh.beams", "build_dcb"),
                 "notched_plate": ("gdem_fracture.mesh.plates", "build_notched_plate"),
                 "projectile_on_plate": ("gdem_fracture.mesh.projectile", "build_projectile_on_plate")}

__all__ = [
    "MESH_BUILDERS",
    "FACE_NODES",
    "PhysicalGroup",
    "TetMesh",
    "boundary_faces",
    "build_rod",
    "check_mesh",
    "compact_points",
    "face_adjacency",
    "mesh_quality",
    "orient_tets",
    "read_mesh",
    "sort_tets",
]
