"""Semi-infinite rod reference (and the section plots that show it)."""
import math
import warnings

import numpy as np
import pytest

from gdem_fracture.loads.time_functions import make_time_function
from gdem_fracture.output.plots import plot_energies, plot_sections
from gdem_fracture.reference.analytic_rod import (
    TruncatedPulseWarning, bar_speed, first_transit_window, rod_displacement, rod_velocity)
from gdem_fracture.reference.metrics import arrival_time, peak_value
from gdem_fracture.scene import HalfSine, ThesisPulse

E, RHO = 72.8e9, 2789.0
C = math.sqrt(E / RHO)
A = 3.14e-4


def test_bar_speed():
    assert bar_speed(E, RHO) == pytest.approx(5109.0, rel=2e-4)


def test_velocity_travels_at_bar_speed():
    pulse = make_time_function(ThesisPulse())
    t = np.arange(0.0, 4e-4, 1e-7)
    v0 = rod_velocity(pulse, 0.0, t, E, RHO)
    for x in (0.25, 0.5, 1.0):
        vx = rod_velocity(pulse, x, t, E, RHO)
        shift = arrival_time(t, vx) - arrival_time(t, v0)
        assert shift == pytest.approx(x / C, abs=2e-8)
        assert np.all(vx[t < x / C] == 0.0)
        # exact shape preservation: v(x, t + x/c) = v(0, t)
        assert np.allclose(rod_velocity(pulse, x, t + x / C, E, RHO), v0, rtol=0, atol=1e-12)


def test_peak_particle_velocity_matches_brief():
    pulse = make_time_function(ThesisPulse())
    t = np.arange(0.0, 3e-4, 1e-7)
    pk, tpk = peak_value(t, rod_velocity(pulse, 0.5, t, E, RHO))
    assert pk == pytest.approx(0.1149, rel=5e-3)  # sigma_max / (rho c0), toward the far end
    assert tpk == pytest.approx(0.5 / C + 73.3e-6, rel=5e-3)


def test_displacement_derivative_is_velocity():
    pulse = make_time_function(HalfSine(amplitude=1.0e6, duration=5e-5))
    t = np.linspace(0.0, 3e-4, 30001)
    x = 0.3
    u = rod_displacement(pulse, x, t, E, RHO)
    v = rod_velocity(pulse, x, t, E, RHO)
    dudt = np.gradient(u, t)
    assert np.max(np.abs(dudt - v)) < 1e-3 * np.max(np.abs(v))


def test_final_displacement_is_impulse_times_c_over_e():
    pulse = make_time_function(ThesisPulse())
    u = rod_displacement(pulse, 0.5, 1.0e-3, E, RHO)
    assert u == pytest.approx(C / E * 0.04675 / A, rel=5e-3)


def test_broadcasting_and_bad_x():
    pulse = make_time_function(ThesisPulse())
    x = np.array([0.0, 0.25, 0.5])
    t = np.linspace(0, 3e-4, 7)
    assert rod_velocity(pulse, x[:, None], t[None, :], E, RHO).shape == (3, 7)
    assert rod_displacement(ThesisPulse(), x[:, None], t[None, :], E, RHO).shape == (3, 7)
    with pytest.raises(ValueError):
        rod_velocity(pulse, -0.1, t, E, RHO)


def test_first_transit_window():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lo, hi = first_transit_window(0.5, 1.0, C, 1.755e-4)  # rod middle: pulse fits
    assert lo == 0.0 and hi == pytest.approx(1.5 / C)
    with pytest.warns(TruncatedPulseWarning):
        first_transit_window(0.75, 1.0, C, 1.755e-4)  # reflection returns mid-pulse
    with pytest.raises(ValueError):
        first_transit_window(1.5, 1.0, C, 1e-4)


def _is_png(path):
    data = path.read_bytes()
    return len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"


def test_plots_write_png(tmp_path):
    pulse = make_time_function(ThesisPulse())
    t = np.arange(0.0, 4e-4, 1e-6)
    ref = {f"x = {x} m": rod_velocity(pulse, x, t, E, RHO) for x in (0.0, 0.25, 0.5)}
    eng = {k: 1.02 * np.roll(v, 2) for k, v in ref.items()}
    p = plot_sections(tmp_path / "sub" / "sections.png", t, eng, ref,
                      ylabel="velocity (m/s)", title="rod")
    assert _is_png(p)
    p2 = plot_sections(tmp_path / "noref.png", t, eng, None, ylabel="v (m/s)", title="")
    assert _is_png(p2)
    ke = 0.5 * t
    p3 = plot_energies(tmp_path / "energy.png", t, {"kinetic": ke, "internal": 1 - ke, "total": ke * 0 + 1})
    assert _is_png(p3)
