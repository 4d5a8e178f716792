"""ResultsFile: records buffered in memory and written in chunks, the file on disk always whole,
units on every dataset, provenance at the root, and replay (resume) giving the same file."""
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from gdem_fracture.output import results_file as rf
from results_file_helpers import EXTRAS, expected, fake_scene, open_results, row


def _rows_on_disk(path):
    with h5py.File(path, "r") as f:
        return f["series/time"].shape[0]


def _datasets(f):
    found = []
    f.visititems(lambda name, obj: found.append(name) if isinstance(obj, h5py.Dataset) else None)
    return found


def test_append_keeps_rows_in_memory_until_a_chunk_or_flush(tmp_path):
    path = tmp_path / "results.h5"
    res = open_results(path, rows_per_write=10_000, seconds_per_write=1e9)
    assert path.exists() and _rows_on_disk(path) == 0  # the file exists from the start, readable
    for i in range(5):
        res.append(*row(i))
    assert res.n_out == 5 and _rows_on_disk(path) == 0
    res.flush()
    assert _rows_on_disk(path) == 5
    for i in range(5, 8):
        res.append(*row(i))
    res.close("finished")
    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == "finished"
        for name in ("series/time", "series/kinetic", "series/balance_residual", "series/momentum",
                     "series/impulse", "series/reactions", "series/gauges", "sections/velocity",
                     "sections/displacement"):
            np.testing.assert_array_equal(f[name][...], expected(name, np.arange(8)), err_msg=name)
    res.close("finished")  # a second close is harmless
    assert not list(tmp_path.glob("*.tmp"))


def test_a_chunk_of_rows_or_the_wall_clock_triggers_a_write(tmp_path):
    res = open_results(tmp_path / "a.h5", rows_per_write=4, seconds_per_write=1e9)
    res.OVERHEAD_FACTOR = 0.0
    for i in range(9):
        res.append(*row(i))
    assert _rows_on_disk(tmp_path / "a.h5") == 8
    res.close("finished")
    res = open_results(tmp_path / "b.h5", rows_per_write=10_000, seconds_per_write=0.05)
    res.OVERHEAD_FACTOR = 0.0
    res.append(*row(0))
    time.sleep(0.06)
    res.append(*row(1))
    assert _rows_on_disk(tmp_path / "b.h5") == 2
    res.close("finished")


def test_automatic_writes_wait_for_20_times_their_own_cost(tmp_path):
    res = open_results(tmp_path / "r.h5", rows_per_write=1, seconds_per_write=0.0)
    res._write_cost = 3600.0  # pretend a write took an hour: none for 20 hours, except when asked
    for i in range(50):
        res.append(*row(i))
    assert _rows_on_disk(tmp_path / "r.h5") == 0
    res.flush()
    assert _rows_on_disk(tmp_path / "r.h5") == 50
    res.close("finished")


def test_attributes_set_through_f_reach_the_file(tmp_path):
    res = open_results(tmp_path / "r.h5")
    res.f["series/gauges"].attrs["names"] = ["cmod", "other"]
    res.f["series/reactions"].attrs["names"] = ["top", "bottom"]
    res.append(*row(0))
    res.close("interrupted")
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert list(f["series/gauges"].attrs["names"]) == ["cmod", "other"]
        assert f.attrs["status"] == "interrupted"


def test_replay_of_checkpoint_buffers_gives_the_same_file_bit_for_bit(tmp_path):
    a = open_results(tmp_path / "a.h5", rows_per_write=3)
    for i in range(20):
        a.append(*row(i))
    # as a checkpoint stores and reads them back
    stored = {name: np.asarray(values) for name, values in a.buffers.items()}
    a.close("finished")
    b = open_results(tmp_path / "b.h5")
    b.replay({k: v[:12] for k, v in stored.items()})
    assert b.n_out == 12 and _rows_on_disk(tmp_path / "b.h5") == 12  # replay writes the file at once
    for i in range(12, 20):
        b.append(*row(i))
    for name in b.buffers:
        np.testing.assert_array_equal(b.series(name), stored[name], err_msg=name)
    b.close("finished")
    with h5py.File(tmp_path / "a.h5", "r") as fa, h5py.File(tmp_path / "b.h5", "r") as fb:
        names = [n for n in _datasets(fa) if n.startswith(("series/", "sections/"))]
        assert names and names == [n for n in _datasets(fb) if n.startswith(("series/", "sections/"))]
        for name in names:
            assert fa[name][...].tobytes() == fb[name][...].tobytes(), name


