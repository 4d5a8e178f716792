"""kill -9 at a random moment leaves results.h5 readable, holding a consistent prefix of the rows.

A subprocess (tests/results_file_helpers.py) records rows as fast as it can, writing the file
every 16 rows and at a flush every 97 (its mesh, ~11k tets, makes each write take a few ms, so
a random kill often lands inside one); the test SIGKILLs it after a random delay, ten times.
"""
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

from results_file_helpers import expected

HERE = Path(__file__).resolve().parent
GROWING = ("series/time", "series/kinetic", "series/tet_strain", "series/bond", "series/dissipated",
           "series/released", "series/contact", "series/damping", "series/external_work", "series/balance_residual",
           "series/momentum", "series/impulse", "series/reactions", "series/gauges", "sections/velocity",
           "sections/displacement")


def test_sigkill_at_random_moments_leaves_a_readable_consistent_prefix(tmp_path):
    rng = np.random.default_rng()
    lengths = []
    for trial in range(10):
        out = tmp_path / f"run{trial}"
        out.mkdir()
        proc = subprocess.Popen([sys.executable, str(HERE / "results_file_helpers.py"), str(out), "16"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
            try:
                proc.wait(timeout=float(rng.uniform(0.0, 1.5)))
            except subprocess.TimeoutExpired:
                pass
            assert proc.poll() is None, proc.stderr.read()  # the writer never stops by itself
            proc.send_signal(signal.SIGKILL)
            proc.wait()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        with h5py.File(out / "results.h5", "r") as f:
            assert f.attrs["status"] == "running"
            assert list(f["series/gauges"].attrs["names"]) == ["a", "b"]
            n = f["series/time"].shape[0]
            for name in GROWING:
                data = f[name][...]
                assert data.shape[0] == n, (name, data.shape, n)
                np.testing.assert_array_equal(data, expected(name, np.arange(n)), err_msg=name)
            assert np.all(np.diff(f["series/time"][...]) > 0)
            assert f["mesh/points"].shape[0] > 0 and f["system/cells"].shape[0] > 0
        lengths.append(n)
    assert max(lengths) > 0, lengths  # the kills came after rows were written, at least once
