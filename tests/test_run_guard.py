"""Output folders: one run per folder, never mixed results (gdem_fracture.output.run_folder)."""
from __future__ import annotations

import json
import os
import selectors
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from gdem_fracture.errors import InputError
from gdem_fracture.output.run_folder import LOCK_NAME, RESULT_DIRS, RESULT_NAMES, claim, result_entries

ROOT = Path(__file__).resolve().parents[1]


def _used_folder(folder: Path) -> dict[str, Path]:
    """A folder as a finished run leaves it, plus the user's own files."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.h5").write_bytes(b"old results")
    (folder / "summary.json").write_text("{}")
    (folder / "fields.xdmf").write_text("<Xdmf/>")
    (folder / "checkpoint.h5").write_bytes(b"old checkpoint")
    (folder / "energies.png").write_bytes(b"png")
    (folder / "sections_velocity.png").write_bytes(b"png")
    (folder / "fields").mkdir()
    for i in range(3):
        (folder / "fields" / f"{i:05d}.h5").write_bytes(b"snapshot")
    (folder / "fields" / "sub").mkdir()
    (folder / "fields" / "sub" / "x").write_text("x")
    user = {"notes": folder / "notes.txt", "photo": folder / "my_photo.png", "dir": folder / "inputs",
            "toml": folder / "dcb_bilinear.toml"}
    user["notes"].write_text("my notes")
    user["photo"].write_bytes(b"my png")
    user["dir"].mkdir()
    (user["dir"] / "mesh.msh").write_text("mesh")
    user["toml"].write_text("[scenario]")
    return user


def test_claim_creates_the_folder_and_holds_the_lock(tmp_path):
    out = tmp_path / "a" / "b"
    with claim(out) as folder:
        assert out.is_dir() and folder.path == out and folder.locked
        info = json.loads((out / LOCK_NAME).read_text())
        assert info["pid"] == os.getpid() and info["host"] == socket.gethostname() and info["since"]
        # a second claim (here: the same process, another open file) is refused
        with pytest.raises(InputError) as err:
            claim(out)
        assert str(err.value) == (f"another gdem run (pid {os.getpid()} on {socket.gethostname()} since "
                                  f"{info['since']}) is writing to {out}. Fix: wait for it, or choose another --out.")
    assert not folder.locked and not (out / LOCK_NAME).exists()
    with claim(out):                 # free again
        pass
    assert list(out.iterdir()) == []  # nothing left behind


def test_claim_refuses_a_folder_with_another_runs_results(tmp_path):
    out = tmp_path / "run"
    _used_folder(out)
    with pytest.raises(InputError) as err:
        claim(out)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"the output folder {out} holds another run's results (")
    assert msg.endswith("Fix: pass --overwrite to replace them, or --out NEWDIR.")
    assert (out / "results.h5").read_bytes() == b"old results"      # nothing touched
    assert not (out / LOCK_NAME).exists()                           # lock released on refusal
    for name in ("results.h5", "summary.json", "fields.xdmf", "checkpoint.h5", "energies.png", "fields"):
        sub = tmp_path / f"only_{name}"
        sub.mkdir()
        (sub / name).mkdir() if name == "fields" else (sub / name).write_text("x")
        with pytest.raises(InputError):
            claim(sub)


def test_overwrite_removes_every_result_and_nothing_else(tmp_path):
    out = tmp_path / "run"
    user = _used_folder(out)
    with claim(out, overwrite=True) as folder:
        left = sorted(p.name for p in out.iterdir())
        assert left == sorted([LOCK_NAME, "notes.txt", "my_photo.png", "inputs", "dcb_bilinear.toml"])
        assert {p.name for p in folder.removed} == {"results.h5", "summary.json", "fields.xdmf", "checkpoint.h5",
                                                   "energies.png", "sections_velocity.png", "fields"}
    assert user["notes"].read_text() == "my notes" and user["photo"].read_bytes() == b"my png"
    assert (user["dir"] / "mesh.msh").read_text() == "mesh" and user["toml"].exists()
    assert result_entries(out) == []


def test_overwrite_removes_a_symlinked_fields_folder_not_its_target(tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "keep.h5").write_text("x")
    out = tmp_path / "run"
    out.mkdir()
    (out / "fields").symlink_to(target, target_is_directory=True)
    with claim(out, overwrite=True):
        assert not (out / "fields").exists() and not (out / "fields").is_symlink()
    assert (target / "keep.h5").exists()


def test_resume_needs_a_checkpoint_and_keeps_everything(tmp_path):
    out = tmp_path / "run"
    _used_folder(out)
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    with claim(out, resume=True) as folder:
        assert folder.resume and folder.removed == []
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == before
    (out / "checkpoint.h5").unlink()
    with pytest.raises(InputError, match=r"cannot resume: .* holds no checkpoint \(checkpoint.h5\)"):
        claim(out, resume=True)
    with pytest.raises(InputError, match="does not exist"):
        claim(tmp_path / "missing", resume=True)
    assert not (tmp_path / "missing").exists()
    with pytest.raises(InputError, match="exclude each other"):
        claim(out, overwrite=True, resume=True)


def test_the_lock_is_released_when_the_run_raises(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(ValueError):
        with claim(out):
            raise ValueError("run failed")
    with claim(out) as folder:
        assert folder.locked


def test_a_file_as_output_folder_is_refused(tmp_path):
    f = tmp_path / "results"
    f.write_text("x")
    with pytest.raises(InputError, match="is a file"):
        claim(f)


def test_the_result_list_is_one_place():
    from gdem_fracture.checkpoint import RANKS_FOLDER

    assert "results.h5" in RESULT_NAMES and "checkpoint.h5" in RESULT_NAMES
    assert RESULT_DIRS == ("fields", RANKS_FOLDER)  # a distributed run's checkpoint parts go with --overwrite too


HOLDER = textwrap.dedent(r'''
    import sys, time
    from gdem_fracture.errors import InputError
    from gdem_fracture.output.run_folder import claim
    out, mode = sys.argv[1], sys.argv[2]
    if mode == "hold":
        folder = claim(out)
        print("ready", flush=True)
        time.sleep(120)
    else:
        try:
            claim(out)
        except InputError as exc:
            print("refused:" + exc.one_line(), flush=True)
            sys.exit(exc.exit_code)
        print("claimed", flush=True)
''')


def _spawn(tmp_path: Path, out: Path, mode: str) -> subprocess.Popen:
    script = tmp_path / "holder.py"
    script.write_text(HOLDER)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, str(script), str(out), mode], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=str(ROOT))


def _wait_line(proc: subprocess.Popen, timeout: float = 60.0) -> str:
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    if not sel.select(timeout=timeout):
        proc.kill()
        pytest.fail("the child printed nothing")
    return proc.stdout.readline().strip()


def test_a_concurrent_run_from_another_process_gets_the_one_line_message(tmp_path):
    out = tmp_path / "run"
    with claim(out):
        since = json.loads((out / LOCK_NAME).read_text())["since"]
        proc = _spawn(tmp_path, out, "try")
        line = _wait_line(proc)
        assert proc.wait(timeout=60) == 2
        proc.stdout.close(); proc.stderr.close()
    assert line == (f"refused:another gdem run (pid {os.getpid()} on {socket.gethostname()} since {since}) "
                    f"is writing to {out}. Fix: wait for it, or choose another --out.")


def test_a_killed_lock_holder_frees_the_folder(tmp_path):
    out = tmp_path / "run"
    holder = _spawn(tmp_path, out, "hold")
    try:
        assert _wait_line(holder) == "ready"
        with pytest.raises(InputError, match=rf"another gdem run \(pid {holder.pid} on "):
            claim(out)
        holder.send_signal(signal.SIGKILL)     # no cleanup: the lock file stays behind
        assert holder.wait(timeout=60) == -signal.SIGKILL
    finally:
        if holder.poll() is None:
            holder.kill()
            holder.wait()
        holder.stdout.close(); holder.stderr.close()
    assert (out / LOCK_NAME).exists()
    with claim(out) as folder:                 # the kernel released the flock with the process
        assert folder.locked
        assert json.loads((out / LOCK_NAME).read_text())["pid"] == os.getpid()