def test_no_velocity_loads_and_no_sections_record_nothing_for_them(tmp_path):
    scenario, system = fake_scene()
    res = rf.ResultsFile(tmp_path / "r.h5", scenario, system, [], 2, "test",
                         extras={"reactions": (0, 3), "gauges": (0,)})
    t, led, _, _, _ = row(1)
    res.append(t, led, np.zeros((0, 3)), np.zeros((0, 3)), {"reactions": np.zeros((0, 3)), "gauges": np.zeros(0)})
    assert res.series("section_velocity").shape == (1, 0, 3)
    res.close("finished")
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert "reactions" not in f["series"] and "gauges" not in f["series"] and "velocity" not in f["sections"]
        assert f["series/time"].shape == (1,)


def test_every_dataset_has_units_and_the_log_and_reference_are_rewritable(tmp_path):
    res = open_results(tmp_path / "r.h5")
    for i in range(3):
        res.append(*row(i))
    fields = ("time", "bond", "x", "y", "z", "tet_a", "tet_b", "normal_opening", "shear_opening", "mode_mixity",
              "dissipated", "released")
    res.write_deletions([(1e-6, 5, 0.1, 0.2, 0.3, 1, 2, 1e-5, 0.0, 0.0, 1e-3, 0.0)], fields)
    res.flush()
    res.write_deletions([(1e-6, 5, 0.1, 0.2, 0.3, 1, 2, 1e-5, 0.0, 0.0, 1e-3, 0.0),
                         (2e-6, 7, 0.1, 0.2, 0.3, 3, 4, 2e-5, 1e-6, 0.1, 2e-3, 1e-4)], fields)
    res.write_reference("velocity", np.zeros((3, 3)))
    res.write_reference("velocity", np.ones((3, 3)))
    res.close("finished")
    with h5py.File(tmp_path / "r.h5", "r") as f:
        missing = [n for n in _datasets(f) if "units" not in f[n].attrs]
        assert not missing
        assert f["series/time"].attrs["units"] == "s" and f["series/kinetic"].attrs["units"] == "J"
        assert f["series/momentum"].attrs["units"] == "N s" and f["series/reactions"].attrs["units"] == "N"
        assert f["sections/velocity"].attrs["units"] == "m/s" and f["reference/velocity"].attrs["units"] == "m/s"
        assert f["deletions/bond"][...].tolist() == [5, 7] and f["deletions/bond"].dtype == np.int64
        assert f["deletions/dissipated"].attrs["units"] == "J"
        np.testing.assert_array_equal(f["reference/velocity"][...], np.ones((3, 3)))


