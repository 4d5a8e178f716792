"""Plausibility before cost (issue 17, item 4): steps, memory, wall time, the bond-stiffness unit
trap and huge mesh targets are refused (or warned about) before anything big is allocated."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gdem_fracture import error_catalogue as cat
from gdem_fracture import plausibility as pl
from gdem_fracture.errors import InputError
from helpers_cli import one_line

ROOT = Path(__file__).resolve().parents[1]


def _block(tmp_path, *edit, command="check"):
    """The catalogue's block scene (480 tets, the default scenario on a file mesh) with ``edit``."""
    case = cat.Case("plausibility", "test", "", base="block", edit=tuple(edit), command=command)
    return cat.prepare(case, tmp_path)


def _run(argv, folder, *extra):
    return cat.run_in_process(list(argv) + list(extra), folder)


_one_line = one_line  # tests/helpers_cli.py


@pytest.fixture
def no_build(monkeypatch):
    """Fail the test if the mesh or the system is built (the refusal must come first)."""
    import gdem_fracture.model_builder as mb
    import gdem_fracture.run  # noqa: F401  (imported now: it binds build_model at import)

    def refuse(*a, **k):
        raise AssertionError("the model was built before the refusal")

    monkeypatch.setattr(mb, "build_model", refuse)


@pytest.fixture
def no_lanczos(monkeypatch):
    """Fail the test if the stable step (Lanczos) is computed."""
    import gdem_fracture.run as run
    import gdem_fracture.stable_dt as sd

    def refuse(*a, **k):
        raise AssertionError("the stable step was computed before the refusal")

    monkeypatch.setattr(run, "choose_time_step", refuse)
    monkeypatch.setattr(sd, "stable_time_step", refuse)


# ----------------------------------------------------------------------------- steps
def test_a_1e_30_time_step_is_refused_before_the_mesh_is_built(tmp_path, no_build):
    out = _run(_block(tmp_path, ("time.dt", 1.0e-30)), tmp_path)
    line = _one_line(out, "4e+26 steps to t = 0.0004 s with dt = 1e-30 s")
    assert "use a larger [time] dt" in line and "not even with --force" in line


def test_a_1e_30_time_step_is_refused_even_with_force(tmp_path, no_build):
    _one_line(_run(_block(tmp_path, ("time.dt", 1.0e-30)), tmp_path, "--force"), "not even with --force")


def test_a_1e300_stiffness_is_refused_before_the_lanczos(tmp_path, no_lanczos):
    out = _run(_block(tmp_path, ("bond.stiffness", 1.0e300)), tmp_path)
    line = _one_line(out, "steps to t = 0.0004 s with dt of about")
    assert "check the bond stiffness (K = 1e+300 N/m^3" in line


def test_the_step_limit_comes_from_the_environment_and_force_goes_on(tmp_path, monkeypatch):
    monkeypatch.setenv("GDEM_MAX_STEPS", "1000")
    argv = _block(tmp_path)
    _one_line(_run(argv, tmp_path), "more than the limit of 1e+03 steps")
    out = _run(argv, tmp_path, "--force")
    assert out.code == 0, out.stderr
    assert "gdem: warning:" in out.stderr and "(going on: --force)" in out.stderr
    assert "valid." in out.stdout and "estimated on this machine" in out.stdout


def test_gdem_check_reports_the_estimate(tmp_path):
    out = _run(_block(tmp_path), tmp_path)
    assert out.code == 0 and not out.stderr.strip(), out.stderr
    assert "estimated on this machine:" in out.stdout and "ns per tet-step" in out.stdout and "memory about" in out.stdout


# ----------------------------------------------------------------------------- wall time and memory
def test_the_wall_time_limit(tmp_path, monkeypatch):
    monkeypatch.setenv("GDEM_MAX_WALL_HOURS", "1e-9")
    _one_line(_run(_block(tmp_path), tmp_path), "on this machine")


def test_the_memory_limit(tmp_path, monkeypatch):
    monkeypatch.setenv("GDEM_MAX_MEMORY_GB", "1e-6")  # 1 kB
    line = _one_line(_run(_block(tmp_path), tmp_path), "of memory")
    assert "more than the" in line and "available" in line


