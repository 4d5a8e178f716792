"""Do the shipped scenarios give the same results.h5 series as an earlier commit?

    python benchmarks/compare_with_commit.py REV [--scenarios a.toml b.toml ...] [--set KEY=VALUE ...]

Checks out REV into a temporary git worktree, runs each scenario (REV's own scenario files, so
that both sides run the same input) once with REV's code and once with this checkout's, each
in its own process, and compares every dataset under /series and /sections of the two
results.h5 files: bitwise, else the largest relative difference. ``--set`` overrides apply to
every run (e.g. ``time.end=2e-4`` to shorten the long fracture scenarios).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]

RUNNER = """
import sys
sys.meta_path = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]
sys.path = [p for p in sys.path if '__editable__' not in p]
sys.path.insert(0, {code!r})
from gdem_fracture.run import run_scenario
run_scenario({scenario!r}, {overrides!r}, out={out!r}, progress=False, log=lambda *a: None)
"""


def run(code: Path, scenario: Path, overrides, out: Path):
    src = RUNNER.format(code=str(code), scenario=str(scenario), overrides=list(overrides), out=str(out))
    subprocess.run([sys.executable, "-c", src], check=True, env={"MPLBACKEND": "Agg", "GDEM_CACHE_DIR": "off",
                                                                 "PATH": "/usr/bin:/bin", "HOME": str(out)})


def datasets(path: Path) -> dict:
    found = {}
    with h5py.File(path, "r") as f:
        for group in ("series", "sections"):
            for name in f.get(group, {}):
                found[f"{group}/{name}"] = f[group][name][()]
    return found


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev")
    ap.add_argument("--scenarios", nargs="*", default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="gdem-compare-"))
    old = work / "old"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-f", "--detach", str(old), args.rev], check=True,
                   capture_output=True)
    try:
        names = args.scenarios or ["thesis_rod_longitudinal.toml", "thesis_rod_flexural.toml",
                                   "petersson_beam_coarse.toml", "dcb_mode1_coarse.toml"]
        for name in names:
            scenario = old / "scenarios" / name
            a, b = work / f"{Path(name).stem}-old", work / f"{Path(name).stem}-new"
            run(old, scenario, args.overrides, a)
            run(ROOT, scenario, args.overrides, b)
            da, db = datasets(a / "results.h5"), datasets(b / "results.h5")
            worst, same = 0.0, True
            for key in sorted(set(da) | set(db)):
                if key not in da or key not in db or da[key].shape != db[key].shape:
                    print(f"{name}: {key} only on one side or of another shape")
                    same = False
                    continue
                if not np.array_equal(da[key], db[key]):
                    same = False
                    scale = float(np.max(np.abs(da[key]))) or 1.0
                    worst = max(worst, float(np.max(np.abs(da[key] - db[key]))) / scale)
            n = len(da.get("series/time", []))
            print(f"{name}: {len(da)} datasets, {n} records: " + ("bitwise equal" if same else
                                                                  f"largest relative difference {worst:.2e}"))
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], capture_output=True)


if __name__ == "__main__":
    main()