def test_provenance_at_the_root(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["gdem", "run", "s.toml", "--set", "time.end=1e-5", "--set=bond.K=2"])
    res = open_results(tmp_path / "a.h5")
    res.close("finished")
    monkeypatch.setattr(sys, "argv", ["/x/gdem_fracture/__main__.py", "run", "s.toml"])
    assert rf.run_provenance()["command_line"].endswith(" -m gdem_fracture run s.toml")
    res = open_results(tmp_path / "b.h5", provenance={"command_line": ["my script.py", "-x"], "overrides": [],
                                                     "api": {"entry": "Simulation.run"}})
    res.close("finished")
    with h5py.File(tmp_path / "a.h5", "r") as a, h5py.File(tmp_path / "b.h5", "r") as b:
        assert a.attrs["command_line"] == "gdem run s.toml --set time.end=1e-5 --set=bond.K=2"
        assert json.loads(a.attrs["overrides"]) == ["time.end=1e-5", "bond.K=2"]
        assert b.attrs["command_line"] == "'my script.py' -x" and json.loads(b.attrs["overrides"]) == []
        assert json.loads(b.attrs["api"]) == {"entry": "Simulation.run"}
        versions = json.loads(a.attrs["versions"])
        assert set(versions) >= {"python", "numpy", "numba", "h5py", "gmsh", "meshio", "hdf5"}
        assert versions["numpy"] == np.__version__ and versions["h5py"] == h5py.__version__
        assert a.attrs["host"] and a.attrs["platform"] and a.attrs["gdem_version"] == "test"
        package = Path(rf.__file__).resolve().parent
        try:
            head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=package, capture_output=True, text=True,
                                  timeout=5).stdout.strip()
            tracked = subprocess.run(["git", "ls-files", "--error-unmatch", "results_file.py"], cwd=package,
                                     capture_output=True, timeout=5).returncode == 0
        except OSError:
            head, tracked = "", False
        if head and tracked:
            assert a.attrs["git_commit"] == head and a.attrs["git_dirty"] in (0, 1)
        else:
            assert "git_commit" not in a.attrs


def test_provenance_keys_cannot_replace_the_files_own_attributes(tmp_path):
    with pytest.raises(ValueError, match="status"):
        rf.run_provenance({"status": "finished"})


def test_git_state_never_fails_and_is_absent_outside_a_checkout(tmp_path, monkeypatch):
    copy = tmp_path / "pkg"
    copy.mkdir()
    shutil.copy(rf.__file__, copy / "results_file.py")
    monkeypatch.setattr(rf, "__file__", str(copy / "results_file.py"))
    rf._git_state.cache_clear()
    try:
        assert rf._git_state() is None
        monkeypatch.setenv("PATH", str(tmp_path))  # no git at all
        rf._git_state.cache_clear()
        assert rf._git_state() is None
    finally:
        rf._git_state.cache_clear()


def test_a_killed_writers_stale_tmp_is_removed_a_live_ones_kept(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f"results.h5.{dead.pid}.tmp").write_bytes(b"half a file")
    (tmp_path / f"results.h5.{os.getppid()}.tmp").write_bytes(b"a live writer's")
    res = open_results(tmp_path / "results.h5")
    res.close("finished")
    assert sorted(p.name for p in tmp_path.glob("*.tmp")) == [f"results.h5.{os.getppid()}.tmp"]


def test_append_costs_microseconds(tmp_path):
    res = open_results(tmp_path / "r.h5", rows_per_write=10_000, seconds_per_write=1e9)
    rows = [row(i) for i in range(2000)]
    t0 = time.perf_counter()
    for r in rows:
        res.append(*r)
    per_record = (time.perf_counter() - t0) / len(rows)
    res.close("finished")
    assert per_record < 200e-6, f"{per_record * 1e6:.0f} us per record"  # ~3 us here; the old path ~3000 us
    assert _rows_on_disk(tmp_path / "r.h5") == 2000
    assert set(EXTRAS) <= set(res.buffers)


def test_overrides_given_from_python_are_in_the_results_file(tmp_path):
    """Simulation.from_toml(path, overrides) records its overrides, not the process's argv."""
    import gdem_fracture as gf

    rod = Path(__file__).resolve().parents[1] / "scenarios" / "thesis_rod_longitudinal.toml"
    sim = gf.Simulation.from_toml(rod, {"time.end": 2e-6, "time.output_interval": 1e-6, "output.plots": False})
    sim.run(out=tmp_path / "run", progress=False)
    with h5py.File(tmp_path / "run" / "results.h5", "r") as f:
        given = json.loads(f.attrs["overrides"])
    assert [o.split("=")[0] for o in given] == ["time.end", "time.output_interval", "output.plots"]
    assert float(given[0].split("=")[1]) == 2e-6