def test_a_bad_limit_in_the_environment_is_an_input_error(tmp_path, monkeypatch):
    monkeypatch.setenv("GDEM_MAX_STEPS", "many")
    _one_line(_run(_block(tmp_path), tmp_path), "GDEM_MAX_STEPS")


def test_memory_estimate_from_counts_is_close_to_the_systems_arrays(tmp_path):
    from gdem_fracture.api import Simulation

    sim = Simulation.from_toml(Path(_block(tmp_path)[1]))
    system = sim.build().system
    by_arrays = pl.estimate_cost(system, 1)["memory_bytes"]
    by_counts = pl.estimate_cost({"n_tets": system.n_tets, "kind": "particles"}, 1)["memory_bytes"]
    assert 0.4 < by_counts / by_arrays < 2.5
    peak = pl.estimate_cost(system, 1, lanczos=True)["peak_memory_bytes"]
    assert peak - by_arrays == pytest.approx((pl.LANCZOS_VECTORS * 3 * 8 - 128) * system.n_nodes)  # the basis, not u, v, f


# ----------------------------------------------------------------------------- the bond stiffness
def test_the_thesis_unit_trap_stiffness_is_refused_naming_the_trap(tmp_path):
    line = _one_line(_run(_block(tmp_path, ("bond.stiffness", 72800.0)), tmp_path), "it looks like the unit trap")
    assert "72800 is N/mm^3 = 7.28e13 N/m^3" in line and "E/mm" in line and "docs/units.md" in line


def test_the_unit_trap_with_force_runs_on_with_a_warning(tmp_path):
    out = _run(_block(tmp_path, ("bond.stiffness", 72800.0)), tmp_path, "--force")
    assert out.code == 0, out.stderr
    assert "unit trap" in out.stderr and "(going on: --force)" in out.stderr


def test_a_softening_above_one_percent_is_a_warning_naming_K_in_E_per_mm(tmp_path):
    out = _run(_block(tmp_path, ("bond.stiffness", 7.28e11)), tmp_path)  # 0.01 E/mm: 100 x E read per metre x 10
    assert out.code == 0, out.stderr
    warning = [ln for ln in out.stderr.splitlines() if ln.startswith("gdem: warning:")]
    assert len(warning) == 1, out.stderr
    assert "0.01 E/mm softens the body by" in warning[0] and "unit trap" in warning[0]


def test_the_default_scenario_stiffness_gives_no_warning(tmp_path):
    out = _run(_block(tmp_path), tmp_path)
    assert "warning" not in out.stderr


def test_the_S_formula_softening_matches_the_advisor(tmp_path):
    from gdem_fracture.advisor import bond_compliance
    from gdem_fracture.api import Simulation

    system = Simulation.from_toml(Path(_block(tmp_path, ("bond.stiffness", 7.28e12))[1])).build().system
    soft, kn, kt, axis = pl.bond_softening(system)
    C = bond_compliance(system.mesh.points, system.mesh.tets, kn, kt, "xyz".index(axis))
    assert soft == pytest.approx(1.0 / (1.0 + system.material.young_modulus * C), rel=1e-9)


# ----------------------------------------------------------------------------- mesh generator targets
def test_a_1e7_tet_rod_is_refused_before_meshing(tmp_path, no_build):
    argv = cat.prepare(cat.Case("big", "", "", edit=(("mesh.n_tets", 10_000_000),)), tmp_path)
    line = _one_line(_run(argv, tmp_path), "is asked for about 1e+07 tets")
    assert "GB of memory" in line and "--force" in line


def test_an_element_size_implying_1e7_tets_is_refused(tmp_path, no_build):
    argv = cat.prepare(cat.Case("big", "", "", edit=(("mesh.n_tets", cat.DELETE), ("mesh.element_size", 3.0e-4))),
                       tmp_path)
    _one_line(_run(argv, tmp_path), "estimated from [mesh] element_size")


@pytest.mark.parametrize("scenario, tets", [("dcb_mode1.toml", 5556), ("petersson_beam.toml", 2790),
                                            ("thesis_rod_longitudinal.toml", 1960)])
