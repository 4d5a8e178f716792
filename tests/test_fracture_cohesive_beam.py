"""The implicit cohesive-crack reference of the notched beam (reference.cohesive_beam), on its own."""
import math

import numpy as np
import pytest

from gdem_fracture.reference.cohesive_beam import (
    REFERENCE_MESH,
    _envelope,
    cohesive_reference,
    reference_mesh,
    softening_of,
)
from gdem_fracture.reference.fracture import PETERSSON, interpolate_curve

COARSE = {"element_size": 0.04, "band_size": 0.01, "band_width": 0.04}


@pytest.mark.parametrize("softening", ["linear", "exponential", "xu_needleman", "petersson"])
def test_envelope_area_is_the_fracture_energy(softening):
    f_t, G_F, Kp = 3.3e6, 137.0, 1.5e14
    env, denv = _envelope(softening, f_t, G_F, Kp)
    w = np.linspace(0.0, 60 * G_F / f_t, 400001)
    area = np.trapezoid(env(w), w) if hasattr(np, "trapezoid") else np.trapz(env(w), w)
    assert area == pytest.approx(G_F, rel=2e-3)
    peak = env(w).max()
    assert peak == pytest.approx(f_t, rel=1e-3 if softening != "xu_needleman" else 1e-6)
    # the tangent is the derivative of the envelope (central differences away from the kinks)
    x = np.array([0.3, 1.7, 4.0]) * G_F / f_t
    h = 1e-4 * G_F / f_t
    assert denv(x) == pytest.approx((env(x + h) - env(x - h)) / (2 * h), rel=1e-3, abs=1e-3 * f_t / (G_F / f_t))


def test_softening_of_the_engine_laws():
    assert softening_of("exponential_softening") == "exponential"
    assert softening_of("exponential") == "xu_needleman"
    assert softening_of("petersson_bilinear") == "petersson"
    assert softening_of("bilinear") == softening_of("linear_softening") == "linear"
    with pytest.raises(ValueError):
        cohesive_reference(softening="cubic")


def test_petersson_beam_with_the_scenario_law():
    """ssnp166's law (exponential softening, 3.3 MPa, 137 N/m) on Petersson's beam: within 1 %
    of both published points (the scenario header's -0.2 % / -0.5 % are on a 4 x finer mesh)."""
    ref = cohesive_reference(f_t=3.3e6, G_F=137.0, softening="exponential", d_max=1.0e-3, **REFERENCE_MESH)
    assert ref["geometry"]["span"] == 2.0 and ref["mesh"]["n_ligament_nodes"] > 20
    for (d, p) in PETERSSON["points"]:
        assert interpolate_curve(ref["deflection"], ref["P"], d) == pytest.approx(p, rel=0.01)
    assert ref["P"].max() == pytest.approx(781.1, abs=1.0)  # regression: the value in docs/fracture-benchmarks.md


def _slope(ref):
    return ref["P"][1] / ref["deflection"][1]


def test_elastic_slope_scales_with_the_beam_size():
    """Geometrically similar beams (every length x 1/2, mesh too) have half the elastic stiffness
    (P / delta ~ E x length): the geometry arguments are used, not Petersson's defaults."""
    big = cohesive_reference(softening="linear", d_max=2e-6, n_steps=2, **COARSE)
    small = cohesive_reference(softening="linear", span=1.0, depth=0.1, thickness=0.025, notch_depth=0.05,
                               notch_width=0.0025, d_max=1e-6, n_steps=2, **{k: v / 2 for k, v in COARSE.items()})
    assert small["geometry"] == {"span": 1.0, "depth": 0.1, "thickness": 0.025, "notch_depth": 0.05,
                                 "notch_width": 0.0025, "overhang": 0.0, "plane_strain": False}
    assert _slope(small) / _slope(big) == pytest.approx(0.5, rel=1e-3)


def test_elastic_slope_against_beam_theory_and_plane_strain():
    """A shallow notch: the slope is Timoshenko's 3-point-bending stiffness within the stiffness
    error of coarse linear tets (a few %); plane strain is stiffer than plane stress by about
    1 / (1 - nu^2)."""
    E, nu, L, h, b = 30e9, 0.2, 2.0, 0.2, 0.05
    kw = dict(E=E, nu=nu, notch_depth=0.004, notch_width=0.002, d_max=2e-6, n_steps=2, softening="linear", **COARSE)
    stress = cohesive_reference(**kw)
    strain = cohesive_reference(plane_strain=True, **kw)
    I, G = b * h**3 / 12.0, E / (2 * (1 + nu))
    k_beam = 1.0 / (L**3 / (48 * E * I) + L / (4 * (5.0 / 6.0) * G * b * h))
    assert _slope(stress) / k_beam == pytest.approx(1.0, abs=0.06)  # measured +3.6 %
    assert 1.0 < _slope(strain) / _slope(stress) < 1.0 / (1 - nu**2) + 0.01


def test_reference_mesh_scales_with_depth():
    assert reference_mesh(0.2) == REFERENCE_MESH
    assert reference_mesh(0.1) == {k: v / 2 for k, v in REFERENCE_MESH.items()}
    assert not math.isnan(reference_mesh(0.4)["band_width"])
