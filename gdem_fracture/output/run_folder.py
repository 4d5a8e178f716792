"""Claim an output folder for one run: a lock against concurrent runs, never mixed results.

``claim(out)`` creates the folder and takes its lock file ``.gdem.lock``; then:

* a folder holding another run's results (:data:`RESULT_NAMES` / :data:`RESULT_DIRS` /
  :data:`RESULT_PATTERNS`, the one list of what a run writes) is refused, with the fix
  "pass --overwrite to replace them, or --out NEWDIR";
* ``overwrite=True`` removes exactly those entries (``fields/`` completely) and nothing
  else a user put there;
* ``resume=True`` needs ``checkpoint.h5`` in an existing folder and keeps everything.

The lock is an ``fcntl.flock`` on the open lock file: it belongs to the open file, so it
disappears with the process however it ends (also ``kill -9``); a stale lock file left by
a killed run never blocks. The file holds the holder's pid, host and start time, for the
message a second run gets. It is removed when the folder is released (the ``with`` block
ends, also by an exception, or :meth:`RunFolder.release`).

On a platform without ``fcntl`` (Windows) the lock is not enforced.
"""
from __future__ import annotations

import datetime as _dt
import errno
import json
import os
import shutil
import socket
import time
from pathlib import Path

from gdem_fracture.errors import InputError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

LOCK_NAME = ".gdem.lock"
CHECKPOINT_NAME = "checkpoint.h5"       # = gdem_fracture.checkpoint.NAME
# The one list of what a run (gdem run, and the fracture report on its folder) writes. A
# file that matches none of these is the user's: it neither makes the folder "used" nor is
# it removed by --overwrite. Plots are listed by the names the engine gives them rather
# than as *.png, so a user's own picture in the folder is kept.
#: files a run writes at the top of its folder (and their temporary siblings)
RESULT_NAMES = ("results.h5", "results.h5.tmp", "summary.json", "fields.xdmf", "fields.xdmf.tmp",
                CHECKPOINT_NAME, CHECKPOINT_NAME + ".tmp", "fracture_report.json", "scenario.json")
#: folders a run writes (removed completely on overwrite)
RESULT_DIRS = ("fields", "checkpoint_ranks")  # checkpoint_ranks: a distributed run's checkpoint parts
#: plots a run writes (glob patterns at the top of the folder): output/report_plots.py
#: (energies, sections_*) and fracture_report.py
RESULT_PATTERNS = ("results.h5.*.tmp", "energies.png", "sections_*.png", "load_deflection.png", "load_cmod.png", "dcb_loglog.png",
                   "crack_length.png", "damage.png")

_OVERWRITE_FIX = "pass --overwrite to replace them, or --out NEWDIR"


def result_entries(folder) -> list[Path]:
    """The entries of ``folder`` a gdem run wrote (sorted); [] for a missing folder."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    found = set()
    for name in RESULT_NAMES + RESULT_DIRS:
        p = folder / name
        if p.exists() or p.is_symlink():
            found.add(p)
    for pattern in RESULT_PATTERNS:
        found.update(p for p in folder.glob(pattern) if p.is_file() or p.is_symlink())
    return sorted(found)


def _remove(path: Path) -> None:
    if path.is_symlink() or not path.is_dir():
        path.unlink()            # a symlink is removed, never what it points to
    else:
        shutil.rmtree(path)


def _holder_text(lock_path: Path) -> str:
    """"pid N on HOST since T" from a lock file (retried briefly: the holder may be writing it)."""
    info = {}
    for _ in range(20):
        try:
            info = json.loads(lock_path.read_text() or "{}")
        except (OSError, ValueError):
            info = {}
        if info:
            break
        time.sleep(0.01)
    pid = info.get("pid", "?")
    host = info.get("host", "?")
    since = info.get("since", "?")
    return f"pid {pid} on {host} since {since}"


class RunFolder:
    """A claimed output folder (use :func:`claim`). A context manager; releases the lock on exit.

    Attributes: ``path`` (the folder), ``lock_path``, ``resume``, ``overwrite``,
    ``removed`` (the result entries overwrite removed), ``locked`` (whether the lock is held).
    """

    def __init__(self, path: Path, fd: int | None, lock_path: Path, *, overwrite: bool, resume: bool):
        self.path = path
        self.lock_path = lock_path
        self.overwrite = overwrite
        self.resume = resume
        self.removed: list[Path] = []
        self._fd = fd

    @property
    def locked(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        """Remove the lock file and release the lock (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            try:
                # unlink while still holding the lock: a waiting claimer then notices the file
                # it locked is no longer the one at the path and retries on a fresh one
                if os.path.samestat(os.fstat(fd), os.stat(self.lock_path)):
                    os.unlink(self.lock_path)
            except OSError:
                pass
        finally:
            os.close(fd)   # closing the last descriptor releases the flock

    def __enter__(self) -> "RunFolder":
        return self

    def __exit__(self, *exc) -> bool:
        self.release()
        return False

    def __fspath__(self) -> str:
        return os.fspath(self.path)

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r}, locked={self.locked})"