def test_the_tet_estimate_of_the_generators_is_within_2x(scenario, tets):
    from gdem_fracture.scenario import load_scenario

    n, _ = pl.mesh_target(load_scenario(ROOT / "scenarios" / scenario).mesh)
    assert 0.5 < n / tets < 2.0


def test_a_file_mesh_has_no_target():
    from gdem_fracture.scene import MeshSpec

    assert pl.mesh_target(MeshSpec(generator="file")) is None


# ----------------------------------------------------------------------------- the Python API
def test_simulation_check_refuses_and_force_goes_on(tmp_path, capsys):
    from gdem_fracture.api import Simulation

    sim = Simulation.from_toml(Path(_block(tmp_path, ("bond.stiffness", 72800.0))[1]))
    with pytest.raises(InputError, match="unit trap"):
        sim.check()
    info = sim.check(force=True)
    assert info["n_steps"] > 0
    assert "going on: --force" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the measured step cost
def test_the_step_cost_is_measured_once_and_cached_in_the_mesh_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("GDEM_CACHE_DIR", str(tmp_path / "cache"))
    pl.ns_per_tet_step.cache_clear()
    try:
        ns = pl.ns_per_tet_step()
        path = pl.calibration_path()
        assert path.parent == tmp_path / "cache" and path.is_file()
        doc = json.loads(path.read_text())
        assert doc["ns_per_tet_step"] == ns and 1.0 < ns < 1.0e4
        pl.ns_per_tet_step.cache_clear()
        monkeypatch.setattr(pl, "measure_ns_per_tet_step", lambda *a: pytest.fail("measured again"))
        assert pl.ns_per_tet_step() == ns  # read back
        path.write_text("{not json")  # corrupt: measured again, never an error
        monkeypatch.setattr(pl, "measure_ns_per_tet_step", lambda *a: 42.0)
        pl.ns_per_tet_step.cache_clear()
        assert pl.ns_per_tet_step() == 42.0 and json.loads(path.read_text())["ns_per_tet_step"] == 42.0
    finally:
        pl.ns_per_tet_step.cache_clear()


def test_the_calibration_run_is_short():
    import time

    pl.measure_ns_per_tet_step(steps=10)  # kernels loaded
    t0 = time.perf_counter()
    ns = pl.measure_ns_per_tet_step()
    assert math.isfinite(ns) and ns > 0
    assert time.perf_counter() - t0 < 3.0  # ~0.1 s on an idle machine (3 x 300 steps of 1536 tets)


def test_estimate_cost_scales_with_steps_size_and_path():
    a = pl.estimate_cost({"n_tets": 1000, "kind": "particles"}, 1000)
    b = pl.estimate_cost({"n_tets": 1000, "kind": "particles"}, 2000)
    assert b["seconds"] == pytest.approx(2 * a["seconds"])
    g = pl.estimate_cost({"n_tets": 1000, "kind": "particles", "path": "particles_general"}, 1000)
    assert g["seconds"] > a["seconds"]
    big = pl.estimate_cost({"n_tets": 1_000_000, "kind": "particles"}, 1000, threads=1)
    assert big["ns_per_tet_step"] == pytest.approx(a["ns_per_tet_step"] * pl.size_factor(1e6))


# ----------------------------------------------------------------------------- gdem advise against a run
def test_advise_predicts_the_wall_time_of_the_run_within_2x(tmp_path):
    from gdem_fracture.advisor import advise
    from gdem_fracture.api import Simulation

    # long enough (a few seconds) that the fixed costs of a run do not decide the ratio
    argv = _block(tmp_path, ("time.end", 1.0e-3), ("output.plots", False))
    scenario = Path(argv[1])
    a = advise(scenario, static=False, log=lambda *x: None)
    predicted = a.current.wall_seconds
    res = Simulation.from_toml(scenario).run(out=tmp_path / "run", progress=False)
    measured = res.summary["wall_time_s"]
    assert abs(a.current.steps - res.summary["n_steps"]) <= 0.05 * res.summary["n_steps"]  # advise: no output grid
    assert 0.5 < predicted / measured < 2.0, (predicted, measured)
