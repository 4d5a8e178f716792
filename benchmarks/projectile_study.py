"""The projectile study (issue 15, item 5): a glass ball on a free glass plate, written to
docs/projectile-impact.md with its figures in docs/figures/projectile/.

    python benchmarks/projectile_study.py                                   # every run (~6.5 min on one core), writes the doc
    python benchmarks/projectile_study.py --work /tmp/projectile-study --reuse   # the doc again from the run folders (~10 s)
    python benchmarks/projectile_study.py --no-write                        # the runs and the numbers only, doc untouched

Runs, one at a time in this process on one numba thread (NUMBA_NUM_THREADS=1 is set when unset),
after a warm-up of the coarse scene to 5 output intervals (kernels compiled or loaded from numba's
cache; compile cost excluded), each into ``WORK/NAME`` (``--work``, default /tmp/projectile-study):

* ``full``: ``scenarios/projectile_impact.toml`` as it is (20 m/s, 60 mm plate, 2 mm elements);
* ``coarse``: ``scenarios/projectile_impact_coarse.toml`` (20 m/s, 40 mm plate, 3 mm elements);
* ``coarse40``: the coarse scene at 40 m/s (``--set 'initial.0.velocity=[0.0, 0.0, -40.0]'``);
* ``full_nozone``, ``coarse_nozone``, ``coarse40_nozone``: the three without the reinforced
  contact zone (a copy of the scenario in ``WORK/scenarios/`` without its ``[[bond.regions]]``
  block named ``contact_zone``), to see what the zone is for;
* ``*_rec`` (``full_rec``, ..., ``coarse40_nozone_rec``): the six again with two recorders
  (``analysis.fragments.ContactWorkRecorder``: the contact impulse on the ball and the general contact's own work, every
  force evaluation; ``analysis.fragments.FragmentRecorder``: the fragments and contact pairs of
  ``gdem_fracture.analysis.fragments.fragment_state`` every 5th force evaluation, as the test's
  recorder). The recorders change nothing in the run (checked: the ledger series equal the plain
  run's bit for bit) but slow it down, so the wall times are the plain runs'.

``--reuse`` skips a run whose folder holds a finished run of the same case (scenario, overrides,
recorders: its study_case.json); with every run there it only reads them and writes the doc and
the figures again. ``--no-write``
prints the numbers only; ``--doc PATH`` writes elsewhere (the figures go to figures/projectile/
beside the doc, or ``--figures DIR``).

Read from each run folder: summary.json (tets, steps, wall time, the ledger, ``general_contact``:
penetration, ``max_onset_depth_m``, ``energy_lost_J``, pair-list builds), results.h5 (the ledger
series ``balance_residual``, the total momentum, the recorders' series), and the field snapshots
with ``gdem_fracture.analysis.fragments.state_from_run`` (each snapshot: fragments, contact pairs,
the ball's velocity). The figures are rendered off-screen with pyvista from the full run's last
snapshot.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import shlex
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported

import numba  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import gdem_fracture as gf  # noqa: E402
from gdem_fracture.analysis.fragments import (FRAGMENT_COLUMNS, ContactWorkRecorder, FragmentRecorder,  # noqa: E402
                                              state_from_run)
from error_vs_time import doc_args as _doc_args, git_version, load_average, machine  # noqa: E402

DOC = ROOT / "docs" / "projectile-impact.md"
FULL, COARSE = "projectile_impact.toml", "projectile_impact_coarse.toml"
FAST = "[0.0, 0.0, -40.0]"
ZONE = "contact_zone"
#: the FragmentRecorder reads the state at every EVERY-th force evaluation
EVERY = 5
#: displacement scale of the figures
SCALE = 5.0


@dataclasses.dataclass(frozen=True)
class Case:
    name: str        # run folder and key
    label: str       # table column
    scenario: str    # file in scenarios/
    sets: tuple = ()  # --set overrides, "key=value"
    recorders: bool = False
    no_zone: bool = False

    def command(self) -> str:
        path = f"scenarios/{self.scenario}"
        if self.no_zone:
            path = f"{Path(self.scenario).stem}_nozone.toml"
        return " ".join([f"gdem run {path}", *(f"--set {shlex.quote(s)}" for s in self.sets)])

    def stamp(self) -> dict:
        return {"scenario": self.scenario, "sets": list(self.sets), "recorders": self.recorders,
                "no_zone": self.no_zone, "recorder_columns": list(FRAGMENT_COLUMNS) if self.recorders else None,
                "every": EVERY if self.recorders else None}


MAIN = [Case("full", "full (60 mm, 2 mm)", FULL), Case("coarse", "coarse (40 mm, 3 mm)", COARSE),
        Case("coarse40", "coarse at 40 m/s", COARSE, (f"initial.0.velocity={FAST}",))]
#: the cases' names in running text
SHORT = {"full": "full", "coarse": "coarse", "coarse40": "coarse 40 m/s"}
NO_ZONE = [dataclasses.replace(c, name=c.name + "_nozone", label=c.label + ", no zone", no_zone=True) for c in MAIN]
CASES = (MAIN + NO_ZONE + [dataclasses.replace(c, name=c.name + "_rec", recorders=True) for c in MAIN + NO_ZONE])


# ============================================================================ recorders
# ============================================================================ running
def scenario_path(case: Case, work: Path) -> Path:
    """The scenario file of a case: scenarios/..., or for ``no_zone`` a copy without the contact
    zone's [[bond.regions]] block written to WORK/scenarios/."""
    src = ROOT / "scenarios" / case.scenario
    if not case.no_zone:
        return src
    lines = src.read_text().splitlines(keepends=True)
    start = next(i for i, ln in enumerate(lines) if ln.strip() == "[[bond.regions]]"
                 and lines[i + 1].strip() == f'name = "{ZONE}"')
    end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("["))
    while start > 0 and lines[start - 1].startswith("#"):  # its comment goes with it
        start -= 1
    text = (f"# {case.scenario} without its [[bond.regions]] block {ZONE!r} (benchmarks/projectile_study.py)\n"
            + "".join(lines[:start] + lines[end:]))
    out = work / "scenarios" / f"{Path(case.scenario).stem}_nozone.toml"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    from gdem_fracture.scenario.loader import load_scenario

    names = [r.name for r in load_scenario(out).bond.regions]
    assert ZONE not in names and len(names) == len(load_scenario(src).bond.regions) - 1, names
    return out


