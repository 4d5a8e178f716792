"""gdem run under SIGINT / SIGTERM (issue 17): in meshing and in stepping, the run ends cleanly
(exit 130 / 143), results.h5 opens, summary.json has the status, and --resume then finishes
bitwise equal to an uninterrupted run. Also: used and locked output folders, extending a run."""
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ROD = ROOT / "scenarios" / "thesis_rod_longitudinal.toml"
SHORT = ["--set", "time.end=3e-4", "--set", "output.field_interval=2e-5", "--set", "output.plots=false",
         "--set", "output.checkpoint_interval=0.5"]
KEYS = ("series/time", "series/kinetic", "series/balance_residual", "sections/velocity", "sections/displacement")


def gdem(*args, env=None, **kw):
    return [sys.executable, "-m", "gdem_fracture.cli", *map(str, args)]


def _env(tmp_path, cache=True):
    env = dict(os.environ, MPLBACKEND="Agg")
    env["GDEM_CACHE_DIR"] = str(tmp_path / "cache") if cache else "off"
    return env


def _series(folder):
    with h5py.File(Path(folder) / "results.h5", "r") as f:
        return {k: f[k][()] for k in KEYS}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("full")
    subprocess.run(gdem("run", ROD, *SHORT, "--out", tmp / "run", "--no-progress"), check=True, env=_env(tmp),
                   capture_output=True)
    return _series(tmp / "run")