def _lock(folder: Path) -> tuple[int | None, Path]:
    lock_path = folder / LOCK_NAME
    if fcntl is None:  # pragma: no cover - Windows
        return None, lock_path
    for _ in range(50):
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise InputError(f"another gdem run ({_holder_text(lock_path)}) is writing to {folder}",
                                 "wait for it, or choose another --out") from None
            raise
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock_path))
        except FileNotFoundError:
            same = False
        if not same:  # the holder removed it between our open and our lock: take a fresh one
            os.close(fd)
            continue
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "since": _dt.datetime.now().astimezone().isoformat(timespec="seconds")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        return fd, lock_path
    raise InputError(f"cannot take the lock {lock_path} (it keeps being replaced)",  # pragma: no cover
                     "wait for the other gdem runs on this folder to end, or choose another --out")


def claim(out, overwrite: bool = False, resume: bool = False) -> RunFolder:
    """Claim folder ``out`` for one run; returns a :class:`RunFolder` (a context manager).

    Creates the folder (not with ``resume``), takes its lock (a concurrent run into it is
    refused: :class:`InputError`), then refuses a folder holding another run's results
    unless ``overwrite`` (they are removed) or ``resume`` (a checkpoint is required and
    everything is kept). Errors are :class:`InputError` with a one-line message and fix;
    the lock is released again when the claim is refused.
    """
    folder = Path(out)
    if overwrite and resume:
        raise InputError("--overwrite and --resume exclude each other (overwrite would remove the checkpoint "
                         "the run resumes from)", "pass only one of them")
    if resume:
        if not folder.is_dir():
            raise InputError(f"cannot resume: the folder {folder} does not exist",
                             "give the --out folder of the run to continue")
    else:
        if folder.exists() and not folder.is_dir():
            raise InputError(f"the output folder {folder} is a file", "choose a folder with --out DIR")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the output folder {folder} ({exc.strerror or exc})",
                             "choose a writable folder with --out DIR") from None
    try:
        fd, lock_path = _lock(folder)
    except InputError:
        raise
    except OSError as exc:
        raise InputError(f"cannot write to the output folder {folder} ({exc.strerror or exc})",
                         "choose a writable folder with --out DIR") from None
    run_folder = RunFolder(folder, fd, lock_path, overwrite=overwrite, resume=resume)
    try:
        entries = result_entries(folder)
        if resume:
            if not (folder / CHECKPOINT_NAME).is_file():
                raise InputError(f"cannot resume: {folder} holds no checkpoint ({CHECKPOINT_NAME})",
                                 "resume a folder written with checkpoints on (output.checkpoint_interval > 0), "
                                 "or rerun it with --overwrite")
        elif entries and not overwrite:
            names = ", ".join(p.name + ("/" if p.is_dir() and not p.is_symlink() else "") for p in entries[:6])
            more = f" and {len(entries) - 6} more" if len(entries) > 6 else ""
            raise InputError(f"the output folder {folder} holds another run's results ({names}{more})",
                             _OVERWRITE_FIX)
        elif entries:
            for p in entries:
                try:
                    _remove(p)
                except FileNotFoundError:
                    pass
                except OSError as exc:
                    raise InputError(f"--overwrite cannot remove {p} ({exc.strerror or exc})",
                                     "remove it by hand, or choose another --out") from None
                run_folder.removed.append(p)
    except BaseException:
        run_folder.release()
        raise
    return run_folder


__all__ = ["LOCK_NAME", "RESULT_DIRS", "RESULT_NAMES", "RESULT_PATTERNS", "RunFolder", "claim", "result_entries"]
