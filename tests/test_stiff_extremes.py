"""Stiff and extreme cases run stable with the automatic step and close their energy balance to 1e-3."""
import numpy as np
import pytest

import constitutive
from gdem_fracture.integrator import ExplicitIntegrator
from gdem_fracture.loads.nodal import resolve_traction
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.mesh.quality import mesh_quality
from gdem_fracture.mesh.tet_mesh import TetMesh
from gdem_fracture.scene import HalfSine, MaterialSpec, PlaneSelector, TractionLoad
from gdem_fracture.stable_dt import stable_time_step
from gdem_fracture.systems import ParticleSystem

ALU = MaterialSpec(2789.0, 72.8e9, 0.33)


def graded_box():
    """A block whose cells are 0.1 mm next to 10 mm (x), 5 mm (y, z)."""
    xs = np.concatenate([[0.0, 1e-4, 2e-4], 2e-4 + 1e-2 * np.arange(1, 3)])
    m = structured_box((len(xs) - 1, 2, 2), (1.0, 0.01, 0.01))
    m.points[:, 0] = np.interp(m.points[:, 0], np.linspace(0, 1, len(xs)), xs)
    return m


def sliver_box():
    """A block with a node pushed almost onto the opposite face of its cells: sliver tets."""
    m = structured_box((3, 3, 3), (0.03, 0.03, 0.03))
    centre = np.argmin(np.linalg.norm(m.points - 0.01, axis=1))  # an interior node at (10, 10, 10) mm
    m.points[centre] += np.array([0.0098, 0.0, 0.0])
    return TetMesh(m.points, m.tets, source="sliver box")


CASES = {
    "bonds at 1e6 E per mm": (structured_box((2, 2, 4), (0.01, 0.01, 0.02)), 1e6 * 72.8e9 / 1e-3),
    "sliver tets": (sliver_box(), 100 * 72.8e9 / 1e-3),
    "0.1 mm beside 10 mm": (graded_box(), 100 * 72.8e9 / 1e-3),
}


@pytest.mark.parametrize("name", list(CASES))
def test_runs_stable_with_the_automatic_step(name):
    mesh, K = CASES[name]
    quality = mesh_quality(mesh)
    system = ParticleSystem(mesh, ALU, constitutive.get_law("linear_elastic"), {"stiffness": K})
    stable = stable_time_step(system)
    dt = 0.9 * stable.dt_stable
    zmax = mesh.points[:, 2].max()
    pulse = HalfSine(amplitude=1e6, duration=400 * dt)
    load = resolve_traction(system, TractionLoad(faces=PlaneSelector((0, 0, zmax), (0, 0, 1), 1e-9),
                                                 direction=(0.3, 0.0, -1.0), time_function=pulse), 0)
    integ = ExplicitIntegrator(system, [load], [], dt)
    worst = 0.0
    for k in range(1, 41):
        integ.advance_to(k * 50 * dt)
        led = integ.measure()
        worst = max(worst, abs(led.residual) / led.largest)
    assert np.isfinite(integ.state.u).all()
    assert worst < 1e-3, (name, worst, quality["min"])
    if name == "sliver tets":
        assert quality["min"] < 0.1  # the case really is a sliver mesh, and its quality is reported
