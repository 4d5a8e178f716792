"""Field snapshots on disk: one file per snapshot, or one per rank and snapshot, read as one.

A one-process run writes ``fields/NNNNN.h5`` (``displacement`` and ``velocity``, (n, 3), at
every output point: the system's nodes, or an adaptive run's tet corners). A run on N MPI ranks
writes, without gathering anything:

* ``fields/pieces/rank_RRRR.h5`` once: the rank's piece of the output mesh, the tets it owns
  (``entries``: the global output points they use, ascending; ``cells``: the tets in those
  points' local numbers; ``reference``: their coordinates; attribute ``n_entries``: the global
  count);
* ``fields/NNNNN/rank_RRRR.h5`` per snapshot: ``displacement`` and ``velocity`` at its entries.

``fields.xdmf`` then holds, per time, a spatial collection of the ranks' pieces (ParaView shows
them as one body; a point shared by two pieces has the same values in both). :func:`read_snapshot`
puts the pieces back at their global points, so ``Results.fields`` returns the arrays of a
one-process run whichever way the run was written.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import h5py
import numpy as np

_SERIAL = re.compile(r"^\d{5}\.h5$")
_PER_RANK = re.compile(r"^\d{5}$")


def snapshot_names(run_dir) -> list[str]:
    """The run's snapshots in order, relative to its folder (``fields/NNNNN.h5`` or, written by
    ranks, ``fields/NNNNN``)."""
    folder = Path(run_dir) / "fields"
    if not folder.is_dir():
        return []
    names = [p.name for p in folder.iterdir() if (_SERIAL.match(p.name) and p.is_file())
             or (_PER_RANK.match(p.name) and p.is_dir())]
    return [f"fields/{n}" for n in sorted(names)]


def read_snapshot(run_dir, name: str, arrays=("displacement", "velocity")) -> tuple[float, dict]:
    """(time, {array: (n, 3)}) of snapshot ``name`` (one of :func:`snapshot_names`)."""
    path = Path(run_dir) / name
    if path.is_file():
        with h5py.File(path, "r", locking=False) as f:
            return float(f.attrs["time"]), {a: f[a][()] for a in arrays}
    pieces = Path(run_dir) / "fields" / "pieces"
    ranks = sorted(path.glob("rank_*.h5"))
    if not ranks:
        raise FileNotFoundError(f"{path}: no rank files in this snapshot")
    out, t = None, 0.0
    for rank_file in ranks:
        with h5py.File(pieces / rank_file.name, "r", locking=False) as p:
            entries = p["entries"][()]
            n = int(p.attrs["n_entries"])
        with h5py.File(rank_file, "r", locking=False) as f:
            t = float(f.attrs["time"])
            if out is None:
                out = {a: np.zeros((n, 3)) for a in arrays}
            for a in arrays:
                out[a][entries] = f[a][()]
    return t, out


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        write(f)
    os.replace(tmp, path)


def write_piece(out, rank: int, entries: np.ndarray, cells: np.ndarray, reference: np.ndarray,
                n_entries: int) -> str:
    """Write rank ``rank``'s piece of the output mesh; returns its path relative to ``out``."""
    folder = Path(out) / "fields" / "pieces"
    folder.mkdir(parents=True, exist_ok=True)

    def write(f):
        f.attrs["n_entries"] = int(n_entries)
        f["entries"] = np.asarray(entries, dtype=np.int64)
        f["cells"] = np.asarray(cells, dtype=np.int64)
        f["reference"] = np.asarray(reference, dtype=np.float64)
        f["reference"].attrs["units"] = "m"

    _atomic(folder / f"rank_{rank:04d}.h5", write)
    return f"fields/pieces/rank_{rank:04d}.h5"


def write_rank_snapshot(out, index: int, rank: int, t: float, u: np.ndarray, v: np.ndarray) -> str:
    """Write rank ``rank``'s part of snapshot ``index`` (u, v: (m, 3) at its piece's entries);
    returns the snapshot's name (the folder, relative to ``out``)."""
    name = f"fields/{index:05d}"
    folder = Path(out) / name
    folder.mkdir(parents=True, exist_ok=True)

    def write(f):
        f.attrs["time"] = t
        f["displacement"] = u
        f["displacement"].attrs["units"] = "m"
        f["velocity"] = v
        f["velocity"].attrs["units"] = "m/s"

    _atomic(folder / f"rank_{rank:04d}.h5", write)
    return name
