"""A scene and ledger of the shape ResultsFile records, without building a model (for the results-file
tests), and the writer loop that tests/test_results_file_kill.py SIGKILLs:

    python tests/results_file_helpers.py OUT_DIR ROWS_PER_WRITE

appends rows whose values are a known function of the row index (see ``expected``), prints
"ready" once results.h5 exists, and never stops.
"""
from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from gdem_fracture.mesh.box import structured_box  # noqa: E402
from gdem_fracture.output.results_file import ENERGY_NAMES, ResultsFile  # noqa: E402

SECTIONS = [0.0, 0.02, 0.04]
EXTRAS = {"reactions": (2, 3), "gauges": (2,)}
DT = 1e-6


def fake_scene(n=(3, 3, 12)):
    """(scenario, system) with what ResultsFile reads from them."""
    mesh = structured_box(n, (0.01, 0.01, 0.04))
    scenario = SimpleNamespace(name="fake", bond=SimpleNamespace(fields={}), source=None,
                               document={"scenario": {"name": "fake"}, "time": {"end": 1.0}})
    system = SimpleNamespace(mesh=mesh, reference=mesh.points.T.copy(), cells=mesh.tets, kind="continuum")
    return scenario, system


def open_results(path, n=(3, 3, 12), **kw) -> ResultsFile:
    scenario, system = fake_scene(n)
    return ResultsFile(path, scenario, system, SECTIONS, 2, "test", extras=EXTRAS, **kw)


def row(i: int):
    """The arguments of ResultsFile.append for row i: every value a function of i."""
    e = {name: float(i) + 0.1 * k for k, name in enumerate(ENERGY_NAMES)}
    led = SimpleNamespace(**{k: v for k, v in e.items() if k != "balance_residual"}, residual=e["balance_residual"],
                          momentum=np.array([i, 2.0 * i, 3.0 * i]), impulse=np.array([-i, 0.5 * i, 1.0]))
    sec = np.full((len(SECTIONS), 3), float(i))
    extras = {"reactions": np.full((2, 3), 10.0 * i), "gauges": np.array([i * 1e-3, -i * 1e-3])}
    return i * DT, led, sec, -sec, extras


def expected(name: str, i: np.ndarray) -> np.ndarray:
    """What row(i) recorded in series or sections dataset ``name`` (e.g. "series/kinetic")."""
    i = np.asarray(i, dtype=float)
    group, key = name.split("/")
    if key == "time":
        return i * DT
    if key in ENERGY_NAMES:
        return i + 0.1 * ENERGY_NAMES.index(key)
    if key == "momentum":
        return np.stack([i, 2.0 * i, 3.0 * i], axis=1)
    if key == "impulse":
        return np.stack([-i, 0.5 * i, np.ones_like(i)], axis=1)
    if key == "reactions":
        return np.broadcast_to((10.0 * i)[:, None, None], (i.size, 2, 3))
    if key == "gauges":
        return np.stack([i * 1e-3, -i * 1e-3], axis=1)
    if group == "sections" and key in ("velocity", "displacement"):
        sign = 1.0 if key == "velocity" else -1.0
        return np.broadcast_to(sign * i[:, None, None], (i.size, len(SECTIONS), 3))
    raise KeyError(name)


def _writer(out: str, rows_per_write: int):
    res = open_results(Path(out) / "results.h5", n=(8, 8, 30), rows_per_write=rows_per_write)
    res.OVERHEAD_FACTOR = 0.0  # write at every chunk, as fast as possible: the kill hits writes often
    res.f["series/gauges"].attrs["names"] = ["a", "b"]
    res.flush()
    print("ready", flush=True)
    i = 0
    while True:
        res.append(*row(i))
        i += 1
        if i % 97 == 0:
            res.flush()


if __name__ == "__main__":
    _writer(sys.argv[1], int(sys.argv[2]))
