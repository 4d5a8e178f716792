"""docs/results-format.md against the files of real runs.

Three short runs of shipped scenarios: the thesis rod (particles, sections, a reference solution),
the coarse DCB with weak bonds (velocity loads -> reactions, a gauge, bonds deleted in the first
0.1 ms -> the deletion log, law state in the checkpoint) and the coarse Petersson beam in adaptive
mode (faces inserted -> the insertion log, the adaptive checkpoint history), and the coarse projectile
scene with friction (general contact's pair history in the checkpoint). For results.h5, the field
snapshots and checkpoint.h5 of both:

* every group, dataset and attribute in the files is listed in the document;
* every object the document says is "always" there is in every file;
* every dataset of results.h5 and of the snapshots has a ``units`` attribute equal to the
  document's units column;
* between them the two runs show every conditional object of results.h5 and the checkpoint
  (except the git provenance, which depends on where the package is installed), so none of
  the document's entries goes unchecked.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import h5py
import pytest

from gdem_fracture.run import run_scenario

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "results-format.md"
RUNS = {
    "rod": ("thesis_rod_longitudinal.toml", ["time.end=1e-5", "output.field_interval=5e-6", "output.plots=false"]),
    "dcb": ("dcb_mode1_coarse.toml", ["time.end=1e-4", "output.field_interval=5e-5", "output.plots=false",
                                      "bond.strength_normal=1e5", "bond.strength_shear=2e5", "bond.G_Ic=0.01",
                                      "bond.G_IIc=0.04", "loads.0.time_function.duration=1e-5",
                                      "loads.1.time_function.duration=1e-5"]),
    # the adaptive mode: the corner topology, the insertion log, its checkpoint history (a face of the
    # ligament is inserted at 9.3 ms)
    "adaptive": ("petersson_beam_adaptive_coarse.toml", ["time.end=0.0096", "output.field_interval=0.0048",
                                                         "output.plots=false"]),
    # general contact with friction: the pair history in the checkpoint (the ball presses on the plate)
    "contact": ("projectile_impact_coarse.toml", ["time.end=1e-5", "output.field_interval=5e-6", "output.plots=false",
                                                  "contact.friction=0.3"]),
}
FILES = ("results.h5", "fields/NNNNN.h5", "checkpoint.h5")
ENVIRONMENT_DEPENDENT = {"/@git_commit", "/@git_dirty"}


@dataclass
class Entry:
    path: str
    regex: re.Pattern
    units: str | None  # the units column: what a dataset's units attribute holds
    always: bool


def documented() -> dict[str, list[Entry]]:
    """file -> its table rows, from the document's "## `file`" sections."""
    tables: dict[str, list[Entry]] = {}
    current = None
    for line in DOC.read_text().splitlines():
        heading = re.match(r"^## `([^`]+)`\s*$", line)
        if heading:
            current = heading.group(1)
            tables[current] = []
            continue
        if line.startswith("## "):
            current = None
        if current is None or not line.startswith("| `/"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        assert len(cells) == 6, f"docs/results-format.md: a {current} row needs 6 cells: {line}"
        path = cells[0].strip("`")
        regex = re.compile("^" + re.sub(r"<[^>]+>", "[^/@]+", re.escape(path).replace(r"\<", "<").replace(r"\>", ">"))
                           + "$")
        units = "" if cells[3] == "(none)" else cells[3].strip("`") if cells[3] else None
        tables[current].append(Entry(path, regex, units, cells[4] == "always"))
    assert set(tables) == set(FILES), f"docs/results-format.md sections: {sorted(tables)}"
    return tables


def objects(path: Path) -> dict[str, tuple[str, str | None]]:
    """HDF5 path (attributes as path@name) -> (kind, units attribute of a dataset)."""
    found: dict[str, tuple[str, str | None]] = {}
    with h5py.File(path, "r") as f:
        for name in f.attrs:
            found[f"/@{name}"] = ("attr", None)

        def visit(name, obj):
            key = "/" + name
            is_ds = isinstance(obj, h5py.Dataset)
            units = obj.attrs.get("units") if is_ds else None
            found[key] = ("dataset" if is_ds else "group", None if units is None else str(units))
            for attr in obj.attrs:
                if not (is_ds and attr == "units"):
                    found[f"{key}@{attr}"] = ("attr", None)

        f.visititems(visit)
    return found


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    out = {}
    for name, (scenario, overrides) in RUNS.items():
        folder = tmp_path_factory.mktemp(name)
        summary = run_scenario(ROOT / "scenarios" / scenario, overrides, out=folder, progress=False,
                               log=lambda *a: None)
        assert summary["status"] == "finished"
        out[name] = folder
    return out


def _files(runs, kind) -> list[Path]:
    if kind == "fields/NNNNN.h5":
        files = [p for folder in runs.values() for p in sorted((folder / "fields").glob("*.h5"))]
    else:
        files = [folder / kind for folder in runs.values()]
    assert files and all(p.exists() for p in files), files
    return files


def _match(entries, key) -> Entry | None:
    hits = [e for e in entries if e.regex.match(key)]
    return hits[0] if hits else None


@pytest.mark.parametrize("kind", FILES)
def test_every_object_in_the_files_is_documented_with_its_units(runs, kind):
    entries = documented()[kind]
    undocumented, wrong_units = [], []
    for path in _files(runs, kind):
        for key, (what, units) in objects(path).items():
            entry = _match(entries, key)
            if entry is None:
                undocumented.append(f"{path.parent.name}/{path.name}: {key} ({what})")
            elif what == "dataset" and kind != "checkpoint.h5" and units != entry.units:
                wrong_units.append(f"{key}: units attribute {units!r}, documented {entry.units!r}")
    assert not undocumented, "objects missing from docs/results-format.md:\n" + "\n".join(undocumented)
    assert not wrong_units, "\n".join(wrong_units)


@pytest.mark.parametrize("kind", FILES)
def test_every_always_present_object_is_in_every_file(runs, kind):
    entries = documented()[kind]
    missing = []
    for path in _files(runs, kind):
        keys = objects(path)
        for e in entries:
            if e.always and not any(e.regex.match(k) for k in keys):
                missing.append(f"{path.parent.name}/{path.name}: {e.path}")
    assert not missing, "documented as always present, not in the file:\n" + "\n".join(missing)


def test_the_runs_show_every_conditional_object(runs):
    tables = documented()
    for kind in ("results.h5", "checkpoint.h5"):
        keys = set().union(*(objects(p) for p in _files(runs, kind)))
        unseen = [e.path for e in tables[kind] if not e.always and e.path not in ENVIRONMENT_DEPENDENT
                  and not any(e.regex.match(k) for k in keys)]
        assert not unseen, f"{kind}: no test run wrote {unseen}"
    with h5py.File(runs["dcb"] / "results.h5", "r") as f:
        assert f["deletions/bond"].shape[0] > 0
        assert list(f["series/reactions"].attrs["names"]) == ["load_top", "load_bottom", "far_end"]
        assert f.attrs["status"] == "finished" and f.attrs["scenario_name"] == "dcb_mode1_coarse"
