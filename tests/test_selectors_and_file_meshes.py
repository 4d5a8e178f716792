"""Selectors (box, plane, physical group) and a scenario on an external mesh file."""
import meshio
import numpy as np
import pytest

from gdem_fracture.errors import InputError
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.mesh.checks import boundary_faces
from gdem_fracture.mesh.tet_mesh import PhysicalGroup
from gdem_fracture.run import run_scenario
from gdem_fracture.scene import BoxSelector, GroupSelector, PlaneSelector
from gdem_fracture.selectors import face_mask, point_mask


@pytest.fixture()
def mesh():
    m = structured_box((2, 2, 3), (0.02, 0.02, 0.03))
    faces, _, _ = boundary_faces(m.tets)
    top = faces[np.all(np.isclose(m.points[faces][:, :, 2], 0.03), axis=1)]
    m.groups["top"] = PhysicalGroup("top", 2, top)
    return m, faces


def test_box_plane_and_group_pick_the_same_top_faces(mesh):
    m, faces = mesh
    by_box = face_mask(m, faces, BoxSelector((-1, -1, 0.03), (1, 1, 1)))
    by_plane = face_mask(m, faces, PlaneSelector((0, 0, 0.03), (0, 0, 2.0), 1e-9))
    by_group = face_mask(m, faces, GroupSelector("top"))
    assert by_box.sum() == 8  # 2 x 2 cells, 2 triangles each
    np.testing.assert_array_equal(by_box, by_plane)
    np.testing.assert_array_equal(by_box, by_group)
    assert point_mask(m, PlaneSelector((0, 0, 0), (0, 0, 1), 1e-9)).sum() == 9


def test_unknown_group_names_the_nearest(mesh):
    m, faces = mesh
    with pytest.raises(InputError, match="did you mean 'top'"):
        face_mask(m, faces, GroupSelector("tpo"))


SCENARIO = """
[scenario]
name = "block_pulse"
[mesh]
generator = "file"
file = "{file}"
scale = 1.0e-3
[material]
density = 2789.0
young_modulus = 72.8e9
poisson_ratio = 0.33
[bond]
stiffness = {{ multiple_of_E = 100.0, per_length = 1.0e-3 }}
[[loads]]
kind = "traction"
faces = {{ plane = {{ point = [0.0, 0.0, 0.03], normal = [0.0, 0.0, 1.0], tolerance = 1e-9 }} }}
direction = "inward_normal"
time_function = {{ kind = "half_sine", amplitude = 1.0e6, duration = 5.0e-6 }}
[time]
end = 1.0e-5
output_interval = 1.0e-7
[output]
sections = [0.015]
plots = false
"""


@pytest.mark.parametrize("ext", [".msh", ".inp", ".vtu", ".mesh"])
def test_scenario_runs_on_an_external_mesh_in_mm(tmp_path, ext):
    box = structured_box((2, 2, 3), (20.0, 20.0, 30.0))  # mm, scaled by the scenario
    path = tmp_path / f"block{ext}"
    meshio.write(str(path), meshio.Mesh(box.points, [("tetra", box.tets)]),
                 **({"file_format": "gmsh22", "binary": False} if ext == ".msh" else {}))
    scen = tmp_path / "block.toml"
    scen.write_text(SCENARIO.format(file=path.name))
    s = run_scenario(scen, out=tmp_path / "out", progress=False, log=lambda *a: None)
    assert s["status"] == "finished" and s["n_tets"] == 72
    assert s["energy_balance_error"] < 1e-3
    # the half-sine impulse 2/pi A tau over the 20 x 20 mm face
    impulse = 2 / np.pi * 1.0e6 * 5.0e-6 * 4e-4
    np.testing.assert_allclose(np.linalg.norm(s["impulse_applied"]), impulse, rtol=1e-3)
    np.testing.assert_allclose(s["momentum_final"], s["impulse_applied"], rtol=1e-9, atol=1e-15)
