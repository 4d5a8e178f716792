"""Time functions: thesis pulse numbers (brief), exact integrals, CSV tables."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from gdem_fracture.errors import InputError
from gdem_fracture.loads.time_functions import (
    P7_COEFFS_SI, THESIS_AREA, load_table_csv, make_time_function, p7)
from gdem_fracture.scene import Constant, HalfSine, SmoothRamp, Table, ThesisPulse

A = 3.14e-4  # m^2, pi_approx * 100 mm^2


def _peak(f, t_end, n=200001):
    t = np.linspace(0.0, t_end, n)
    v = f(t)
    i = int(np.argmax(v))
    return v[i], t[i]


def test_area_constant():
    assert THESIS_AREA == pytest.approx(A, rel=1e-15)


def test_thesis_pulse_matches_brief_derived_numbers():
    f = make_time_function(ThesisPulse())
    peak, t_peak = _peak(f, 1.755e-4)
    assert peak * A == pytest.approx(514.0, rel=5e-3)          # N
    assert peak == pytest.approx(1.637e6, rel=5e-3)            # Pa
    assert t_peak == pytest.approx(73.3e-6, rel=5e-3)          # s
    assert f.integral(1.0) * A == pytest.approx(0.04675, rel=5e-3)  # N s
    assert f.support == (0.0, 1.755e-4)


def test_thesis_pulse_scale_10_same_impulse_ten_times_peak():
    f1 = make_time_function(ThesisPulse(1.0))
    f10 = make_time_function(ThesisPulse(10.0))
    p1, tp1 = _peak(f1, 1.755e-4)
    p10, tp10 = _peak(f10, 1.755e-5)
    assert p10 == pytest.approx(10.0 * p1, rel=1e-9)
    assert tp10 == pytest.approx(tp1 / 10.0, rel=1e-4)
    assert f10.integral(1.0) == pytest.approx(f1.integral(1.0), rel=1e-12)
    assert f10.support[1] == pytest.approx(1.755e-5, rel=1e-15)
    assert f10(2.0e-5) == 0.0


def test_scaled_horner_equals_definition():
    t = np.linspace(0.0, 1.755e-4, 1001)
    naive = np.polyval(np.array(P7_COEFFS_SI), t)
    assert np.max(np.abs(p7(t) - naive)) < 1e-9 * 514.0
    f = make_time_function(ThesisPulse())
    assert np.allclose(f(t), naive / A, rtol=0, atol=1e-9 * 1.637e6)


def test_p7_end_values_and_cutoff():
    # The polynomial does not vanish at its ends: 6.42 N at t = 0, -0.44 N at the cut-off.
    assert p7(0.0) == pytest.approx(6.42282344770129, rel=1e-12)
    assert p7(1.755e-4) == pytest.approx(-0.4423, abs=1e-3)
    f = make_time_function(ThesisPulse())
    assert f(0.0) * A == pytest.approx(6.42282344770129, rel=1e-12)
    assert f(1.755e-4) * A == pytest.approx(-0.4423, abs=1e-3)
    assert f(1.7551e-4) == 0.0 and f(-1e-9) == 0.0


def test_vectorised_shapes_and_dtype():
    f = make_time_function(ThesisPulse())
    t = np.linspace(0, 2e-4, 12).reshape(3, 4)
    for out in (f(t), f.integral(t)):
        assert out.shape == (3, 4) and out.dtype == np.float64
    assert np.ndim(f(1e-5)) == 0


SPECS = [
    ThesisPulse(1.0),
    ThesisPulse(10.0),
    HalfSine(amplitude=2.0e6, duration=5e-5, start=1e-5),
    Constant(3.5),
    SmoothRamp(value=4.0, duration=2e-5, start=1e-5),
    Table(times=(0.0, 1e-5, 3e-5, 4e-5), values=(0.0, 2.0, -1.0, 0.5)),
    Table(times=(5e-6, 1e-5, 3e-5), values=(1.0, 2.0, 0.5), hold_last=True),
]


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: type(s).__name__)
def test_integral_matches_quadrature(spec):
    f = make_time_function(spec)
    breaks = [0.0, 1e-5, 3e-5, 4e-5, 5e-6, 6e-5, 1.755e-5, 1.755e-4]
    for t in (-1e-5, 0.0, 7e-6, 2.5e-5, 4.5e-5, 1.0e-4, 2.5e-4):
        pts = [b for b in breaks if 0 < b < t]
        ref = quad(lambda s: float(f(s)), 0.0, t, points=pts or None, limit=200,
                   epsabs=0.0, epsrel=1e-11)[0] if t > 0 else 0.0
        scale = max(abs(quad(lambda s: abs(float(f(s))), 0.0, 2.5e-4, points=breaks, limit=200)[0]), 1e-30)
        assert f.integral(t) == pytest.approx(ref, abs=1e-8 * scale), t


def test_half_sine_values_and_support():
    f = make_time_function(HalfSine(amplitude=2.0, duration=4.0, start=1.0))
    assert np.allclose(f(np.array([0.5, 1.0, 3.0, 5.0, 6.0])), [0, 0, 2.0, 0, 0], atol=1e-12)
    assert f.support == (1.0, 5.0)
    assert f.integral(10.0) == pytest.approx(2.0 * 4.0 * 2 / math.pi)


def test_smooth_ramp_is_c1():
    f = make_time_function(SmoothRamp(value=3.0, duration=2.0, start=1.0))
    assert f(1.0) == 0.0 and f(3.0) == pytest.approx(3.0) and f(10.0) == pytest.approx(3.0)
    assert f(2.0) == pytest.approx(1.5)
    h = 1e-6
    for t0 in (1.0, 3.0):  # slope vanishes at both ends, from both sides
        assert abs(f(t0 + h) - f(t0)) / h < 1e-4 and abs(f(t0) - f(t0 - h)) / h < 1e-4
    assert f.support == (1.0, math.inf)


def test_table_interpolation_and_hold_last():
    f = make_time_function(Table(times=(1.0, 2.0, 4.0), values=(1.0, 3.0, 1.0)))
    assert np.allclose(f(np.array([0.5, 1.0, 1.5, 3.0, 4.0, 5.0])), [0, 1, 2, 2, 1, 0])
    g = make_time_function(Table(times=(1.0, 2.0, 4.0), values=(1.0, 3.0, 1.0), hold_last=True))
    assert g(5.0) == 1.0 and g.support == (1.0, math.inf)
    assert g.integral(5.0) == pytest.approx(2.0 + 4.0 + 1.0)


def test_constant():
    f = make_time_function(Constant(2.0))
    assert f(-1.0) == 0.0 and f(0.0) == 2.0 and f.integral(3.0) == 6.0 and f.support == (0.0, math.inf)


@pytest.mark.parametrize("spec, words", [
    (HalfSine(amplitude=1.0, duration=0.0), "duration must be a positive"),
    (SmoothRamp(value=1.0, duration=-1.0), "duration must be a positive"),
    (ThesisPulse(scale=0.0), "scale must be a positive"),
    (Table(times=(0.0, 1.0, 1.0), values=(0.0, 1.0, 2.0)), "strictly increasing"),
    (Table(times=(0.0, float("nan")), values=(0.0, 1.0)), "NaN"),
    (Table(times=(0.0,), values=(0.0,)), "at least 2 points"),
    (Table(times=(0.0, 1.0), values=(0.0,)), "equal length"),
])
def test_bad_specs_raise_input_error(spec, words):
    with pytest.raises(InputError) as err:
        make_time_function(spec)
    assert words in err.value.problem and err.value.fix


# ----------------------------------------------------------------------------- CSV
def test_csv_with_header(tmp_path):
    p = tmp_path / "load.csv"
    p.write_text("time,value\n0.0, 0.0\n\n1e-5,2.5\n# comment\n2e-5,0\n")
    tab = load_table_csv(p)
    assert tab.times == (0.0, 1e-5, 2e-5) and tab.values == (0.0, 2.5, 0.0)
    assert tab.source == str(p)
    assert make_time_function(tab)(0.5e-5) == pytest.approx(1.25)


def test_csv_without_header(tmp_path):
    p = tmp_path / "load.csv"
    p.write_text("0,1\n1,2\n")
    assert load_table_csv(p, hold_last=True) == Table((0.0, 1.0), (1.0, 2.0), str(p), True)


@pytest.mark.parametrize("text, problem, fix", [
    ("t,v\n0,0\n1,2,3\n", "line 3: malformed row '1,2,3'", "exactly two numbers per row"),
    ("t,v\n0,0\n1,abc\n", "line 3: malformed row '1,abc'", "exactly two numbers per row"),
    ("0,0\nt,v\n", "line 2: malformed row 't,v'", "exactly two numbers per row"),
    ("t,v\n0,0\n2,1\n2,3\n", "line 4: time 2.0 is not greater than the previous time 2.0",
     "strictly increasing"),
    ("t,v\n0,0\n1,0\n0.5,1\n", "line 4: time 0.5 is not greater", "sort the rows"),
    ("t,v\n0,0\n1,nan\n", "line 3: NaN or infinite entry", "finite number"),
    ("t,v\n0,0\n", "needs at least 2 data rows, found 1", "add 'time,value' rows"),
    ("", "needs at least 2 data rows, found 0", "add 'time,value' rows"),
])
def test_csv_errors(tmp_path, text, problem, fix):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(InputError) as err:
        load_table_csv(p)
    assert problem in err.value.problem
    assert "bad.csv" in err.value.problem
    assert fix in err.value.fix


def test_csv_missing_file(tmp_path):
    with pytest.raises(InputError) as err:
        load_table_csv(tmp_path / "nope.csv")
    assert "does not exist" in err.value.problem and "nope.csv" in err.value.problem
    assert "check the path" in err.value.fix