def _interrupt(tmp_path, sig, wait_for: str, delay: float, cache: bool):
    out = tmp_path / "run"
    p = subprocess.Popen(gdem("run", ROD, *SHORT, "--out", out, "--no-progress"), env=_env(tmp_path, cache),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in p.stdout:
        lines.append(line)
        if wait_for in line:
            break
    time.sleep(delay)
    p.send_signal(sig)
    rest, err = p.communicate(timeout=120)
    return p.returncode, "".join(lines) + rest, err, out


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("phase", ["meshing", "stepping"])
def test_a_signal_ends_the_run_cleanly_and_resume_finishes_it_bitwise(tmp_path, uninterrupted, sig, code, phase):
    rng = random.Random(f"{sig}-{phase}")
    if phase == "meshing":  # no mesh cache: gmsh meshes for about a second after this line
        rc, stdout, err, out = _interrupt(tmp_path, sig, "building the mesh", rng.uniform(0.0, 0.3), cache=False)
    else:
        rc, stdout, err, out = _interrupt(tmp_path, sig, "dt = ", rng.uniform(0.05, 0.5), cache=True)
    assert rc == code, (stdout, err)
    assert "Traceback" not in err and err.strip().count("\n") == 0 and "--resume" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    if (out / "results.h5").exists():
        with h5py.File(out / "results.h5", "r") as f:
            assert f.attrs["status"] == "interrupted" and f["series/time"].shape[0] >= 1
    else:
        assert phase == "meshing" and summary["phase"] == "setup"
    done = subprocess.run(gdem("run", "--resume", out, "--no-progress"), env=_env(tmp_path), capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    again = _series(out)
    for key in KEYS:
        np.testing.assert_array_equal(again[key], uninterrupted[key], err_msg=key)
    assert json.loads((out / "summary.json").read_text())["status"] == "finished"


def test_a_used_folder_is_refused_then_overwritten_completely(tmp_path):
    out = tmp_path / "run"
    args = gdem("run", ROD, "--set", "time.end=3e-5", "--set", "output.field_interval=1e-5", "--set",
                "output.plots=false", "--out", out, "--no-progress")
    subprocess.run(args, check=True, env=_env(tmp_path), capture_output=True)
    assert len(list((out / "fields").glob("*.h5"))) == 3
    (out / "my_notes.txt").write_text("mine")
    second = subprocess.run(args, env=_env(tmp_path), capture_output=True, text=True)
    assert second.returncode == 2 and "--overwrite" in second.stderr and "Traceback" not in second.stderr
    fewer = [a if a != "output.field_interval=1e-5" else "output.field_interval=0.0" for a in args]
    subprocess.run(fewer + ["--overwrite"], check=True, env=_env(tmp_path), capture_output=True)
    assert not (out / "fields").exists() and not (out / "fields.xdmf").exists()  # no snapshot of the old run
    assert (out / "my_notes.txt").read_text() == "mine"


def test_a_second_run_into_a_folder_in_use_gets_one_line(tmp_path):
    out = tmp_path / "run"
    first = subprocess.Popen(gdem("run", ROD, "--set", "output.plots=false", "--out", out, "--no-progress"),
                             env=_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for line in first.stdout:
        if "dt = " in line:
            break
    second = subprocess.run(gdem("run", ROD, "--out", out, "--overwrite", "--no-progress"), env=_env(tmp_path),
                            capture_output=True, text=True)
    first.send_signal(signal.SIGTERM)
    first.communicate(timeout=120)
    assert second.returncode == 2 and "another gdem run" in second.stderr and "Traceback" not in second.stderr


def test_resume_extends_a_finished_run_bitwise_and_refuses_an_edited_material(tmp_path, uninterrupted):
    out = tmp_path / "run"
    short = [a if a != "time.end=3e-4" else "time.end=6e-5" for a in SHORT]
    subprocess.run(gdem("run", ROD, *short, "--out", out, "--no-progress"), check=True, env=_env(tmp_path),
                   capture_output=True)
    same = subprocess.run(gdem("run", "--resume", out), env=_env(tmp_path), capture_output=True, text=True)
    assert same.returncode == 2 and "nothing to resume" in same.stderr
    edited = subprocess.run(gdem("run", "--resume", out, "--set", "time.end=3e-4", "--set",
                                 "material.young_modulus=70e9"), env=_env(tmp_path), capture_output=True, text=True)
    assert edited.returncode == 2 and "material.young_modulus" in edited.stderr
    longer = subprocess.run(gdem("run", "--resume", out, "--set", "time.end=3e-4", "--no-progress"),
                            env=_env(tmp_path), capture_output=True, text=True)
    assert longer.returncode == 0, longer.stderr
    again = _series(out)
    for key in KEYS:
        np.testing.assert_array_equal(again[key], uninterrupted[key], err_msg=key)


def test_resume_refuses_a_mesh_file_changed_on_disk(tmp_path):
    import meshio

    from gdem_fracture.mesh.box import structured_box

    def write(n):
        box = structured_box((2, 2, n), (0.02, 0.02, 0.01 * n))
        meshio.write(tmp_path / "bar.msh", meshio.Mesh(box.points, [("tetra", box.tets)]), file_format="gmsh22")

    write(10)
    text = ROD.read_text().replace('generator = "rod"', 'generator = "file"\nfile = "bar.msh"')
    for key in ("length", "diameter", "n_tets", "optimize"):
        text = "\n".join(line for line in text.splitlines() if not line.startswith(f"{key} ="))
    scenario = tmp_path / "bar.toml"
    scenario.write_text(text.replace("sections = [0.5, 0.25, 0.0, -0.25, -0.5]", "sections = []")
                        .replace("min = [-0.01, -0.01, 0.5], max = [0.01, 0.01, 0.51]",
                                 "min = [-1.0, -1.0, 0.0999], max = [1.0, 1.0, 0.1001]")
                        .replace('kind = "semi_infinite_rod"', 'kind = "none"'))
    out = tmp_path / "run"
    first = subprocess.run(gdem("run", scenario, "--set", "time.end=2e-5", "--set", "output.plots=false", "--out",
                                out, "--no-progress"), env=_env(tmp_path), capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    # the mesh file is edited after the run: 12 cells over the same length, the loaded end unmoved
    box = structured_box((2, 2, 12), (0.02, 0.02, 0.1))
    meshio.write(tmp_path / "bar.msh", meshio.Mesh(box.points, [("tetra", box.tets)]), file_format="gmsh22")
    again = subprocess.run(gdem("run", "--resume", out, "--set", "time.end=4e-5"), env=_env(tmp_path),
                           capture_output=True, text=True)
    assert again.returncode == 2 and "another mesh" in again.stderr, again.stderr