def finished(folder: Path, case: Case) -> bool:
    try:
        summary = json.loads((folder / "summary.json").read_text())
        stamp = json.loads((folder / "study_case.json").read_text())
    except (OSError, ValueError):
        return False
    return stamp == case.stamp() and summary.get("status") == "finished"


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels: the coarse scene to 5 output intervals."""
    import tempfile

    t0 = time.perf_counter()
    sim = gf.Simulation.from_toml(ROOT / "scenarios" / COARSE, ["output.plots=false"])
    with tempfile.TemporaryDirectory(prefix="gdem-warm-") as tmp:
        sim.run(t_end=5 * sim.scene.time.output_interval, out=Path(tmp) / "warm", progress=False)
    return time.perf_counter() - t0


def run_case(case: Case, work: Path) -> None:
    folder = work / case.name
    sim = gf.Simulation.from_toml(scenario_path(case, work), list(case.sets))
    if case.recorders:
        sim.recorders = [ContactWorkRecorder(), FragmentRecorder(EVERY)]
    with open(work / f"{case.name}.log", "w") as logf:
        def log(*parts):
            line = " ".join(str(p) for p in parts)
            logf.write(line + "\n")
            logf.flush()
            print(f"    {line}", file=sys.stderr, flush=True)
        sim.run(out=folder, progress=False, log=log, overwrite=True)
    (folder / "study_case.json").write_text(json.dumps(case.stamp()) + "\n")


def made_when(folders: list[Path]) -> str:
    """When and by what the runs were made (results.h5's ``created`` and ``command_line``)."""
    import h5py

    start, end, commands = [], [], set()
    for folder in folders:
        with h5py.File(folder / "results.h5", "r", locking=False) as f:
            t0 = datetime.datetime.fromisoformat(str(f.attrs["created"]))
            commands.add(str(f.attrs.get("command_line", "?")).replace(str(ROOT) + "/", ""))
        wall = json.loads((folder / "summary.json").read_text())["wall_time_s"]
        start.append(t0)
        end.append(t0 + datetime.timedelta(seconds=wall))
    fmt = "%Y-%m-%d %H:%M %Z"
    return f"made {min(start).strftime(fmt)} to {max(end).strftime(fmt)} by " + ", ".join(
        f"`{c}`" for c in sorted(commands))


# ============================================================================ reading the runs
def snapshots(case: Case, work: Path) -> list[dict]:
    """state_from_run at every field snapshot of the run (in time order), on one freshly built system
    whose bond state is put back before each snapshot (state_from_run takes the bonds deleted up to
    the snapshot out of the system it is given)."""
    system = gf.Simulation.from_toml(scenario_path(case, work), list(case.sets)).build().system
    ft = system.assembly.face_table
    keep = (system.active.copy(), system.contact.copy(), ft.coef.copy())
    out = []
    n = len(sorted((work / case.name / "fields").glob("*.h5")))
    for i in range(n):
        system.active[...], system.contact[...], ft.coef[...] = (a.copy() for a in keep)
        s = state_from_run(system, work / case.name, snapshot=i, min_tets=2)
        s["gone"] = np.flatnonzero((system.active == 0) & (keep[0] != 0))
        s["plate_tets"] = int(system.mesh.groups["plate"].entities.size)
        out.append(s)
    out[-1]["system"] = system
    return out


def measure(case: Case, work: Path, with_snapshots: bool = True) -> dict:
    """The numbers of one run (and its recorder replay, for the main cases)."""
    folder = work / case.name
    res = gf.Results.open(folder)
    s, ser = res.summary, res.series
    ke0 = s["initial_kinetic_J"]
    resid = np.abs(ser["balance_residual"]) / ke0
    p = ser["momentum"]
    p0 = float(np.linalg.norm(p[0]))
    gc = s["general_contact"]
    doc = json.loads((folder / "scenario.json").read_text())["document"]
    row = {"name": case.name, "label": case.label, "command": case.command(), "folder": folder, "doc": doc,
           "tets": s["n_tets"], "bonds": s["n_bonds"], "steps": s["n_steps"], "dt": s["dt"],
           "wall_s": s["wall_time_s"], "loop_s": s["loop_time_s"], "ke0": ke0, "ledger_J": s["energy_ledger_J"],
           "resid_max": float(resid.max()), "resid_t": float(ser["time"][int(resid.argmax())]),
           "resid_end": float(resid[-1]), "drift": float(np.abs(p - p[0]).max() / p0), "gc": gc,
           "pen_rel": gc["max_penetration_rel"], "onset_rel": gc["max_onset_depth_m"] / gc["tet_size_m"],
           "lost_rel": gc["energy_lost_J"] / ke0, "deleted": s.get("n_bonds_deleted") or 0,
           "t_end": s["t_end"], "status": s["status"], "v0": float(doc["initial"][0]["velocity"][2]),
           "fracture": (s.get("fracture") or {}).get("crack_analytics") or {},
           "short": SHORT[case.name.replace("_nozone", "")]}
    # bonds deleted with elastic energy left (booked as released): how many, how many in the contact zone
    d = res.deletions
    rel = np.asarray(d.get("released", np.zeros(0)), float) if d else np.zeros(0)
    zone = [x for x in doc["bond"].get("regions", []) if x["name"] == ZONE]
    half = zone[0]["faces"]["box"]["max"][0] if zone else 0.006
    if rel.size:
        in_zone = np.maximum(np.abs(np.asarray(d["x"])), np.abs(np.asarray(d["y"]))) <= half
        row.update(released_n=int(np.count_nonzero(rel > 0)), released_in_zone=int(np.count_nonzero((rel > 0) & in_zone)),
                   deleted_in_zone=int(np.count_nonzero(in_zone)))
    else:
        row.update(released_n=0, released_in_zone=0, deleted_in_zone=0)
    row["released_rel"] = s["energy_ledger_J"]["released"] / ke0
    b = doc["bond"]
    row["K_delta_c"] = (float(b["stiffness"]["multiple_of_E"]) * float(doc["material"]["young_modulus"])
                        / float(b["stiffness"]["per_length"]) * float(doc["failure"]["delta_c"]))
    row["zone_strength"] = float(zone[0]["parameters"]["strength_normal"]) if zone else None
    if with_snapshots:
        snaps = snapshots(case, work)
        last = snaps[-1]
        row.update(snaps=snaps, last=last, n_snaps=len(snaps),
                   snap_fragment_pairs=max(x["fragment_pairs"] for x in snaps),
                   snap_fragment_pairs_first=next((x["time_s"] for x in snaps if x["fragment_pairs"]), None),
                   snap_face_contacts_max=max(x["fragment_face_contacts"] for x in snaps))
    rec = work / f"{case.name}_rec"
    if (rec / "results.h5").exists():
        rres = gf.Results.open(rec)
        rs = rres.series
        same = all(np.array_equal(ser[k], rs[k]) for k in ("kinetic", "balance_residual", "momentum", "contact",
                                                               "bond", "dissipated", "tet_strain"))
        same = same and rres.summary["general_contact"] == gc
        cw, fr, t = rs["contact_work"], rs["fragments"], rs["time"]
        labels = list(rres.names.get("fragments", FRAGMENT_COLUMNS))  # the run's own columns (results.h5)
        col = {k: fr[:, i] for i, k in enumerate(labels)}
        pb, imp = cw[:, :3], cw[:, 3:6]
        mismatch = np.abs(cw[:, 7] + cw[:, 8] - cw[:, 9]) / ke0
        pp = col["projectile_plate_pairs"]
        fp = col["fragment_pairs"]
        row.update(rec=True, rec_same=bool(same), rec_wall_s=rres.summary["wall_time_s"],
                   impulse_err=float(np.abs((pb - pb[0]) - imp).max() / abs(pb[0, 2])),
                   evaluations=int(cw[-1, 6]), gc_mismatch=float(mismatch.max()),
                   ball_pen_rel=float(col["projectile_penetration_m"].max() / gc["tet_size_m"]),
                   plate_pen_rel=float(col["plate_penetration_m"].max() / gc["tet_size_m"]),
                   ball_pairs_max=int(pp.max()),
                   ball_contact_until=float(t[np.flatnonzero(pp > 0)[-1]]) if (pp > 0).any() else None,
                   frag_pairs_max=int(fp.max()), frag_pairs_first=float(t[np.flatnonzero(fp > 0)[0]]) if
                   (fp > 0).any() else None, frag_couples_max=int(col["colliding_fragment_pairs"].max()),
                   frag_bonded_max=int(col["fragment_pairs_bonded"].max()),
                   face_contacts_max=int(col["fragment_face_contacts"].max()),
                   mismatch_kernel=int(col["contact_nodes_mismatch"].max()),
                   ball_fragments_max=int(col["projectile_fragments"].max()),
                   rec_plate_fragments_end=int(col["plate_fragments"][-1]))
    else:
        row["rec"] = False
    return row


# ============================================================================ text
def _us(t) -> str:
    return "n/a" if t is None else f"{t * 1e6:.1f} us"


def _pct(x) -> str:
    """A fraction as a percentage: 2 decimals, 2 significant digits below 0.1 %."""
    return f"{100 * x:.2f} %" if abs(x) >= 0.001 else f"{100 * x:.2g} %"


def _table(header: tuple, rows: list[tuple]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(lines)


def ball_end(r: dict) -> str:
    v = r["last"]["projectile_velocity_m_s"]
    taken = 1.0 - v[2] / r["v0"]
    what = "rebounds" if v[2] > 0 else "moves on"
    return (f"{what}, v = ({v[0]:+.2f}, {v[1]:+.2f}, {v[2]:+.2f}) m/s ({100 * taken:.0f} % of its momentum "
            "taken)")


def fragments_end(r: dict) -> str:
    s = r["last"]
    return (f"{s['plate_fragments']} ({s['plate_fragments_min_tets']} of >= 2 tets, largest "
            f"{s['largest_plate_fragment_tets']:,} of {s['plate_tets']:,})")


def touching(r: dict) -> str:
    out = []
    if r.get("rec"):
        if r["frag_pairs_max"]:
            out.append(f"{r['frag_couples_max']} fragment pair(s) (at most {r['frag_pairs_max']} node-face pair(s)), "
                       f"from {_us(r['frag_pairs_first'])} (every {EVERY}th step)")
        else:
            out.append(f"none (every {EVERY}th step)")
    first = r.get("snap_fragment_pairs_first")
    n = r["snap_fragment_pairs"]
    out.append((f"at most {n} node-face pair(s), from {_us(first)}" if n else "none")
               + f" (at the {r['n_snaps']} field snapshots)")
    return "; ".join(out)


def main_table(rows: list[dict]) -> str:
    def rec(r, fn):
        return fn(r) if r.get("rec") else "n/a"

    body = [
        ("tets / bonds", *(f"{r['tets']:,} / {r['bonds']:,}" for r in rows)),
        ("steps, dt", *(f"{r['steps']:,}, {r['dt'] * 1e9:.1f} ns" for r in rows)),
        ("wall time (the run without recorders; its loop)", *(f"{r['wall_s']:.1f} s ({r['loop_s']:.1f} s)" for r in rows)),
        ("initial kinetic energy KE0", *(f"{r['ke0']:.3f} J" for r in rows)),
        ("ledger residual / KE0, max (at)", *(f"{r['resid_max']:.2e} ({_us(r['resid_t'])})" for r in rows)),
        ("ledger residual / KE0 at the end", *(f"{r['resid_end']:.2e}" for r in rows)),
        ("total momentum drift / p0", *(f"{r['drift']:.1e}" for r in rows)),
        (f"deepest penetration / tet size: all pairs, every step; the ball's, every {EVERY}th step",
         *(f"{_pct(r['pen_rel'])}; " + rec(r, lambda r: _pct(r["ball_pen_rel"])) for r in rows)),
        ("deepest contact onset (`max_onset_depth_m`) / tet size", *(_pct(r["onset_rel"]) for r in rows)),
        ("energy lost by general contact (`energy_lost_J`) / KE0", *(f"{r['lost_rel']:.2g}" for r in rows)),
        ("general contact: its work + the change of its energy, max / KE0",
         *(rec(r, lambda r: f"{r['gc_mismatch']:.1e}") for r in rows)),
        ("bonds deleted (of them in the contact zone)", *(f"{r['deleted']:,} ({r['deleted_in_zone']:,})" for r in rows)),
        ("released at deletion / KE0 (bonds deleted with elastic energy left; of them in the zone)",
         *(f"{r['released_rel']:.2g} ({r['released_n']}; {r['released_in_zone']})" for r in rows)),
        (f"plate fragments at {rows[0]['t_end'] * 1e6:.0f} us", *(fragments_end(r) for r in rows)),
        ("the ball at the end", *(ball_end(r) for r in rows)),
        ("pair-list builds", *(f"{r['gc']['pair_list_builds']:,}" for r in rows)),
        (f"ball-plate pairs, max (in contact until; every {EVERY}th step)",
         *(rec(r, lambda r: f"{r['ball_pairs_max']} (until {_us(r['ball_contact_until'])})") for r in rows)),
        ("fragments touching never-bonded fragments", *(touching(r) for r in rows)),
        (f"deleted faces of two fragments in contact: max (every {EVERY}th step); at the end",
         *(rec(r, lambda r: str(r["face_contacts_max"])) + f"; {r['last']['fragment_face_contacts']}" for r in rows)),
    ]
    return _table(("", *(r["label"] for r in rows)), body)


def nozone_table(rows: list[dict], with_zone: dict) -> str:
    def rec(r, key):
        z = with_zone[r["name"].replace("_nozone", "")]
        return f"{_pct(r[key])} ({_pct(z[key])})" if r.get("rec") and z.get("rec") else "n/a"

    body = []
    for r in rows:
        z = with_zone[r["name"].replace("_nozone", "")]
        body.append((r["label"], r["status"], f"{r['resid_max']:.2e} ({z['resid_max']:.2e})",
                     f"{_pct(r['pen_rel'])} ({_pct(z['pen_rel'])})", rec(r, "ball_pen_rel"), rec(r, "plate_pen_rel"),
                     f"{_pct(r['onset_rel'])} ({_pct(z['onset_rel'])})", f"{r['lost_rel']:.2g} ({z['lost_rel']:.2g})",
                     f"{r['gc_mismatch']:.1e} ({z['gc_mismatch']:.1e})" if r.get("rec") and z.get("rec") else "n/a",
                     f"{r['deleted']:,} ({z['deleted']:,})", f"{r['wall_s']:.1f} s"))
    return _table(("run", "status", "ledger residual / KE0, max", "deepest penetration / tet size (all pairs)",
                   f"the ball's (every {EVERY}th step)", f"between plate tets (every {EVERY}th step)",
                   "deepest onset / tet size", "energy lost / KE0", "general contact: work + energy change / KE0",
                   "bonds deleted", "wall"), body)


def plain(rows: list[dict]) -> str:
    lines = []
    for r in rows:
        line = (f"{r['name']:>16}: {r['tets']:>6,} tets {r['steps']:>6,} steps {r['wall_s']:6.1f} s; residual max "
                f"{r['resid_max']:.2e} at {_us(r['resid_t'])}; penetration {_pct(r['pen_rel'])}, onset "
                f"{_pct(r['onset_rel'])}, lost {r['lost_rel']:.1e} KE0; {r['deleted']} deleted")
        if "last" in r:
            line += f"; {fragments_end(r)}; ball: {ball_end(r)}; touching: {touching(r)}"
        if r.get("rec"):
            line += (f"; replay bitwise: {r['rec_same']}, gc mismatch {r['gc_mismatch']:.1e}, impulse "
                     f"{r['impulse_err']:.1e}, ball penetration {_pct(r['ball_pen_rel'])}, plate-plate "
                     f"{_pct(r['plate_pen_rel'])}")
        lines.append(line)
    return "\n".join(lines)


def unwrap(text: str) -> str:
    """Markdown with each paragraph and each bullet on one line (the house style of the generated
    docs): lines joined up to a blank line, a bullet, a table, a heading, an image or a code fence."""
    out, code = [], False
    block = ("|", "#", "!", "```")
    for line in text.splitlines():
        if line.startswith("```"):
            code = not code
            out.append(line)
        elif code or not line.strip() or line.startswith(block) or line.startswith("* "):
            out.append(line)
        elif out and out[-1].strip() and not out[-1].startswith(block) and not code:
            out[-1] = out[-1].rstrip() + " " + line.strip()
        else:
            out.append(line)
    return "\n".join(out) + "\n"


# ============================================================================ figures
def _tab20(i: int) -> np.ndarray:
    from matplotlib import colormaps

    return np.asarray(colormaps["tab20"](i % 20)[:3])


def zone_state(r: dict) -> dict:
    """The reinforced contact zone at the last snapshot: its plate tets (centroid within the zone's
    box), how many of them are in the plate's largest fragment, in how many fragments the others are."""
    s, system = r["last"], r["last"]["system"]
    box = next(x for x in r["doc"]["bond"]["regions"] if x["name"] == ZONE)["faces"]["box"]
    lo, hi = np.asarray(box["min"]), np.asarray(box["max"])
    plate = system.mesh.groups["plate"].entities
    c = system.mesh.points[system.mesh.tets[plate]].mean(axis=1)
    inside = plate[((c >= lo) & (c <= hi)).all(axis=1)]
    lab = s["labels"]
    ids, sizes = np.unique(lab[plate], return_counts=True)
    largest = ids[sizes.argmax()]
    zl, zc = np.unique(lab[inside], return_counts=True)
    main = zl[zc.argmax()]
    return {"tets": int(inside.size), "in_largest": int(np.count_nonzero(lab[inside] == largest)),
            "main": int(zc.max()), "main_is_largest": bool(main == largest),
            "main_size": int(sizes[ids == main][0]), "others": int(zl.size - 1),
            "half": float(hi[0])}


def render(r: dict, figures: Path) -> dict:
    """fragments_top.png (from above, without the ball) and fragments_iso.png (with it) of the run's
    last snapshot: one colour per fragment (tab20; the largest plate fragment blue, the ball light
    blue-green), displacements x SCALE, the faces of the deleted bonds in gold."""
    import h5py
    import pyvista as pv

    from gdem_fracture.output.render import tet_grid

    pv.OFF_SCREEN = True
    s, system = r["last"], r["last"]["system"]
    T = system.n_tets
    files = sorted((r["folder"] / "fields").glob("*.h5"))
    with h5py.File(files[-1], "r", locking=False) as f:
        u = np.asarray(f["displacement"][...], float)  # (N, 3)
    pts = system.reference.T
    lab = s["labels"]
    plate = system.mesh.groups["plate"].entities
    proj = system.mesh.groups["projectile"].entities
    ids, sizes = np.unique(lab[plate], return_counts=True)
    largest = ids[sizes.argmax()]
    colour = np.zeros((T, 3))
    rank = {int(k): i for i, k in enumerate(k for k in ids if k != largest)}
    for t in plate:
        colour[t] = _tab20(0) if lab[t] == largest else _tab20(1 + rank[int(lab[t])] % 18)
    colour[proj] = _tab20(19)
    b = system.assembly.bonds
    gone = s["gone"]
    tri = np.concatenate([b.nodes[gone, 0, :], b.nodes[gone, 1, :]])
    x = pts + SCALE * u
    gold = pv.PolyData(x, np.hstack([np.full((tri.shape[0], 1), 3, np.int64), tri]).ravel()) if tri.size else None
    title = f"{s['plate_fragments']} plate fragments at {s['time_s'] * 1e6:.0f} us  (displacements x {SCALE:g})"
    out = {}
    for view, size, tets in (("top", (1600, 1600), plate), ("iso", (1600, 1100), np.arange(T))):
        cells = np.arange(4)[None, :] * T + np.sort(tets)[:, None]
        grid = tet_grid(pts, cells, u, SCALE)
        grid.cell_data["colour"] = (255 * colour[np.sort(tets)]).astype(np.uint8)
        path = figures / f"fragments_{view}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        pl = pv.Plotter(off_screen=True, window_size=size)
        try:
            pl.set_background("white")
            pl.add_mesh(grid, scalars="colour", rgb=True, lighting=True, ambient=0.3, diffuse=0.75)
            if gold is not None:
                pl.add_mesh(gold, color="gold", ambient=0.3, diffuse=0.75)
            pl.add_text(title if view == "iso" else title.replace("  (", ", without the ball  ("),
                        position="upper_edge", font_size=12, color="black")
            pl.add_axes(color="black", line_width=2)
            if view == "top":
                pl.camera.tight(padding=0.03, adjust_render_window=False, view="xy")
                pl.camera.zoom(0.82)
            else:  # from (+x, +y, +z), y up: render.py's "iso" view
                P = grid.points
                lo, hi = P.min(axis=0), P.max(axis=0)
                c, rad = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
                pl.camera_position = [tuple(c + rad * np.array([0.55, 0.45, 1.0])), tuple(c), (0.0, 1.0, 0.0)]
                pl.reset_camera()
                pl.camera.zoom(1.3)
            pl.screenshot(str(path))
        finally:
            pl.close()
        out[view] = path
    return out


# ============================================================================ the doc
def scene_text(r: dict) -> str:
    d = r["doc"]
    m, mat, b = d["mesh"], d["material"], d["bond"]
    E, nu, rho = (float(mat[k]) for k in ("young_modulus", "poisson_ratio", "density"))
    G, ft = float(b["G_Ic"]), float(b["strength_normal"])
    K_Ic = math.sqrt(E * G / (1.0 - nu * nu))
    mm = lambda x: f"{float(x) * 1e3:g}"  # noqa: E731
    return f"""\
A ball, {mm(m['projectile_diameter'])} mm across, moving at {-r['v0']:g} m/s along -z, hits the middle of a free
{mm(m['length'])} x {mm(m['width'])} x {mm(m['thickness'])} mm plate (edges free: no supports, so the total
momentum is the ball's initial one throughout). The ball starts {mm(m['gap'])} mm above the plate. Both bodies
are one mesh with no node in common (`projectile_on_plate`: gmsh OCC box + sphere, or a flat-ended cylinder
with `projectile_length`); the only force between them is general contact (`[contact]`, node-to-face penalty,
frictionless). Mesh: {mm(m['element_size'])} mm elements in the plate, {mm(m['impact_element_size'])} mm within
{mm(m['refine_radius'])} mm of the impact point (two tets through the thickness there),
{mm(m['projectile_element_size'])} mm in the ball, node jitter {m['jitter']:g} (seed {m['seed']});
{r['tets']:,} tets, {r['bonds']:,} bonds.

**Material**: soda-lime float glass as EN 572-1 gives it: E = {E / 1e9:g} GPa, nu = {nu:g}, rho = {rho:g} kg/m^3.
K_Ic = {K_Ic / 1e6:.2f} MPa m^0.5 (e.g. Wiederhorn 1969, J. Am. Ceram. Soc. 52, 99: fracture surface energy
~3.9 J/m^2), so G_Ic = K_Ic^2 (1 - nu^2) / E = {G:g} J/m^2; tensile strength {ft / 1e6:g} MPa (a mean bending
strength of annealed float glass; EN 572-1's characteristic value, a 5 % fractile, is 45 MPa). Intrinsic
{b['law']} bonds, K = {b['stiffness']['multiple_of_E']:g} E / ({mm(b['stiffness']['per_length'])} mm), shear
strength {float(b['strength_shear']) / ft:g} f_t with G_IIc = {float(b['G_IIc']) / G:g} G_Ic."""


def zone_summary(rows: dict) -> str:
    """What the runs without the contact zone show, in a sentence or two."""
    nz = [rows[c.name] for c in NO_ZONE if c.name in rows]
    ok = all(r["status"] == "finished" for r in nz)
    closes = all(r["resid_max"] < 0.01 for r in nz)
    worst = max(nz, key=lambda r: r["pen_rel"])
    skin = worst["gc"]["skin_m"]
    at_skin = [r for r in nz if r["gc"]["max_penetration_m"] >= 0.99 * skin]
    with_zone = max(rows[c.name]["pen_rel"] for c in MAIN)
    text = (f"Without the zone {'every run finishes and ' if ok else ''}the ledger "
            f"{'closes' if closes else 'does not close'} (residual at most "
            f"{_pct(max(r['resid_max'] for r in nz))} of KE0): a contact that begins at depth holds no energy now. "
            f"The penetration is what the zone still prevents: at most {_pct(worst['pen_rel'])} of the tet size "
            f"({worst['short']}) against at most {_pct(with_zone)} with the zone")
    if at_skin:
        who = [r for r in at_skin if r.get("rec")]
        parts = []
        for r in who:
            ball, plate = r["ball_pen_rel"], r["plate_pen_rel"]
            parts.append(f"{r['short']}: the ball's nodes {_pct(ball)}, nodes between plate tets {_pct(plate)}")
        text += (f"; in the {' and '.join(r['short'] for r in at_skin)} run{'s' if len(at_skin) > 1 else ''} it is "
                 f"the skin ({skin * 1e3:g} mm, as deep as the contact looks), and pairs begin that deep too (the "
                 "deepest onset is the skin): nodes are found that far behind faces (behind a face a deletion "
                 "exposes, say), and a node deeper than the skin is not held at all"
                 + (f" (every {EVERY}th step: " + "; ".join(parts) + ")" if parts else ""))
    return text + "."


def collide_words(r: dict) -> str:
    if not r.get("rec") or not r["frag_pairs_max"]:
        return "or not: " + touching(r)
    snap = r["snap_fragment_pairs"]
    n = r["frag_couples_max"]
    return (f"from {_us(r['frag_pairs_first'])} on, {'one pair' if n == 1 else f'up to {n} pairs'} of fragments, seen "
            f"by the recorder every {EVERY}th step; {'at most ' + str(snap) if snap else 'none'} at the field "
            "snapshots")


def released_words(rows: list[dict]) -> str:
    """The bonds deleted with elastic energy left (``released``), in words."""
    items = [r for r in rows if r["released_n"]]
    if not items:
        return "No bond is deleted with elastic energy left (`released` is 0 in every run)."
    parts = [f"{r['short']}: {r['released_n']} bonds, {_pct(r['released_rel'])} of KE0, {r['released_in_zone']} of "
             f"them in the contact zone" for r in items]
    zs = [r for r in rows if r["zone_strength"]]
    why = ""
    if zs and all(r["released_in_zone"] == r["released_n"] for r in items):
        kdc = {}
        for r in zs:
            kdc.setdefault(Path(r["doc"]["scenario"]["name"]).name, r["K_delta_c"])
        why = (" All of them are bonds of the reinforced zone: its strength, "
               f"{zs[0]['zone_strength'] / 1e6:g} MPa, is above K delta_c ("
               + ", ".join(f"{v / 1e6:.0f} MPa in {k}" for k, v in kdc.items())
               + "), so the criterion deletes such a bond at delta_c before it is damaged, and the ledger books "
               "its elastic energy as released. The ledger closes all the same; in tension the zone holds K "
               "delta_c, not its strength (as the full scenario file says of the ball's bonds).")
    return ("Bonds deleted with elastic energy left (the ledger's `released`): " + "; ".join(parts) + "." + why)


def zone_short(rows: dict) -> str:
    nz = [rows[c.name] for c in NO_ZONE if c.name in rows]
    worst = max(nz, key=lambda r: r["pen_rel"])
    return (f"Re-checked without the zone (below): the ledger closes now (residual at most "
            f"{_pct(max(r['resid_max'] for r in nz))} of KE0), but the deepest penetration grows to "
            f"{_pct(worst['pen_rel'])} of the tet size ({worst['short']}; {_pct(rows[worst['name'].replace('_nozone', '')]['pen_rel'])} "
            "with the zone).")


def write_doc(path: Path, figures: Path, rows: dict, figs: dict, command: str, started: str, loads: tuple,
              total_s: float, made: list[str], reused: list[str]) -> None:
    full, coarse, fast = (rows[c.name] for c in MAIN)
    main_rows = [full, coarse, fast]
    nz = [rows[c.name] for c in NO_ZONE if c.name in rows]
    rel = lambda p: os.path.relpath(p, path.parent)  # noqa: E731
    L, ke = full["ledger_J"], full["ke0"]
    compute = sum(r["wall_s"] for r in rows.values())
    rec_rows = [r for r in main_rows if r.get("rec")]
    replays = [r for r in rows.values() if r.get("rec")]
    all_same = all(r["rec_same"] for r in replays)
    fd = full["doc"]
    fa, ca = full["fracture"], coarse["fracture"]
    zs = zone_state(full)
    t_end = f"{full['t_end'] * 1e6:.0f} us"
    zone_box = next(x for x in fd["bond"]["regions"] if x["name"] == ZONE)["faces"]["box"]
    if zs["main_is_largest"]:
        zone_words = (f"the reinforced zone (|x|, |y| <= {zs['half'] * 1e3:g} mm, {zs['tets']} plate tets with "
                      f"their centroid in it) is still part of the plate's largest fragment ({zs['in_largest']} of "
                      f"its tets; the others chipped off in {zs['others']} piece(s))")
    else:
        zone_words = (f"the reinforced zone (|x|, |y| <= {zs['half'] * 1e3:g} mm, {zs['tets']} plate tets with "
                      f"their centroid in it) is punched out: {zs['main']} of its tets in one piece of "
                      f"{zs['main_size']} tets, the others in {zs['others']} piece(s)")
    lost = [r["lost_rel"] for r in main_rows]
    lost_words = ("no energy was lost (`energy_lost_J` = 0)" if max(lost) == 0.0 else
                  "the energy lost " + ", ".join(f"{x:.2g}" for x in lost) + " of KE0 (full, coarse, 40 m/s)")
    text = f"""\
# Projectile impact: a glass ball on a glass plate

Generated by `{command}` on {started}; do not edit by hand (every number below is read from the runs that
command makes, or reuses with `--reuse`).

Machine: {machine()}; 1 numba thread (NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'unset')}); gdem
{gf.__version__}, commit {git_version()}. Load average (1 / 5 / 15 min) {loads[0]} at the start, {loads[1]} at the
end (another job shared the machine's cores when it is above about 1). Runs made by this command:
{', '.join(made) or 'none'}{f"; reused: {', '.join(reused)} ({made_when([full['folder'].parent / n for n in reused])})" if reused else ''}.
The runs' wall times (without the recorders' replays) add up to {compute / 60:.1f} min; the command took
{total_s / 60:.1f} min.

Issue 15, item 5: a projectile with an initial velocity hits a plate; contact, cracking, fragments, the energy
ledger. Files: the generator `projectile_on_plate` (`gdem_fracture/mesh/projectile.py`), the fragment analysis
(`gdem_fracture/analysis/fragments.py`), `scenarios/{FULL}` (the scene), `scenarios/{COARSE}` (its test
version), `tests/test_projectile_impact.py`, and this study, `benchmarks/projectile_study.py`.

## The scene

{scene_text(full)}

Two modelling choices, both `[[bond.regions]]`:

* **The ball stays whole**: its bonds are 10 x stronger and 100 x tougher (a toughened glass ball with the
  glass's E, nu and rho: `[[bodies]]` could give it another material, not used here). Its rebound velocity is
  then a measurement.
* **The contact zone of the plate (|x|, |y| <= {zone_box['max'][0] * 1e3:g} mm, named `{ZONE}`) is as strong
  as the ball.** A coarse tet mesh cannot resolve the Hertzian ring and cone cracks that start under a ball in
  glass; with the zone the cracks start at its edge and run outwards from the plate's bending. Without it, the
  tets crushed under the ball expose new faces while ball nodes press on them. Before general contact had a
  pair history those contacts began at depth with energy (most runs tried above 10 m/s ended with a residual
  above 1 % of KE0, many of them unstable). {zone_short(rows) if nz else ''}

Failure: `{fd['failure']['criterion']}`, delta_c = {float(fd['failure']['delta_c']) * 1e6:g} um (every mode's
final opening is smaller, so a deleted bond is fully damaged and leaves no elastic energy); a bond fully
damaged in shear while compressed is not deleted, it slides and carries compression. `[failure] contact =
true`. Contact: k_c = {fd['contact']['penalty']['multiple_of_E']:g} E /
({fd['contact']['penalty']['per_length'] * 1e3:g} mm), skin {fd['contact']['skin'] * 1e3:g} mm (about
{full['gc']['skin_m'] / full['gc']['max_penetration_m']:.0f} x the full run's deepest penetration).

## Measured

One thread, each run `gdem_fracture.Simulation.from_toml(scenario, sets).run(out=...)` in one process (the
same scene as `gdem run`): {'; '.join(f"{r['label']}: `{r['command']}`" for r in main_rows)}.

{main_table(main_rows)}

* Where the numbers come from: summary.json (tets, steps, wall time, `initial_kinetic_J`, `general_contact`:
  `max_penetration_rel`, `max_onset_depth_m`, `energy_lost_J` (each kept over every step),
  `pair_list_builds`; the deletion log), results.h5 (the ledger residual `balance_residual` and the total momentum at every output step, every
  {fd['time']['output_interval'] * 1e6:g} us), the field snapshots (every {fd['output']['field_interval'] * 1e6:g}
  us, {full['n_snaps']} of them) through `analysis.fragments.state_from_run` with each snapshot's index
  (fragments, the ball's velocity, fragments touching, deleted faces in contact at the end), and "every
  {EVERY}th step": a second run of each scene with two recorders, `FragmentRecorder` (the test's
  recorder: `fragment_state` at every {EVERY}th force evaluation, the largest value of each count between
  output steps) and `ContactWorkRecorder` (every force evaluation). The recorders
  {"changed nothing: each replay's ledger series and contact summary equal its plain run's bit for bit" if all_same else "CHANGED the runs: a replay's ledger series differ from its plain run's"};
  they slow the runs down ({', '.join(f"{r['rec_wall_s']:.0f} s" for r in rec_rows)} for the three), so the
  wall times are the plain runs'.
* The ledger (`balance_residual`): kinetic + strain + bonds + dissipated + contact against the initial kinetic
  energy; at the end of the full run {_pct(L['kinetic'] / ke)} of KE0 is kinetic, {_pct(L['tet_strain'] / ke)}
  strain, {_pct(L['dissipated'] / ke)} dissipated by the bonds, {_pct(L['bond'] / ke)} bond energy (the deleted
  faces' compression contact included), {_pct(L['contact'] / ke)} general contact, {_pct(L['released'] / ke)}
  released.
* The ball's momentum change equals the impulse the general contact gave it to
  {', '.join(f"{r['impulse_err']:.1e}" for r in rec_rows)} of its initial momentum (the three runs; `ContactWorkRecorder`:
  the contact kernel's forces on the ball's nodes, integrated as the velocity-Verlet kicks do).
* General contact's own energy: `ContactWorkRecorder` also integrates the work of the contact's forces on all nodes
  (trapezoidal rule, the rule of the kicks); that work plus the change of the contact's ledger energy (its
  pairs' potential plus `energy_lost_J`) stays within {max(r['gc_mismatch'] for r in rec_rows):.1e} of KE0
  (the table's row): the contact's forces are the gradient of its energy, within the step's rounding.
* Fragments: connected components of the tets over the bonds in place (`fragments.fragment_labels`,
  scipy.sparse.csgraph); "touching never-bonded fragments": a node of one plate fragment behind a surface
  triangle of another one as the contact kernel tests it (`fragments.contact_pairs` on the engine's broad-phase
  candidates; the kernel never pairs tets that share a mesh vertex, so such tets were never bonded: the
  recorder saw {max(r['frag_bonded_max'] for r in rec_rows)} pairs between tets once bonded); "deleted faces in
  contact": a deleted bond between two fragments whose partner nodes are behind the owner face (the bond law's
  own compression contact holds them). The recorder's reading of the kernel agreed with the kernel's own count
  of penetrating nodes at {'every' if max(r['mismatch_kernel'] for r in rec_rows) == 0 else 'NOT every'}
  evaluation read.
* Crack analytics (summary.json `fracture`) are written but mean little here: {fa.get('n_cracks', 0)} crack(s)
  from {fa.get('n_failed_faces', 0):,} faces (coarse: {ca.get('n_cracks', 0)} from {ca.get('n_failed_faces', 0):,});
  their "tip speeds" are those of fragmenting, not of a running crack.

Post-processing of a run folder (the numbers of the table's fragment rows):

```python
import gdem_fracture as gf
from gdem_fracture.analysis.fragments import state_from_run
system = gf.Simulation.from_toml("scenarios/{FULL}").build().system
s = state_from_run(system, "/tmp/projectile")   # the last field snapshot and the deletion log
print(s["plate_fragments"], s["fragment_pairs"], s["projectile_velocity_m_s"])
```

`state_from_run` takes the bonds deleted up to the snapshot out of the system it is given: for another
snapshot build a fresh system, or put back its `active`, `contact` and `assembly.face_table.coef` (this script
does that).

![the fragments at {t_end}, from above]({rel(figs['top'])})

![the fragments and the ball at {t_end}]({rel(figs['iso'])})

(The full run at {t_end}, {full['last']['plate_fragments']} plate fragments: one colour per fragment, the largest
blue, the ball light blue-green (left out of the view from above), displacements x {SCALE:g}; gold: the faces
of deleted bonds. At {t_end} {zone_words}.) ParaView: `fields.xdmf` of the run folder (every
{fd['output']['field_interval'] * 1e6:g} us).

## Fragments colliding: the ledger closes

At 40 m/s plate fragments that were never bonded collide ({collide_words(fast)}), and the ledger closes: the
largest residual is {_pct(fast['resid_max'])} of KE0 (at {_us(fast['resid_t'])}). Before the changes below it was
21 % of KE0, jumping at the first fragment collision, and 1.11 % with the pair history alone, before the
normal's term (both measured before this study; `test_ledger_closes_while_fragments_collide` now holds it
below 1 %):

* **General contact has a pair history** (`gdem_fracture/contact.py`, `kernels/contact.py`): a pair remembers
  the gap it began at, so a contact first seen at depth (a node that crossed a face within the step, a node
  whose normal test flips, a face exposed behind a node by a deletion, a node back inside the skin) begins with
  zero energy; a node that slides onto a neighbouring face keeps its penetration or less, and the potential a
  switch or an end drops is counted as lost (`energy_lost_J`, part of the ledger's contact row). In these runs
  the deepest onset is {_pct(fast['onset_rel'])} of the tet size at 40 m/s ({_pct(coarse['onset_rel'])} and
  {_pct(full['onset_rel'])} at 20 m/s, coarse and full) and {lost_words}.
* **The compression contact of deleted bond faces** (the bond law's, `[failure] contact = true`) pushes by the
  whole gradient of its energy, the term through the faces' turning normal included.
* **Released energy is no longer counted twice**: a bond deleted in compression no longer books as `released`
  the energy its faces' contact takes over (this was an issue with `damage_reaches_one`; the scenes use
  `critical_normal_opening`).

{released_words(main_rows)}

What remains, {_pct(fast['resid_max'])} of KE0 at 40 m/s ({_pct(coarse['resid_max'])} and
{_pct(full['resid_max'])} at 20 m/s, coarse and full), is hardly general contact's: its work against its
energy is {fast['gc_mismatch']:.1e} of KE0 at 40 m/s (`ContactWorkRecorder`, measured here). The rest is in the bonds'
forces (the bond law and the compression contact of the deleted faces, one kernel). Of that, the bond law's
own forces account for about 0.36 % of KE0 at 40 m/s: in the rotating mid-surface frame they are not the exact
gradient of its energy when fragments turn. That number was measured separately, not by this script (coarse
scene at 40 m/s with `--set failure.contact=false`: the trapezoidal work of the internal forces against the
change of the stored + dissipated energies); the remainder is not split further here.

## Without the reinforced contact zone

The three scenes again without the `{ZONE}` region (a copy of each scenario without that `[[bond.regions]]`
block, in `WORK/scenarios/`), with the recorders' replay; in brackets the same number with the zone, from the
table above:

{nozone_table(nz, rows) if nz else '(not run)'}

{zone_summary(rows) if nz else ''}

## Tests

`tests/test_projectile_impact.py` (coarse runs at 20 and 40 m/s and a short 40 m/s one stopped and resumed,
on one thread): the generator (two bodies, no shared node, groups, jitter and seed, cylinder, cache), and on
the coarse scene at 20 m/s: the ledger below 1 % of KE0, total momentum constant, the ball reaching the plate
and stopped by contact with its momentum change equal to the contact impulse, penetration below 1 % of the tet
size, only plate bonds breaking, >= 10 plate fragments (>= 5 of two tets or more), the fragment count read back
from the run folder equal to the in-run count. At 40 m/s: fragments that were never bonded touch (the pair is
never between tets that shared a vertex), and the ledger closes while they collide
(`test_ledger_closes_while_fragments_collide`: below 1 % of KE0; the pairs that began deep held no energy); a
run stopped while the ball presses on the plate and bonds break, then resumed, gives the uninterrupted results
bit for bit (`test_resume_mid_collision_is_bitwise`: the pair history is in the checkpoint). One strict xfail
remains: at 20 m/s no two plate fragments that were never bonded touch within {t_end}
(`test_fragments_collide`).

## What is not covered

* **The bonds' energy when fragments turn** (above): the bond law's forces are not the exact gradient of its
  energy in a turning frame; about 0.36 % of KE0 of the {_pct(fast['resid_max'])} left at 40 m/s (measured
  separately).
* Finer plates: runs on finer plates before the pair history (12k tets, 1.5 mm, 6 mm thick: unstable at 20, 30
  and 50 m/s; 2 mm elements through 6 mm: unstable at 20 and 40 m/s) are not re-run here.
* A steel ball (`[[bodies]]`, docs/method.md) and friction (`[contact] friction`, Coulomb) exist in the engine
  but are not run here: the scene is a glass ball, frictionless.
* Edge-to-edge contact, rate effects, and the Hertzian cone
  cracks under the ball (left out by the reinforced zone). The plate's supports: the edges are free (a held rim
  would need the reaction impulse integrated step by step).
* Mesh convergence and seeds: one mesh (seed {fd['mesh']['seed']}) per scene; the runs are chaotic (before the
  pair history a change of the last bit of one force sum gave 0.9 % instead of 21 % at 40 m/s).
"""
    path.write_text(unwrap(text))


# ============================================================================ main
def doc_args(argv: list[str]) -> list[str]:
    """The command's arguments as the doc names them: without --work/--doc/--figures DIR, --reuse, --no-write."""
    return _doc_args(argv, ("--work", "--doc", "--figures"), ("--reuse", "--no-write"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/projectile-study"), help="folder for the run folders")
    ap.add_argument("--reuse", action="store_true", help="skip runs whose folder holds a finished summary.json")
    ap.add_argument("--no-write", action="store_true", help="print the numbers only: no doc, no figures")
    ap.add_argument("--doc", type=Path, default=DOC, help=f"the markdown file (default {DOC.relative_to(ROOT)})")
    ap.add_argument("--figures", type=Path, default=None,
                    help="folder for the figures (default figures/projectile beside the doc)")
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    command = "python benchmarks/projectile_study.py" + "".join(
        f" {shlex.quote(a)}" for a in doc_args(sys.argv[1:] if argv is None else list(argv)))
    started = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    load0, t0 = load_average(), time.perf_counter()
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    made, reused, warm = [], [], False
    for case in CASES:
        if args.reuse and finished(work / case.name, case):
            print(f"reusing {case.name}: {work / case.name}", file=sys.stderr, flush=True)
            reused.append(case.name)
            continue
        if not warm:
            print(f"warm-up: {warm_up():.1f} s", file=sys.stderr, flush=True)
            warm = True
        print(f"running {case.name}: {case.command()}", file=sys.stderr, flush=True)
        run_case(case, work)
        made.append(case.name)
    rows = {}
    for case in CASES:
        if case.recorders:
            continue
        rows[case.name] = measure(case, work, with_snapshots=not case.no_zone)
    print(plain(list(rows.values())))
    print(main_table([rows[c.name] for c in MAIN]))
    if not args.no_write:
        figures = args.figures or (args.doc.parent / "figures" / "projectile")
        figs = render(rows["full"], figures)
        total = time.perf_counter() - t0
        write_doc(args.doc, figures, rows, figs, command, started, (load0, load_average()), total, made, reused)
        print(f"written: {args.doc} and {len(figs)} figures in {figures}")
    print(f"total {(time.perf_counter() - t0) / 60:.1f} min; load average {load0} at the start, "
          f"{load_average()} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
