"""A user law that raises, returns NaN or cannot be compiled is reported as the law's fault
(issue 17, item 5): the law's name and file, the bond, its opening and the time, exit code 2, one
line, no traceback without --debug; results written so far are kept. An unstable step with a
sane user law is still blamed on the step."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import h5py
import pytest

from gdem_fracture import error_catalogue as cat
from gdem_fracture.errors import EXIT_INPUT_ERROR, EXIT_UNSTABLE
from helpers_cli import one_line

ROOT = Path(__file__).resolve().parents[1]
_OPENING = re.compile(r"at bond (\d+) \(node pair (\d)\), opening \(dn, ds1, ds2\) = \(([^)]*)\) m, t = ([0-9.e+-]+) s")


def _case(tmp_path, law: str, command="run", **extra):
    case = cat.Case("user-law", "test", "", base="block", command=command,
                    edit=cat._USER_LAW + cat._SHORT_RUN + tuple(extra.get("edit", ())),
                    files=(("law.py", law),))
    return cat.prepare(case, tmp_path)


_one_line = one_line  # tests/helpers_cli.py


def _law(folder):
    import constitutive

    return constitutive.load_user_law(str(Path(folder) / "law.py"))


def test_a_law_that_raises_is_named_with_bond_opening_and_time(tmp_path):
    out = cat.run_in_process(_case(tmp_path, "law:raises"), tmp_path)
    line = _one_line(out, "bond law 'raising_law' (file ")
    assert "raised ValueError: opening beyond the table of this law" in line
    m = _OPENING.search(line)
    assert m, line
    opening = [float(x) for x in m.group(3).split(",")]
    assert math.hypot(*opening) > 1e-13  # the law's own condition for raising
    assert float(m.group(4)) > 0
    # the run's results so far are kept
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "raising_law" in summary["error"]
    with h5py.File(tmp_path / "out" / "results.h5", "r") as f:
        assert len(f["series/time"]) >= 1


def test_a_law_that_returns_nan_is_named_not_blamed_on_dt(tmp_path):
    out = cat.run_in_process(_case(tmp_path, "law:nan"), tmp_path)
    line = _one_line(out, "bond law 'nan_law' (file ")
    assert "returned NaN (tn)" in line and "lower time.dt" not in line
    m = _OPENING.search(line)
    assert m, line
    bond, pair, opening, t = int(m.group(1)), int(m.group(2)), [float(x) for x in m.group(3).split(",")], float(m.group(4))
    law = _law(tmp_path)
    stiffness = 100 * 72.8e9 / 1e-3
    assert math.isnan(law.traction(*opening, stiffness)[0])  # the reported opening does give NaN
    assert 0 < t <= 2e-6 and bond >= 0 and 0 <= pair <= 2


def test_the_replay_leaves_the_run_where_it_stopped(tmp_path):
    cat.run_in_process(_case(tmp_path, "law:nan"), tmp_path)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["t_end"] == pytest.approx(1e-6)  # the output step where the NaN was seen


def test_debug_shows_the_traceback_of_the_law(tmp_path):
    out = cat.run_in_process(_case(tmp_path, "law:raises") + ["--debug"], tmp_path)
    assert out.code == EXIT_INPUT_ERROR
    assert "Traceback" in out.stderr and "law.py" in out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("gdem: error: bond law 'raising_law'")


def test_a_law_that_raises_at_zero_opening_is_named_at_the_first_force_evaluation(tmp_path):
    text = cat.LAWS["raises"][1].replace("if dn * dn + ds1 * ds1 + ds2 * ds2 > 1.0e-26:", "if dn == 0.0:")
    out = cat.run_in_process(_case(tmp_path, text), tmp_path)
    _one_line(out, "raised ValueError: opening beyond the table of this law at bond")
    assert "t = 0 s (step 0)" in out.stderr


@pytest.mark.parametrize("kind, expect", [("not-compilable", "numba cannot compile its traction()"),
                                          ("wrong-arity", "returns UniTuple(float64 x 2), not 3 numbers")])
def test_a_law_numba_cannot_use_is_refused_by_gdem_check(tmp_path, kind, expect):
    out = cat.run_in_process(_case(tmp_path, f"law:{kind}", command="check"), tmp_path)
    line = _one_line(out, expect)
    assert "(file " in line and "docs/howto-user-law.md" in line


def test_the_numba_error_summary_names_the_line():
    from gdem_fracture.kernels.codegen import numba_error_summary

    class Fake(Exception):
        pass

    text = ("Failed in nopython mode pipeline (step: nopython frontend)\nUnknown attribute 'foo' of type float64\n\n"
            'File "my_law.py", line 12:\ndef traction(dn, ds1, ds2, k):\n    <source elided>\n'
            "    return dn.foo, 0.0, 0.0\n    ^\n\nDuring: typing of get attribute at my_law.py (12)")
    s = numba_error_summary(Fake(text))
    assert s.startswith("Unknown attribute 'foo' of type float64") and "my_law.py line 12: return dn.foo" in s


def test_an_unstable_step_with_a_sane_user_law_is_still_blamed_on_the_step(tmp_path, monkeypatch):
    import gdem_fracture.run as run_module

    real = run_module.choose_time_step

    def too_large(scenario, system):
        dt, stable = real(scenario, system)
        return 3.0 * dt, stable

    monkeypatch.setattr(run_module, "choose_time_step", too_large)
    linear = cat._law_file("    return stiffness * dn, stiffness * ds1, stiffness * ds2", "sane_law")
    argv = _case(tmp_path, linear, edit=(("time.end", 2.0e-5),))
    out = cat.run_in_process(argv, tmp_path)
    assert out.code == EXIT_UNSTABLE, out.stderr
    assert "sane_law" not in out.stderr and ("lower time.dt" in out.stderr or "step is unstable" in out.stderr)


def test_a_builtin_law_keeps_the_old_message(tmp_path, monkeypatch):
    import gdem_fracture.run as run_module

    real = run_module.choose_time_step
    monkeypatch.setattr(run_module, "choose_time_step", lambda sc, sy: (3.0 * real(sc, sy)[0], real(sc, sy)[1]))
    case = cat.Case("builtin", "", "", base="block", command="run", edit=(("time.end", 2.0e-5), ("output.plots", False)))
    out = cat.run_in_process(cat.prepare(case, tmp_path), tmp_path)
    assert out.code == EXIT_UNSTABLE and "bond law" not in out.stderr, out.stderr
