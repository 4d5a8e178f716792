"""Cost of recording one output row in results.h5: the old per-row write against the buffered one.

    python benchmarks/bench_results_file.py [--records 1000] [--tets 4600] [--repeats 3]

Both record the same rows of a realistic shape (time, 9 energies, momentum, impulse, 5 sections x
(velocity, displacement) x 3, 2 reactions x 3, 2 gauges) on a box mesh of about ``--tets`` tets,
in one process, side by side:

* old: a copy of the write path before the change (``OldResultsFile`` below): every record
  resizes each of the 16 datasets of an open results.h5 by one row and writes the row;
* new: ``gdem_fracture.output.results_file.ResultsFile``: the record is kept in memory, the
  rows go to the file in chunks (256 rows or 10 s), each time as a whole new file that
  atomically replaces results.h5.

Prints per-record microseconds of ``append`` (mean and median) and the total per record
including the final ``close``, best of ``--repeats``, and checks both files hold the same series.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gdem_fracture.mesh.box import structured_box  # noqa: E402
from gdem_fracture.output.results_file import ENERGY_NAMES, SECTIONS, SERIES, ResultsFile  # noqa: E402


class OldResultsFile:
    """The write path of ResultsFile before buffering (gdem_fracture/output/results_file.py at
    commit 56c87b1): one HDF5 row write per dataset per record, kept as the baseline."""

    def __init__(self, path, scenario, system, section_positions, section_axis, version, extras=None):
        self.path = Path(path)
        self.f = h5py.File(self.path, "w")
        f = self.f
        f.attrs["format_version"] = 1
        f.attrs["gdem_version"] = version
        f.attrs["scenario_name"] = scenario.name
        f.attrs["seed"] = json.dumps({name: fld.seed for name, fld in scenario.bond.fields.items()})
        f.attrs["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        f.attrs["status"] = "running"
        ds = f.create_dataset("scenario", data=json.dumps(scenario.document, default=str))
        ds.attrs["source"] = str(scenario.source or "")
        f["mesh/points"] = system.mesh.points
        f["mesh/tets"] = system.mesh.tets
        f["system/reference"] = system.reference.T
        f["system/cells"] = system.cells
        f["system"].attrs["kind"] = system.kind
        n_sec = len(section_positions)
        f["sections/positions"] = np.asarray(section_positions, dtype=float)
        f["sections"].attrs["axis"] = "xyz"[section_axis]
        tails = {"time": (), "momentum": (3,), "impulse": (3,)}
        tails.update({name: () for name in ENERGY_NAMES})
        self.extras = dict(extras or {})
        tails.update(self.extras)
        for name, tail in tails.items():
            if 0 in tail:
                continue
            f.create_dataset(f"series/{name}", shape=(0,) + tail, maxshape=(None,) + tail, chunks=(256,) + tail,
                             dtype="f8")
        for name in SECTIONS if n_sec else ():
            f.create_dataset(f"sections/{name}", shape=(0, n_sec, 3), maxshape=(None, n_sec, 3),
                             chunks=(256, n_sec, 3), dtype="f8")
        self.buffers = {name: [] for name in SERIES + tuple(self.extras) + tuple(f"section_{s}" for s in SECTIONS)}
        self.n_out = 0
        self._last_flush = time.monotonic()

    def append(self, t, ledger, sec_v, sec_u, extras=None):
        values = {"time": t, "kinetic": ledger.kinetic, "tet_strain": ledger.tet_strain, "bond": ledger.bond,
                  "dissipated": ledger.dissipated, "released": ledger.released, "contact": ledger.contact,
                  "damping": ledger.damping, "external_work": ledger.external_work,
                  "balance_residual": ledger.residual, "momentum": np.array(ledger.momentum),
                  "impulse": np.array(ledger.impulse), "section_velocity": np.asarray(sec_v),
                  "section_displacement": np.asarray(sec_u)}
        for name in self.extras:
            values[name] = np.asarray(extras[name])
        self._write_row(values)

    def _write_row(self, values):
        f, k = self.f, self.n_out
        for name, val in values.items():
            self.buffers[name].append(val)
            key = f"sections/{name[8:]}" if name.startswith("section_") else f"series/{name}"
            if key not in f:
                continue
            ds = f[key]
            ds.resize(k + 1, axis=0)
            ds[k] = val
        self.n_out = k + 1
        if time.monotonic() - self._last_flush > 5.0:
            f.flush()
            self._last_flush = time.monotonic()

    def close(self, status):
        if self.f.id.valid:
            self.f.attrs["status"] = status
            self.f.close()


class EveryChunk(ResultsFile):
    """ResultsFile with its write throttle off: a file write at every 256 pending rows however fast
    the records come (the benchmark's records come faster than any run's)."""

    OVERHEAD_FACTOR = 0.0


def scene(n_tets: int):
    """A scenario and system with what ResultsFile reads from them (a box mesh of ~n_tets tets)."""
    n = max(1, round((n_tets / 30.0) ** (1.0 / 3.0)))  # structured_box: 6 tets per cell, cells n x n x 5n
    mesh = structured_box((n, n, 5 * n), (0.02, 0.02, 0.1))
    scenario = SimpleNamespace(name="bench", bond=SimpleNamespace(fields={}), document={"scenario": {"name": "bench"}},
                               source=None)
    system = SimpleNamespace(mesh=mesh, reference=mesh.points.T.copy(), cells=mesh.tets, kind="continuum")
    return scenario, system


def rows(n_records: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_records):
        e = rng.standard_normal(9)
        led = SimpleNamespace(kinetic=e[0], tet_strain=e[1], bond=e[2], dissipated=e[3], released=e[4],
                              contact=e[5], damping=e[6], external_work=e[7], residual=e[8],
                              momentum=rng.standard_normal(3), impulse=rng.standard_normal(3))
        out.append((i * 1e-6, led, rng.standard_normal((5, 3)), rng.standard_normal((5, 3)),
                    {"reactions": rng.standard_normal((2, 3)), "gauges": rng.standard_normal(2)}))
    return out


def record(cls, path, scenario, system, data):
    extras = {"reactions": (2, 3), "gauges": (2,)}
    res = cls(path, scenario, system, [0.0, 0.025, 0.05, 0.075, 0.1], 2, "bench", extras=extras)
    per = []
    t_all = time.perf_counter()
    for t, led, sv, su, ex in data:
        t0 = time.perf_counter()
        res.append(t, led, sv, su, ex)
        per.append(time.perf_counter() - t0)
    res.close("finished")
    total = time.perf_counter() - t_all
    return per, total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=1000)
    ap.add_argument("--tets", type=int, default=4600)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    scenario, system = scene(args.tets)
    data = rows(args.records)
    print(f"{args.records} records, mesh {system.mesh.tets.shape[0]} tets / {system.mesh.points.shape[0]} nodes, "
          f"h5py {h5py.__version__}, HDF5 {h5py.version.hdf5_version}")
    with tempfile.TemporaryDirectory() as tmp:
        best = {}
        for _ in range(args.repeats):
            for label, cls in (("old (one HDF5 row write per record)", OldResultsFile),
                               ("new (buffered, atomic chunk writes)", ResultsFile),
                               ("new, a file write every 256 rows", EveryChunk)):
                per, total = record(cls, Path(tmp) / f"{cls.__name__}.h5", scenario, system, data)
                if label not in best or total < best[label][1]:
                    best[label] = (per, total)
        for other in ("ResultsFile.h5", "EveryChunk.h5"):
            with h5py.File(Path(tmp) / "OldResultsFile.h5") as a, h5py.File(Path(tmp) / other) as b:
                for group in ("series", "sections"):
                    for key in a[group]:
                        np.testing.assert_array_equal(a[f"{group}/{key}"][...], b[f"{group}/{key}"][...],
                                                      err_msg=key)
    print(f"{'':38s} {'append mean':>12s} {'median':>9s} {'max':>9s} {'incl. close':>12s}   (us per record)")
    for label, (per, total) in best.items():
        us = np.array(per) * 1e6
        print(f"{label:38s} {us.mean():12.1f} {statistics.median(us):9.1f} {us.max():9.0f} "
              f"{total / len(per) * 1e6:12.1f}")
    (_, t_old), (_, t_new), (_, t_chunk) = best.values()
    print(f"speed-up per record, close included: {t_old / t_new:.0f}x (with a write every 256 rows: "
          f"{t_old / t_chunk:.0f}x); the files hold identical series")


if __name__ == "__main__":
    main()
