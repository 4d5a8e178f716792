"""The Kalthoff-Winkler study (issue 15): the edge-notched steel plate struck at 16.5 m/s on three
mesh seeds, without node jitter, coarse and finer, written to docs/dynamic-fracture.md with its
figures in docs/figures/dynamic/.

    python benchmarks/dynamic_fracture_study.py                              # every run (~26 min on one core), writes the doc
    python benchmarks/dynamic_fracture_study.py --work /tmp/kw --reuse       # the doc again from finished run folders (~10 s)
    python benchmarks/dynamic_fracture_study.py --only coarse --no-write     # the coarse run only (~20 s), doc untouched

Cost on one thread (measured 2026-12-24 on this 2-core machine, the other core busy):
scenarios/kalthoff_winkler.toml ~265 s a seed (75k tets, ~6500 steps; three seeds), the
``mesh.jitter = 0`` run ~190 s (71k tets, 5130 steps), the finer 1.2 mm plate ~535 s (118k tets,
8730 steps), the coarse scenario ~15 s: 25.8 min in all with the warm-up, the analytics' refits
and the figures (~10 s), one run at a time. Disk: ~1 GB of run folders under --work.

Runs (``--only`` a comma-separated subset of the names):

* ``seed0``, ``seed1``, ``seed2``: ``scenarios/kalthoff_winkler.toml --set mesh.seed=N`` (the
  measurement: 1.5 mm elements, node jitter 0.25);
* ``jitter0``: the same with ``--set mesh.jitter=0`` (the generator's plain 2-D Delaunay mesh,
  the same mesh for every seed);
* ``coarse``: ``scenarios/kalthoff_winkler_coarse.toml`` (4 mm, 1 GPa: the test suite's smoke run);
* ``fine``: the full scenario at ``--fine-size`` (default 1.2 mm) elements, slab thickness and
  bond stiffness length (``mesh.element_size``, ``mesh.thickness``, ``bond.stiffness.per_length``).

Each run is ``gdem_fracture.Simulation.from_toml(SCENARIO, SETS).run(out=WORK/NAME)`` in this
process on one numba thread (NUMBA_NUM_THREADS=1 is set when unset), one after the other, after
one warm-up of the coarse scene to 5 output intervals (kernels compiled or loaded from numba's
cache; compile cost excluded). ``--work DIR`` keeps the run folders (default: a temporary folder,
removed at the end); ``--reuse`` skips a run whose folder holds a finished summary.json of the same
scenario and overrides. ``--no-write`` prints the tables only; ``--doc PATH`` writes elsewhere
(the figures still go to docs/figures/dynamic/ beside the default doc, or ``--figures DIR``).

What is read from each run folder: summary.json (tets, steps, wall time, the ledger residual
``energy_balance_error``, ``fracture.crack_analytics``: angles, tip speeds, the Rayleigh speed),
crack_analytics.json (tip speed series), results.h5 (the failure log and the mesh: the crack
maps, the all-faces and near-tip refits with ``gdem_fracture.analysis.cracks``, the mesh's edge
statistics), and its crack_map.png / crack_speed.png (copied).
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported

import numba  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import gdem_fracture as gf  # noqa: E402
from gdem_fracture.analysis.cracks import analyse, cluster_faces, fit_direction, read_failure_log  # noqa: E402
from error_vs_time import doc_args as _doc_args, git_version, load_average, machine  # noqa: E402

DOC = ROOT / "docs" / "dynamic-fracture.md"
FIGURES = ROOT / "docs" / "figures" / "dynamic"
FULL, COARSE = "kalthoff_winkler.toml", "kalthoff_winkler_coarse.toml"
#: the experiment (Kalthoff & Winkler 1987, Kalthoff 2000) and the issue's acceptance band (deg)
ANGLE_REF, ANGLE_TOL = 70.0, 5.0
#: the range numerical studies report (XFEM, cohesive FEM, peridynamics, phase field), deg
NUMERICAL_RANGE = (58.0, 70.0)
#: a crack is a notch's when it starts within this distance of the notch tip's centre (m)
NOTCH_TIP_RADIUS = 0.008
#: the near-tip refit: the direction over this distance from the initiation point (m)
NEAR_TIP_FIT = 0.02
#: the mesh statistics' crack region (m): x between these, |y| above the notches' outer flanks
REGION_X, REGION_ABS_Y = (0.045, 0.095), 0.03
NOTCHES = {"upper": +1, "lower": -1}


@dataclasses.dataclass(frozen=True)
class Case:
    name: str      # the run folder's name and --only key
    label: str     # for the tables and figures
    scenario: str  # file in scenarios/
    sets: dict = dataclasses.field(default_factory=dict)

    def command(self) -> str:
        return " ".join([f"gdem run scenarios/{self.scenario}", *(f"--set {k}={v:g}" for k, v in self.sets.items())])


def cases(fine_size: float) -> list[Case]:
    """Every run of the study, in the order they are made."""
    h = float(fine_size)
    return [Case("coarse", "coarse (4 mm)", COARSE),
            *(Case(f"seed{s}", f"seed {s}", FULL, {"mesh.seed": s}) for s in (0, 1, 2)),
            Case("jitter0", "jitter 0", FULL, {"mesh.jitter": 0.0}),
            Case("fine", f"fine ({h * 1e3:g} mm)", FULL,
                 {"mesh.element_size": h, "mesh.thickness": h, "bond.stiffness.per_length": h})]


# ============================================================================ running
def finished_summary(folder: Path, case: Case) -> dict | None:
    """The summary of a finished run of ``case`` in ``folder``, else None."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
        stamp = json.loads((folder / "study_case.json").read_text())
    except (OSError, ValueError):
        return None
    same = stamp == {"scenario": case.scenario, "sets": case.sets}
    return summary if same and summary.get("status") == "finished" else None


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels: the coarse scene to 5 output intervals."""
    t0 = time.perf_counter()
    sim = gf.Simulation.from_toml(ROOT / "scenarios" / COARSE, {"output.plots": False})
    with tempfile.TemporaryDirectory(prefix="gdem-warm-") as tmp:
        sim.run(t_end=5 * sim.scene.time.output_interval, out=Path(tmp) / "warm", progress=False)
    return time.perf_counter() - t0


def run_case(case: Case, folder: Path) -> dict:
    """One run into ``folder`` (its report lines in run.log); its summary."""
    sim = gf.Simulation.from_toml(ROOT / "scenarios" / case.scenario, dict(case.sets))
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder.parent / f"{folder.name}.log", "w") as logf:
        def log(*parts):
            line = " ".join(str(p) for p in parts)
            logf.write(line + "\n")
            logf.flush()
            print(f"    {line}", file=sys.stderr, flush=True)
        res = sim.run(out=folder, progress=False, log=log, overwrite=True)
    (folder / "study_case.json").write_text(json.dumps({"scenario": case.scenario, "sets": case.sets}) + "\n")
    return res.summary


# ============================================================================ reading one run
def made_when(folders: list[Path]) -> str:
    """When and by what the runs in ``folders`` were made (results.h5's ``created`` and
    ``command_line`` attributes; the end: created + the summary's wall time)."""
    import h5py

    start, end, commands = [], [], set()
    for folder in folders:
        with h5py.File(folder / "results.h5", "r", locking=False) as f:
            t0 = datetime.datetime.fromisoformat(str(f.attrs["created"]))
            commands.add(str(f.attrs.get("command_line", "?")))
        wall = json.loads((folder / "summary.json").read_text())["wall_time_s"]
        start.append(t0)
        end.append(t0 + datetime.timedelta(seconds=wall))
    fmt = "%Y-%m-%d %H:%M %Z"
    return (f"made {min(start).strftime(fmt)} to {max(end).strftime(fmt)} by "
            + ", ".join(f"`{c}`" for c in sorted(commands)))


def scenario_doc(folder: Path) -> dict:
    return json.loads((folder / "scenario.json").read_text())["document"]


def notch_cracks(block: dict, mesh_doc: dict) -> tuple[dict, list]:
    """({"upper": crack, "lower": crack} (None where none started at that tip), the other cracks):
    per notch the earliest crack of the analytics starting within NOTCH_TIP_RADIUS of its tip."""
    a, s2 = float(mesh_doc["notch_length"]), 0.5 * float(mesh_doc["notch_spacing"])
    found = {k: None for k in NOTCHES}
    for c in sorted(block["cracks"], key=lambda c: c["initiation_time_s"]):
        x, y = c["initiation_point_m"][:2]
        for k, sign in NOTCHES.items():
            if found[k] is None and math.hypot(x - a, y - sign * s2) <= NOTCH_TIP_RADIUS:
                found[k] = c
    ids = {c["id"] for c in found.values() if c is not None}
    return found, [c for c in block["cracks"] if c["id"] not in ids]


def refits(folder: Path, block: dict, ids: list[int]) -> dict:
    """Per crack id: the angle fitted through all its faces (the analytics' own fit since issue 15's
    coalescence fix: a check) and the analytics' angle over the first NEAR_TIP_FIT of the crack, both
    to the notch direction (+x)."""
    flog, doc = read_failure_log(folder)
    method = block["method"]
    label = cluster_faces(flog.xyz, flog.time, flog.face_size, method["link_factor"], method["link_time_s"])
    near, _ = analyse(flog, plane="xy", notch_direction=(1.0, 0.0, 0.0), fit_length=NEAR_TIP_FIT,
                      link_factor=method["link_factor"], link_time=method["link_time_s"],
                      min_faces=method["min_crack_faces"], material=doc.get("material"))
    near_by_id = {c["id"]: c for c in near["cracks"]}
    by_id = {c["id"]: c for c in block["cracks"]}
    out = {}
    for i in ids:
        q = flog.xyz[label == i, :2]
        q0 = np.asarray(by_id[i]["initiation_point_m"][:2])
        d, n_fit, rms = fit_direction(q, q0, math.inf)
        out[i] = {"all_faces_angle_deg": math.degrees(math.atan2(d[1], d[0])), "all_faces": int(n_fit),
                  "all_faces_rms_m": rms,
                  "near_tip_angle_deg": near_by_id[i]["angle_to_notch_deg"] if i in near_by_id else math.nan}
    return out


def front_edges(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m, 2) node pairs of the mesh's edges on its z = min face (the plate's in-plane triangulation)."""
    e = np.concatenate([tets[:, [i, j]] for i, j in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))])
    z0 = points[:, 2].min()
    on = np.abs(points[:, 2] - z0) <= 1e-9 * max(1.0, float(np.ptp(points[:, 2])))
    e = e[on[e[:, 0]] & on[e[:, 1]]]
    return np.unique(np.sort(e, axis=1), axis=0)


def mesh_statistics(folder: Path) -> dict:
    """In the crack region (REGION_X, |y| > REGION_ABS_Y) of the plate's front triangulation: the
    smallest and largest share of the in-plane edge directions per 15 deg bin, and the share of
    nodes with 6 edges (a regular lattice has 6 everywhere)."""
    import h5py

    with h5py.File(folder / "results.h5", "r", locking=False) as f:
        P, T = f["mesh/points"][...], f["mesh/tets"][...]
    e = front_edges(P, T)
    d, c = P[e[:, 1]] - P[e[:, 0]], 0.5 * (P[e[:, 1]] + P[e[:, 0]])
    sel = (c[:, 0] > REGION_X[0]) & (c[:, 0] < REGION_X[1]) & (np.abs(c[:, 1]) > REGION_ABS_Y)
    ang = np.degrees(np.arctan2(d[sel, 1], d[sel, 0])) % 180.0
    share = 100.0 * np.histogram(ang, bins=12, range=(0.0, 180.0))[0] / max(sel.sum(), 1)
    valence = np.bincount(e.ravel(), minlength=len(P))
    inner = (P[:, 0] > REGION_X[0]) & (P[:, 0] < REGION_X[1]) & (np.abs(P[:, 1]) > REGION_ABS_Y + 0.002) \
        & (np.abs(P[:, 1]) < 0.5 * np.ptp(P[:, 1]) - 0.002) & (valence > 0)
    return {"edge_share_min_pct": float(share.min()), "edge_share_max_pct": float(share.max()),
            "valence6_pct": float(100.0 * np.mean(valence[inner] == 6)), "region_edges": int(sel.sum())}


def measure(case: Case, folder: Path) -> dict:
    """A row of the tables: the run's numbers and its notch cracks."""
    s = json.loads((folder / "summary.json").read_text())
    doc = scenario_doc(folder)
    block = (s.get("fracture") or {}).get("crack_analytics") or {}
    row = {"name": case.name, "label": case.label, "command": case.command(), "folder": str(folder),
           "tets": s["n_tets"], "bonds": s["n_bonds"], "steps": s["n_steps"], "dt": s["dt"],
           "wall_s": s["wall_time_s"], "loop_s": s["loop_time_s"], "ledger": s["energy_balance_error"],
           "ledger_J": s["energy_ledger_J"], "n_deleted": s.get("n_bonds_deleted") or 0,
           "mesh": doc["mesh"], "bond": doc["bond"], "doc": doc, "block": block,
           "c_R": block.get("rayleigh_speed_m_s", math.nan)}
    if block.get("cracks"):
        notch, others = notch_cracks(block, doc["mesh"])
        ids = [c["id"] for c in notch.values() if c is not None]
        row.update(notch=notch, others=others, refit=refits(folder, block, ids))
    else:
        row.update(notch={k: None for k in NOTCHES}, others=[], refit={})
    row["mesh_stats"] = mesh_statistics(folder)
    for k, sign in NOTCHES.items():
        c = notch[k]
        row[f"angle_{k}"] = c["angle_to_notch_deg"] if c else math.nan
        row[f"error_{k}"] = abs(sign * c["angle_to_notch_deg"] - ANGLE_REF) if c else math.nan
        row[f"speed_{k}"] = c["speed_max_over_rayleigh"] if c else math.nan
    row["error_max"] = max(row["error_upper"], row["error_lower"])
    row["speed_notch_max"] = max(row["speed_upper"], row["speed_lower"])
    row["speed_all_max"] = float(block.get("crack_speed_max_over_rayleigh", math.nan))
    row["angles_pass"] = bool(row["error_max"] <= ANGLE_TOL)
    return row


def slab_softening(case: Case) -> float:
    """E_eff / E of the case's slab by the S formula (gdem_fracture.plausibility.bond_softening): the
    bonds' compliance in series with the tets'."""
    from gdem_fracture.plausibility import bond_softening

    sim = gf.Simulation.from_toml(ROOT / "scenarios" / case.scenario, dict(case.sets))
    return float(bond_softening(sim.build().system)[0])


def speed_series(folder: Path, crack_id: int) -> tuple[np.ndarray, np.ndarray]:
    """(time s, tip speed m/s) of one crack from crack_analytics.json."""
    full = json.loads((folder / "crack_analytics.json").read_text())
    ser = next(c for c in full["series"] if c["id"] == crack_id)
    return np.asarray(ser["speed"]["time_s"], float), np.asarray(ser["speed"]["speed_m_s"], float)


# ============================================================================ numbers as text
def _f(x, fmt: str = ".1f", none: str = "n/a") -> str:
    return none if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _angles(row: dict, key: str = "angle") -> str:
    return f"{_f(row.get(f'{key}_upper'), '+.1f')} / {_f(row.get(f'{key}_lower'), '+.1f')}"


def _table(header: tuple, rows: list[tuple]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(lines)


def seed_table(rows: list[dict]) -> str:
    """The measurement: one line per mesh seed of the full scenario."""
    head = ("seed", "tets", "steps", "wall (s)", "crack angle upper / lower (deg)",
            "max tip speed / c_R (upper / lower; all cracks)", "ledger residual", f"{ANGLE_REF:g} +- {ANGLE_TOL:g} deg")
    body = [(r["mesh"]["seed"], f"{r['tets']:,}", f"{r['steps']:,}", f"{r['wall_s']:.0f}", _angles(r),
             f"{_f(r['speed_upper'], '.2f')} / {_f(r['speed_lower'], '.2f')}; {_f(r['speed_all_max'], '.2f')}",
             f"{r['ledger']:.1e}", "pass" if r["angles_pass"] else f"fail ({_f(r['error_max'])} deg off)")
            for r in rows]
    return _table(head, body)


def crack_table(rows: list[dict]) -> str:
    """The notch cracks of every run, read more ways: faces, start, the refits, the other cracks."""
    head = ("run", "faces grown / in the crack (upper; lower)", "start (us; upper / lower)",
            "angle, all faces (deg)", f"angle, first {NEAR_TIP_FIT * 1e3:g} mm (deg)", "length (mm; upper / lower)",
            "other cracks (start x, y in mm; at us)")
    body = []
    for r in rows:
        faces, start, allf, near, length = [], [], [], [], []
        for k in NOTCHES:
            c = r["notch"][k]
            if c is None:
                faces.append("-")
                start.append("-")
                allf.append("n/a")
                near.append("n/a")
                length.append("-")
                continue
            fit = r["refit"][c["id"]]
            faces.append(f"{c['n_grown_faces']} / {c['n_faces']}")
            start.append(f"{c['initiation_time_s'] * 1e6:.1f}")
            allf.append(f"{fit['all_faces_angle_deg']:+.1f}")
            near.append(f"{fit['near_tip_angle_deg']:+.1f}")
            length.append(f"{c['length_final_m'] * 1e3:.0f}")
        others = "; ".join(f"({c['initiation_point_m'][0] * 1e3:.0f}, {c['initiation_point_m'][1] * 1e3:+.0f}) at "
                           f"{c['initiation_time_s'] * 1e6:.0f}" for c in r["others"]) or "none"
        body.append((r["label"], "; ".join(faces), " / ".join(start), " / ".join(allf), " / ".join(near),
                     " / ".join(length), f"{len(r['others'])}: {others}" if r["others"] else "none"))
    return _table(head, body)


def spread(rows: list[dict]) -> dict:
    """The angles' spread over the seeds: per notch and the six together (magnitudes)."""
    out = {}
    for k, sign in NOTCHES.items():
        a = np.array([sign * r[f"angle_{k}"] for r in rows], float)
        out[k] = {"min": a.min(), "max": a.max(), "range": np.ptp(a), "mean": a.mean(), "std": a.std(ddof=1)}
    a = np.array([sign * r[f"angle_{k}"] for r in rows for k, sign in NOTCHES.items()], float)
    out["all"] = {"min": a.min(), "max": a.max(), "range": np.ptp(a), "mean": a.mean(), "std": a.std(ddof=1)}
    return out


def spread_all_faces(rows: list[dict]) -> dict:
    a = np.array([sign * r["refit"][r["notch"][k]["id"]]["all_faces_angle_deg"] for r in rows
                  for k, sign in NOTCHES.items() if r["notch"][k] is not None], float)
    return {"min": a.min(), "max": a.max(), "mean": a.mean(), "std": a.std(ddof=1) if a.size > 1 else math.nan,
            "pass": int(sum(abs(x - ANGLE_REF) <= ANGLE_TOL for x in a)), "n": int(a.size)}


def error_table(rows: list[dict]) -> str:
    """Error against wall time: the angle error of each resolution (and of every seed)."""
    head = ("run", "element size (mm)", "tets", "steps", "wall (s)", "angles upper / lower (deg)",
            f"abs(angle) - {ANGLE_REF:g}, upper / lower (deg)", "larger error (deg)")
    body = [(r["label"], f"{r['mesh']['element_size'] * 1e3:g}", f"{r['tets']:,}", f"{r['steps']:,}",
             f"{r['wall_s']:.0f}", _angles(r),
             f"{_f(sign_err(r, 'upper'), '+.1f')} / {_f(sign_err(r, 'lower'), '+.1f')}", _f(r.get("error_max")))
            for r in rows]
    return _table(head, body)


def sign_err(row: dict, k: str) -> float:
    """|angle| - 70 for notch k (signed: negative = steeper towards the notch direction)."""
    return NOTCHES[k] * row.get(f"angle_{k}", math.nan) - ANGLE_REF


def plain(rows: list[dict]) -> str:
    """For the terminal."""
    lines = []
    for r in rows:
        lines.append(f"{r['label']:>14}: {r['tets']:>7,} tets {r['steps']:>6,} steps {r['wall_s']:6.0f} s wall; "
                     f"angles {_angles(r)} deg; tip speed {_f(r.get('speed_notch_max'), '.2f')} c_R "
                     f"(all cracks {_f(r.get('speed_all_max'), '.2f')}); ledger {r['ledger']:.1e}; "
                     f"{len(r['others'])} other crack(s)")
    return "\n".join(lines)


# ============================================================================ figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    _plt().close(fig)
    return path


def _outline(ax, mesh_doc: dict) -> None:
    """The plate, its notches and the impacted segment (mm)."""
    L, W2 = mesh_doc["length"] * 1e3, 0.5 * mesh_doc["width"] * 1e3
    a, w2, s2 = mesh_doc["notch_length"] * 1e3, 0.5 * mesh_doc["notch_width"] * 1e3, 0.5 * mesh_doc["notch_spacing"] * 1e3
    ax.plot([0, L, L, 0, 0], [-W2, -W2, W2, W2, -W2], "k-", lw=0.8)
    for yc in (s2, -s2):
        ax.fill([0, a, a, 0], [yc - w2, yc - w2, yc + w2, yc + w2], color="0.4", lw=0)
    ax.plot([0, 0], [-s2 + w2, s2 - w2], "-", color="crimson", lw=3, solid_capstyle="butt")


def plot_crack_maps(rows: list[dict], path: Path) -> Path:
    """The failed faces of each run in the plate's plane, coloured by failure time, with the notch
    cracks' fitted directions and the 70 deg reference from each tip."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(rows), figsize=(3.9 * len(rows), 4.9), squeeze=False)
    t_end = max(float(r["doc"]["time"]["end"]) for r in rows)
    sc = None
    for ax, r in zip(axes[0], rows):
        flog, _ = read_failure_log(Path(r["folder"]))
        _outline(ax, r["mesh"])
        if flog is not None:
            order = np.argsort(flog.time, kind="stable")
            sc = ax.scatter(flog.xyz[order, 0] * 1e3, flog.xyz[order, 1] * 1e3, c=flog.time[order] * 1e6, s=3,
                            lw=0, cmap="viridis", vmin=0.0, vmax=t_end * 1e6)
        for k, sign in NOTCHES.items():
            c = r["notch"][k]
            p0 = np.array([r["mesh"]["notch_length"], sign * 0.5 * r["mesh"]["notch_spacing"]]) * 1e3
            ref = np.radians(sign * ANGLE_REF)
            ln = 75.0
            ax.plot([p0[0], p0[0] + ln * math.cos(ref)], [p0[1], p0[1] + ln * math.sin(ref)], ":", color="0.3", lw=1)
            if c is None:
                continue
            q0 = np.asarray(c["initiation_point_m"][:2]) * 1e3
            d = np.asarray(c["direction"][:2])
            q1 = q0 + c["length_final_m"] * 1e3 * d
            ax.plot([q0[0], q1[0]], [q0[1], q1[1]], "-", color="crimson", lw=1.2)
            ax.text(q1[0], q1[1], f"{c['angle_to_notch_deg']:+.1f}", color="crimson", fontsize="small",
                    ha="center", va="bottom" if sign > 0 else "top")
        ax.set_title(f"{r['label']}: {r['tets']:,} tets", fontsize="small")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_xlim(-5, r["mesh"]["length"] * 1e3 + 5)
        ax.set_ylim(-0.5 * r["mesh"]["width"] * 1e3 - 5, 0.5 * r["mesh"]["width"] * 1e3 + 5)
    axes[0][0].set_ylabel("y (mm)")
    if sc is not None:
        fig.colorbar(sc, ax=list(axes[0]), label="failure time (us)", shrink=0.8)
    fig.suptitle(f"failed bonds; red: the notch cracks' fitted directions (deg to +x) over the analytics' crack "
                 f"length; dotted: {ANGLE_REF:g} deg from the tips; thick red: the impacted edge", fontsize="small")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_tip_speeds(rows: list[dict], path: Path) -> Path:
    """Tip speed / Rayleigh speed of the notch cracks against time (crack_analytics.json)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), sharey=True)
    for ax, (k, _) in zip(axes, NOTCHES.items()):
        for r in rows:
            c = r["notch"][k]
            if c is None:
                continue
            t, v = speed_series(Path(r["folder"]), c["id"])
            ax.plot(t * 1e6, v / r["c_R"], "-", lw=1.2, label=f"{r['label']} (max {c['speed_max_over_rayleigh']:.2f})")
        ax.axhline(1.0, ls="--", color="crimson", lw=1.2, label="Rayleigh speed")
        ax.set_title(f"{k} notch crack", fontsize="small")
        ax.set_xlabel("time (us)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small")
    axes[0].set_ylabel("tip speed / c_R")
    axes[0].set_ylim(0.0, 1.2)
    return _save(fig, path)


def plot_mesh_bias(rows: list[dict], path: Path) -> Path:
    """Close-ups of the upper notch tip: the mesh's in-plane edges and the failed faces, for each run."""
    import h5py
    from matplotlib.collections import LineCollection

    plt = _plt()
    fig, axes = plt.subplots(1, len(rows), figsize=(3.6 * len(rows), 5.0), squeeze=False)
    for ax, r in zip(axes[0], rows):
        folder, m = Path(r["folder"]), r["mesh"]
        a, s2 = m["notch_length"], 0.5 * m["notch_spacing"]
        box = (a - 0.006, a + 0.024, s2 - 0.006, s2 + 0.036)
        with h5py.File(folder / "results.h5", "r", locking=False) as f:
            P, T = f["mesh/points"][...], f["mesh/tets"][...]
        e = front_edges(P, T)
        mid = 0.5 * (P[e[:, 0]] + P[e[:, 1]])
        on = (mid[:, 0] > box[0]) & (mid[:, 0] < box[1]) & (mid[:, 1] > box[2]) & (mid[:, 1] < box[3])
        ax.add_collection(LineCollection(np.stack([P[e[on, 0], :2], P[e[on, 1], :2]], axis=1) * 1e3, lw=0.35,
                                         color="0.55"))
        flog, _ = read_failure_log(folder)
        if flog is not None:
            q = flog.xyz
            sel = (q[:, 0] > box[0]) & (q[:, 0] < box[1]) & (q[:, 1] > box[2]) & (q[:, 1] < box[3])
            ax.scatter(q[sel, 0] * 1e3, q[sel, 1] * 1e3, c=flog.time[sel] * 1e6, s=14, cmap="viridis", lw=0,
                       vmin=0.0, vmax=float(r["doc"]["time"]["end"]) * 1e6, zorder=3)
        ref = math.radians(ANGLE_REF)
        ax.plot([a * 1e3, (a + 0.04 * math.cos(ref)) * 1e3], [s2 * 1e3, (s2 + 0.04 * math.sin(ref)) * 1e3], ":",
                color="k", lw=1.2)
        c = r["notch"]["upper"]
        ttl = f"{r['label']}"
        if c is not None:
            fit = r["refit"][c["id"]]
            ttl += (f"\nwhole {c['angle_to_notch_deg']:+.1f}, first {NEAR_TIP_FIT * 1e3:g} mm "
                    f"{fit['near_tip_angle_deg']:+.1f} deg")
        ms = r.get("mesh_stats") or {}
        if ms:
            ttl += f"\n{ms['valence6_pct']:.0f} % of nodes with 6 edges"
        ax.set_title(ttl, fontsize="small")
        ax.set_xlim(box[0] * 1e3, box[1] * 1e3)
        ax.set_ylim(box[2] * 1e3, box[3] * 1e3)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
    axes[0][0].set_ylabel("y (mm)")
    return _save(fig, path)


def plot_error_vs_time(rows: list[dict], path: Path) -> Path:
    """|angle| - 70 of both notch cracks against the run's wall time."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    for r in rows:
        for k, mk in (("upper", "^"), ("lower", "v")):
            ax.plot(r["wall_s"], sign_err(r, k), mk, ms=8, color="C0" if r["name"].startswith("seed") else
                    {"coarse": "C1", "fine": "C2", "jitter0": "C3"}.get(r["name"], "C4"))
        if not r["name"].startswith("seed") or r["name"] == "seed0":
            label = "seeds 0-2" if r["name"] == "seed0" else r["label"]
            ax.annotate(label, (r["wall_s"], max(sign_err(r, "upper"), sign_err(r, "lower"))),
                        textcoords="offset points", xytext=(8, 4), fontsize="small")
    ax.axhspan(-ANGLE_TOL, ANGLE_TOL, color="0.9", zorder=0, label=f"{ANGLE_REF:g} +- {ANGLE_TOL:g} deg")
    ax.axhspan(NUMERICAL_RANGE[0] - ANGLE_REF, NUMERICAL_RANGE[1] - ANGLE_REF, color="C2", alpha=0.12, zorder=0,
               label=f"numerical studies {NUMERICAL_RANGE[0]:g}-{NUMERICAL_RANGE[1]:g} deg")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.plot([], [], "^", color="0.4", label="upper notch crack")
    ax.plot([], [], "v", color="0.4", label="lower notch crack")
    ax.set_xscale("log")
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("wall time, one thread (s)")
    ax.set_ylabel(f"|angle| - {ANGLE_REF:g} (deg)")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize="small", loc="best")
    return _save(fig, path)


def copy_run_figures(rows: list[dict], figures: Path) -> dict:
    """Each run's crack_map.png / crack_speed.png as figures/<run>_crack_map.png ...; name -> copied files."""
    out = {}
    for r in rows:
        out[r["name"]] = []
        for fig in ("crack_map.png", "crack_speed.png"):
            src = Path(r["folder"]) / fig
            if src.exists():
                dst = figures / f"{r['name']}_{fig}"
                shutil.copyfile(src, dst)
                out[r["name"]].append(dst)
    return out


# ============================================================================ the doc
REFERENCES = """\
* J. F. Kalthoff, S. Winkler (1987), Failure mode transition at high rates of shear loading,
  in: Impact Loading and Dynamic Behavior of Materials, vol. 1, 185-195: at low impact speeds
  a brittle crack leaves each notch tip at about 70 deg to the notch direction;
* J. F. Kalthoff (2000), Modes of dynamic shear failure in solids, Int. J. Fracture 101, 1-31:
  the same, and the transition to shear bands along the notch direction at higher speeds;
* numerical studies of the test (XFEM, cohesive FEM, peridynamics, phase field) report
  {lo:g}-{hi:g} deg for the brittle crack."""

NOT_COVERED = """\
* **A projectile scene** (issue 15, item 5): a sphere or cylinder given an initial velocity
  hitting a plate or beam, with fragments that collide. The pieces exist (`[[initial]]`
  velocities, `[contact]` general node-to-face contact, `gdem_fracture/initial.py`,
  `gdem_fracture/contact.py`) but no scenario puts them together and nothing of it is measured
  here. The Kalthoff-Winkler scenes do not use general contact: the impactor is a prescribed
  velocity on the struck edge, and the deleted bonds' own compression contact (`[failure]
  contact = true`) keeps crack faces from passing through each other.
* **Contact in adaptive mode**: `Simulation(..., contact=...)` with `Model(kind="adaptive")` is
  refused (its inserted faces have their own contact, nothing for faces that were never
  bonded); general contact is frictionless and has no edge-to-edge detection.
* **A full 3-D plate**: the scenes are a pseudo-2-D slab, one tet layer as thick as an element,
  every node held in z (plane strain, as most numerical studies). The experiment's plate is
  19 mm thick; a slab of several layers costs layers x the run time at the same in-plane
  resolution, and a 3-D run would show the crack front's shape through the thickness, which
  these runs cannot.
* **The material beyond brittle failure**: the bond law has no plasticity and no rate
  dependence; the shear-band regime of the experiment at higher impact speeds is not studied.
* **A mesh-converged angle**: one finer plate (the `fine` run) is not a convergence study. The
  particle model's cracks run along tet faces and each bond fails as one element (the cohesive
  zone is not resolved), so the angle at a given element size has the seeds' scatter, and
  whether that scatter shrinks with the element size is not measured here."""


def scene_text(r: dict) -> str:
    """The scene, from the seed-0 run's scenario document."""
    m, mat, b, doc = r["mesh"], r["doc"]["material"], r["bond"], r["doc"]
    E, nu, rho = float(mat["young_modulus"]), float(mat["poisson_ratio"]), float(mat["density"])
    G = float(b["G_Ic"])
    K_Ic = math.sqrt(E * G / (1.0 - nu * nu))
    zone = E * G / float(b["strength_normal"]) ** 2
    impact = next(ld for ld in doc["loads"] if ld["name"] == "impact")
    tf = impact["time_function"]
    blk = r["block"]
    lines = [
        f"* **Plate** (generator `notched_plate`, `gdem_fracture/mesh/plates.py`): {m['length'] * 1e3:g} mm "
        f"along x (the impacted edge is x = 0) by {m['width'] * 1e3:g} mm along y; two edge notches "
        f"{m['notch_length'] * 1e3:g} mm long and {m['notch_width'] * 1e3:g} mm wide with flat tips, their "
        f"centre lines {m['notch_spacing'] * 1e3:g} mm apart (y = +-{0.5 * m['notch_spacing'] * 1e3:g} mm); the "
        "whole plate, no symmetry plane.",
        f"* **Mesh**: a pseudo-2-D slab of {m['layers_through_thickness']} tet layer, {m['thickness'] * 1e3:g} mm "
        f"thick, {m['element_size'] * 1e3:g} mm elements ({r['tets']:,} tets for seed 0, {r['bonds']:,} bonds), "
        f"every node held in z (plane strain). gmsh's 2-D Delaunay with `jitter = {m['jitter']:g}`: each "
        "`mesh.seed` draws a random element-size field (another topology) and moves every interior node by up "
        f"to {m['jitter'] * 100:g} % of its shortest edge; `jitter = 0` gives one mesh for every seed.",
        f"* **Material**: maraging steel 18Ni(300), E = {E / 1e9:g} GPa, nu = {nu:g}, rho = {rho:g} kg/m^3: "
        f"Rayleigh speed c_R = {blk['rayleigh_speed_m_s']:.0f} m/s, shear {blk['shear_speed_m_s']:.0f} m/s, "
        f"dilatational {blk['dilatational_speed_m_s']:.0f} m/s (3-D / plane strain).",
        f"* **Bonds**: particle mode, the intrinsic `{b['law']}` cohesive law on every face between two tets, "
        f"stiffness K = {b['stiffness']['multiple_of_E']:g} E / ({b['stiffness']['per_length'] * 1e3:g} mm); "
        f"G_Ic = {G:g} J/m^2 (K_Ic = sqrt(E G_Ic / (1 - nu^2)) = {K_Ic / 1e6:.0f} MPa m^0.5 in plane strain), "
        f"G_IIc = {float(b['G_IIc']):g} J/m^2, normal strength {float(b['strength_normal']) / 1e9:g} GPa, "
        f"shear strength {float(b['strength_shear']) / 1e9:g} GPa, Benzeggagh-Kenane eta = {b['bk_eta']:g}; a "
        "bond is deleted when its damage reaches one, and a deleted bond's faces still resist "
        "compression (`[failure] contact = true`).",
        f"  *Why that strength* (the scenario file's reasoning): {float(b['strength_normal']) / 1e9:g} GPa stands "
        "for the stress the steel carries (18Ni(300) yields at about 1.9-2.0 GPa; the law has no plasticity). "
        "A lower strength (as in the issue's hand-made run and the coarse scenario) lets the wave reflected "
        "from the far edge open cracks there, which the experiment does not show. The cohesive zone "
        f"E G_Ic / f_t^2 = {zone * 1e3:.2g} mm is {_compare(zone, float(m['element_size']))} the element size "
        f"({m['element_size'] * 1e3:g} mm): a bond fails as one element's strength-and-energy failure, not as a "
        "resolved cohesive zone. Mode II is "
        f"{float(b['strength_shear']) / float(b['strength_normal']):g} x stronger: at this speed the experiment "
        "fails in tension. The bond stiffness softens the slab: E_eff / E = "
        f"{r['softening']:.3f} by the S formula (`gdem_fracture.plausibility.bond_softening`), so its waves are "
        f"{100 * (1 - math.sqrt(r['softening'])):.0f} % slow; c_R above is that of E. The coarse scenario uses a "
        "lower strength (the scenario file: its coarse elements do not resolve the stress at the tip well "
        "enough to reach the full scenario's; see its row below).",
        f"* **Impact**: the edge segment between the notches (x = 0, |y| <= "
        f"{(0.5 * m['notch_spacing'] - 0.5 * m['notch_width']) * 1e3:g} mm, node group `impact`) is pushed along "
        f"+x at {tf['value']:g} m/s ({tf['kind'].replace('_', ' ')} over {tf['duration'] * 1e6:g} us), its y "
        f"motion free (a frictionless impactor), to t = {doc['time']['end'] * 1e6:g} us; output every "
        f"{doc['time']['output_interval'] * 1e6:g} us.",
        "* **Units**: SI throughout (m, kg, s, Pa, J); the tables give mm, us and deg for reading.",
    ]
    return "\n".join(lines)


def ledger_text(r: dict) -> str:
    L = r["ledger_J"]
    return (f"Seed 0's ledger at {r['doc']['time']['end'] * 1e6:g} us: external work {L['external_work']:.1f} J = "
            f"kinetic {L['kinetic']:.1f} J + tet strain {L['tet_strain']:.1f} J + bonds {L['bond']:.2f} J + "
            f"dissipated by failure {L['dissipated']:.2f} J + released {L['released']:.2f} J + contact "
            f"{L['contact']:.2f} J + damping {L['damping']:.2f} J; residual {L['balance_residual']:.2g} J (the table's `ledger residual` is the "
            "largest |residual| over the run over the largest energy).")


def spread_text(rows: list[dict]) -> str:
    sp = spread(rows)
    af = spread_all_faces(rows)
    n_pass = sum(r["angles_pass"] for r in rows)
    speed_ok = all(r["speed_all_max"] < 1.0 for r in rows)
    ledger_ok = all(r["ledger"] < 0.01 for r in rows)
    lines = [f"* **Spread over the {len(rows)} seeds** (magnitudes): upper crack {sp['upper']['min']:.1f}-"
             f"{sp['upper']['max']:.1f} deg (range {sp['upper']['range']:.1f}), lower {sp['lower']['min']:.1f}-"
             f"{sp['lower']['max']:.1f} deg (range {sp['lower']['range']:.1f}); all {2 * len(rows)} cracks "
             f"{sp['all']['mean']:.1f} +- {sp['all']['std']:.1f} deg (mean +- sample standard deviation), "
             f"{sp['all']['min']:.1f}-{sp['all']['max']:.1f} deg.",
             f"* **Against {ANGLE_REF:g} +- {ANGLE_TOL:g} deg**: both cracks inside on {n_pass} of {len(rows)} "
             f"seeds ({'pass' if n_pass == len(rows) else 'fail'}). Fitted through all of each crack's faces "
             f"(second table): {af['min']:.1f}-{af['max']:.1f} deg, {af['mean']:.1f} +- {af['std']:.1f}, "
             f"{af['pass']} of {af['n']} cracks inside.",
             f"* **Tip speed below c_R at all times**: {'yes' if speed_ok else 'no'} on every seed (the largest "
             f"secant speed of any crack, {max(r['speed_all_max'] for r in rows):.2f} c_R, over every continuous "
             "stretch of each crack, the parts that nucleated ahead of a tip included; a coalescence's jump in "
             "length is not a speed, see below the second table); **ledger residual "
             f"below 1 %**: {'yes' if ledger_ok else 'no'} (largest {max(r['ledger'] for r in rows):.1e})."]
    return "\n".join(lines)


def mesh_bias_text(seeds: list[dict], jit: dict | None, coarse: dict | None, fine: dict | None) -> str:
    s0 = next((r for r in seeds if r["mesh"]["seed"] == 0), seeds[0])
    sp = spread(seeds)
    lines = [f"* **Seeds** (jitter {s0['mesh']['jitter']:g}): the crack angle moves by "
             f"{sp['upper']['range']:.1f} deg (upper) and {sp['lower']['range']:.1f} deg (lower) from one mesh "
             "to another at the same element size; that is the resolution of one run's angle. Over the first "
             f"{NEAR_TIP_FIT * 1e3:g} mm the seeds' six cracks give {_near_range(seeds)} deg."]
    if jit is not None:
        msj, ms0 = jit.get("mesh_stats") or {}, s0.get("mesh_stats") or {}
        lines.append(
            f"* **No jitter** (`--set mesh.jitter=0`, {jit['tets']:,} tets): angles {_angles(jit)} deg "
            f"(larger error {_f(jit.get('error_max'))} deg: "
            f"{'inside' if jit.get('angles_pass') else 'outside'} {ANGLE_REF:g} +- {ANGLE_TOL:g}) against seed 0's "
            f"{_angles(s0)} deg; first {NEAR_TIP_FIT * 1e3:g} mm {_angles_near(jit)} against {_angles_near(s0)} deg; "
            f"tip speed at most {_f(jit.get('speed_notch_max'), '.2f')} c_R, ledger residual {jit['ledger']:.1e}. Its "
            f"step is {jit['dt'] / s0['dt']:.2f} x seed 0's (the jitter lowers the worst tets' quality), so it "
            f"takes {jit['steps']:,} steps and {jit['wall_s']:.0f} s. The plain Delaunay "
            f"mesh is not a lattice: in the crack region {msj.get('valence6_pct', math.nan):.0f} % of its nodes "
            f"have 6 edges (seed 0 with jitter: {ms0.get('valence6_pct', math.nan):.0f} %) and its edge directions "
            f"fill every 15 deg bin with {msj.get('edge_share_min_pct', math.nan):.1f}-"
            f"{msj.get('edge_share_max_pct', math.nan):.1f} % of the edges "
            f"({ms0.get('edge_share_min_pct', math.nan):.1f}-{ms0.get('edge_share_max_pct', math.nan):.1f} % "
            f"with jitter; uniform is {100 / 12:.1f} %). The close-ups show patches of near-regular "
            "triangles in it; the jitter and the size field break them up. So this compares two "
            "unstructured meshes, not a structured and an unstructured one: the generator has no "
            "structured option, and the structured meshes the issue and the scenario file mention (a "
            "hand-made one, gmsh's Frontal-Delaunay lattice) are not run here.")
    if coarse is not None or fine is not None:
        part = []
        for r in (coarse, s0, fine):
            if r is not None:
                part.append(f"{r['mesh']['element_size'] * 1e3:g} mm {_angles(r)} deg")
        lines.append("* **Element size** (seed 0 meshes): " + "; ".join(part) + ". The coarse scenario also has "
                     "another strength (its row in the tables), so it is a different model, not only a coarser "
                     "mesh; see the error against wall time below.")
    return "\n".join(lines)


def _near_range(rows: list[dict]) -> str:
    a = [sign * r["refit"][r["notch"][k]["id"]]["near_tip_angle_deg"] for r in rows for k, sign in NOTCHES.items()
         if r["notch"][k] is not None]
    return f"{min(a):.1f}-{max(a):.1f}" if a else "n/a"


def coalescence_text(rows: list[dict]) -> str:
    """The notch cracks that grew by a coalescence (a part that nucleated ahead of the tip and linked
    up later: the analytics' ``coalescence_events``), in words."""
    items = []
    for r in rows:
        for k in NOTCHES:
            c = r["notch"][k]
            for e in (c or {}).get("coalescence_events", []):
                v = e.get("speed_max_m_s")
                speed = (f", its ends at most {v / r['c_R']:.2f} c_R before the link" if v is not None
                         and math.isfinite(v) else ", too short before the link for a tip speed")
                items.append(f"{r['label']}'s {k} crack ({c['n_faces']} faces, {c['length_final_m'] * 1e3:.0f} mm, "
                             f"{c['angle_to_notch_deg']:+.1f} deg): {e['n_faces']} faces failed from "
                             f"{e['nucleation_time_s'] * 1e6:.1f} us, {e['ahead_m'] * 1e3:.1f} mm beyond its tip "
                             f"({e['part_radius_m'][0] * 1e3:.0f}-{e['part_radius_m'][1] * 1e3:.0f} mm from its start), "
                             f"and linked up at {e['time_s'] * 1e6:.1f} us across a {e['gap_m'] * 1e3:.1f} mm "
                             f"ligament, the length jumping from {e['length_before_m'] * 1e3:.0f} to "
                             f"{e['length_after_m'] * 1e3:.0f} mm{speed}")
    if not items:
        return "No notch crack grew by a coalescence (a part that nucleated ahead of its tip and linked up later)."
    return ("Some cracks ran on past a ligament that broke only later: a part nucleated ahead of the tip, grew, "
            "and the ligament between them failed afterwards ([crack-analytics.md](crack-analytics.md), "
            "\"coalescence\"). A crack is all of its faces: its direction, length and tip speed use every face "
            "(faces grown into / in the crack above: the others failed ahead and joined it at the link). The "
            "coalescence is an event; the length it adds at once is reported, not taken as a speed: the tip "
            "speed is taken over the continuous stretches (the front up to the link, the part's ends from its "
            "nucleation, the front from the part's far end on): " + "; ".join(items) + ". The runs' "
            "crack_speed.png show the jump in length and the break in the tip speed at each link.")


def _angles_near(r: dict) -> str:
    out = []
    for k in NOTCHES:
        c = r["notch"][k]
        out.append(_f(r["refit"][c["id"]]["near_tip_angle_deg"], "+.1f") if c is not None else "n/a")
    return " / ".join(out)


def _compare(a: float, b: float) -> str:
    return "below" if a < 0.8 * b else "above" if a > 1.25 * b else "about"


def others_where(r: dict) -> str:
    """The cracks of a run that do not start at a notch, in words."""
    n = len(r["others"])
    if not n:
        return "no crack but the notches'"
    L = float(r["mesh"]["length"])
    far = sum(c["initiation_point_m"][0] >= 0.9 * L for c in r["others"])
    where = (f"all at the far edge (x >= {0.9 * L * 1e3:g} mm)" if far == n else
             f"{far} of them at the far edge (x >= {0.9 * L * 1e3:g} mm)")
    first = min(c["initiation_time_s"] for c in r["others"]) * 1e6
    return f"{n} crack(s) not from the notches, {where}, the first at {first:.0f} us"


def error_text(coarse: dict | None, seeds: list[dict], fine: dict | None) -> str:
    s0 = next((r for r in seeds if r["mesh"]["seed"] == 0), seeds[0])
    mean_wall = float(np.mean([r["wall_s"] for r in seeds]))
    mean_err = float(np.mean([r["error_max"] for r in seeds]))
    lines = [f"The error is |angle| - {ANGLE_REF:g} deg of the whole-crack fit (summary.json), per notch; the "
             f"three seeds of the full scenario cost {mean_wall:.0f} s on average with a mean larger error of "
             f"{mean_err:.1f} deg."]
    if coarse is not None:
        lines.append(f"The coarse scenario ({coarse['mesh']['element_size'] * 1e3:g} mm, strength "
                     f"{float(coarse['bond']['strength_normal']) / 1e9:g} GPa) costs {coarse['wall_s']:.0f} s, "
                     f"{s0['wall_s'] / coarse['wall_s']:.0f} x less than seed 0, for a larger error of "
                     f"{_f(coarse.get('error_max'))} deg; {others_where(coarse)}.")
    if fine is not None:
        lines.append(f"The fine plate ({fine['mesh']['element_size'] * 1e3:g} mm, {fine['tets']:,} tets) costs "
                     f"{fine['wall_s']:.0f} s, {fine['wall_s'] / s0['wall_s']:.1f} x seed 0, for a larger error of "
                     f"{_f(fine.get('error_max'))} deg; {others_where(fine)}.")
    return " ".join(lines)


NOTES = f"""\
How the numbers are read. Wall time: the run's summary.json `wall_time_s`, end to end (mesh,
setup, the loop, results, the crack analytics and the run's figures), on one numba thread,
after a warm-up that compiled or loaded the kernels. Steps: explicit steps to the end time (the
stable step is set by the stiffest bonds). Crack angles: summary.json
`fracture.crack_analytics` ([crack-analytics.md](crack-analytics.md)): the failed bonds' face centroids are
clustered into cracks (single linkage at 1.5 face sizes), each crack's direction is the
principal axis of all its faces (a part that nucleated ahead of the tip and linked up later
included), angle to the notch direction +x, signed about +z: the upper
notch's (y > 0) crack runs at +angle, the lower's at -angle. A notch's crack is the earliest
crack starting within {NOTCH_TIP_RADIUS * 1e3:g} mm of its tip. "All faces": the same principal axis
through every face of that cluster (`gdem_fracture.analysis.cracks.fit_direction`, a check on the
analytics' own fit); "first
{NEAR_TIP_FIT * 1e3:g} mm": the analytics again with `fit_length = {NEAR_TIP_FIT:g}` m. Tip speed: the secant
of the crack length over 4 face sizes of growth within each continuous stretch (never across a
coalescence), against the Rayleigh speed of E, nu, rho (the
largest over the crack's history; "all cracks": over every crack of the run, the far-edge ones
included). Ledger residual: summary.json `energy_balance_error`, the largest |residual| of the
energy ledger over the run divided by the largest energy term. Mesh statistics (the close-ups,
the mesh-bias text): the front face's triangulation in the crack region {REGION_X[0] * 1e3:g} mm < x <
{REGION_X[1] * 1e3:g} mm, |y| > {REGION_ABS_Y * 1e3:g} mm.
"""


def write_doc(path: Path, figures: Path, rows: dict, command: str, started: str, loads: tuple, total_s: float,
              made: list[str], reused: list[str], copied: dict, figs: dict) -> None:
    """docs/dynamic-fracture.md from the measured rows (name -> row)."""
    seeds = [rows[n] for n in ("seed0", "seed1", "seed2") if n in rows]
    s0 = seeds[0]
    rel = lambda p: os.path.relpath(p, path.parent)
    res_rows = [rows[n] for n in ("coarse", "seed0", "seed1", "seed2", "fine") if n in rows]
    variant_rows = [rows[n] for n in ("jitter0", "coarse", "fine") if n in rows]
    compute = sum(r["wall_s"] for r in rows.values())
    text = [
        "# Dynamic fracture: the Kalthoff-Winkler plate",
        "",
        f"Generated by `{command}` on {started}; do not edit by hand (every number below is read from the runs "
        "that command makes, or reuses with `--reuse`).",
        "",
        f"Machine: {machine()}; 1 numba thread (NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'unset')}); "
        f"gdem {gf.__version__}, commit {git_version()}. Load average (1 / 5 / 15 min) {loads[0]} at the start, "
        f"{loads[1]} at the end (another job shared the machine's 2 cores when it is above about 1). "
        f"Runs made by this command: {', '.join(made) or 'none'}"
        + (f"; reused: {', '.join(reused)} ({made_when([Path(rows[n]['folder']) for n in reused])})" if reused else "")
        + f". The runs' wall times add up to {compute / 60:.1f} min; the command took {total_s / 60:.1f} min.",
        "",
        "## The scene",
        "",
        f"`scenarios/{FULL}` (issue 15, item 4): Kalthoff and Winkler's edge-notched plate struck between its "
        "notches; the coarse test version is `scenarios/" + COARSE + "`.",
        "",
        scene_text(s0),
        "",
        "References:",
        "",
        REFERENCES.format(lo=NUMERICAL_RANGE[0], hi=NUMERICAL_RANGE[1]),
        "",
        "## Three mesh seeds",
        "",
        f"`gdem run scenarios/{FULL} --set mesh.seed=N`, N = " + ", ".join(str(r["mesh"]["seed"]) for r in seeds)
        + ":",
        "",
        seed_table(seeds),
        "",
        spread_text(seeds),
        "",
        ledger_text(s0),
        "",
        "The same cracks read more ways, and the other runs (faces grown into / in the crack: the others "
        "failed ahead of the crack and joined it later; every face counts, see below the table):",
        "",
        crack_table(seeds + variant_rows),
        "",
        coalescence_text(seeds + variant_rows),
        "",
        "## Crack maps and tip speeds",
        "",
        f"![crack maps of the three seeds]({rel(figs['maps_seeds'])})",
        "",
        f"![crack maps without jitter, coarse and fine]({rel(figs['maps_variants'])})",
        "",
        f"![tip speed against the Rayleigh speed]({rel(figs['speeds'])})",
        "",
        "The runs' own figures (`crack_map.png`, `crack_speed.png` of the run folder, every crack with its "
        "fitted direction, length and tip speed over time):",
        "",
        _table(("run", "crack map", "tip speed"), [
            (rows[n]["label"], *(f"[{p.name}]({rel(p)})" for p in copied.get(n, []))) for n in rows
            if len(copied.get(n, [])) == 2]),
        "",
        f"Seed 0: ![seed 0 crack map]({rel(copied['seed0'][0])}) ![seed 0 tip speed]({rel(copied['seed0'][1])})"
        if len(copied.get("seed0", [])) == 2 else "",
        "",
        "## Mesh bias",
        "",
        "Cracks in the particle model run along tet faces, so an angle carries its mesh's bias.",
        "",
        mesh_bias_text(seeds, rows.get("jitter0"), rows.get("coarse"), rows.get("fine")),
        "",
        f"![the mesh at the upper notch tip and the failed faces]({rel(figs['mesh'])})",
        "",
        f"(Close-ups of the upper notch tip: the mesh's in-plane edges, the failed faces coloured by failure "
        f"time, the dotted line at {ANGLE_REF:g} deg from the tip.)",
        "",
        "## Error against wall time",
        "",
        error_table(res_rows),
        "",
        error_text(rows.get("coarse"), seeds, rows.get("fine")),
        "",
        f"![angle error against wall time]({rel(figs['error'])})",
        "",
        "Commands: " + "; ".join(f"{r['label']}: `{r['command']}`" for r in rows.values()) + ".",
        "",
        "## Not covered yet",
        "",
        NOT_COVERED,
        "",
        "## Notes",
        "",
        NOTES,
    ]
    path.write_text("\n".join(text))


# ============================================================================ main
def doc_args(argv: list[str]) -> list[str]:
    """The command's arguments as the doc names them: without --work/--doc/--figures DIR, --reuse, --no-write."""
    return _doc_args(argv, ("--work", "--doc", "--figures"), ("--reuse", "--no-write"))


def make_figures(rows: dict, figures: Path) -> dict:
    """The study's own figures; name -> path."""
    figures.mkdir(parents=True, exist_ok=True)
    seeds = [rows[n] for n in ("seed0", "seed1", "seed2") if n in rows]
    variants = [rows[n] for n in ("jitter0", "coarse", "fine") if n in rows]
    bias = [rows[n] for n in ("jitter0", "seed0", "seed1", "seed2") if n in rows]
    res = [rows[n] for n in ("coarse", "seed0", "seed1", "seed2", "fine", "jitter0") if n in rows]
    out = {"maps_seeds": plot_crack_maps(seeds, figures / "crack_maps_seeds.png"),
           "speeds": plot_tip_speeds(seeds + [r for r in variants if r["name"] != "coarse"],
                                     figures / "tip_speeds.png"),
           "mesh": plot_mesh_bias(bias, figures / "mesh_bias.png"),
           "error": plot_error_vs_time(res, figures / "error_vs_wall_time.png")}
    if variants:
        out["maps_variants"] = plot_crack_maps(variants, figures / "crack_maps_variants.png")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=None, help="folder for the run folders (default: a temporary one)")
    ap.add_argument("--reuse", action="store_true", help="skip runs whose folder holds a finished summary.json")
    ap.add_argument("--only", default=None, help="comma-separated subset of coarse,seed0,seed1,seed2,jitter0,fine")
    ap.add_argument("--fine-size", type=float, default=0.0012, help="element size of the fine run (m; 0.0012)")
    ap.add_argument("--no-write", action="store_true", help="print the numbers only: no doc, no figures")
    ap.add_argument("--doc", type=Path, default=DOC, help=f"the markdown file (default {DOC.relative_to(ROOT)})")
    ap.add_argument("--figures", type=Path, default=None, help="folder for the figures (default docs/figures/dynamic "
                                                               "beside the doc)")
    args = ap.parse_args(argv)
    todo = cases(args.fine_size)
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        bad = [n for n in names if n not in {c.name for c in todo}]
        if bad or not names:
            ap.error(f"--only takes names of {','.join(c.name for c in todo)}, got {args.only!r}")
        todo = [c for c in todo if c.name in names]
    writing = not args.no_write
    if writing and not {"seed0", "seed1", "seed2"} <= {c.name for c in todo}:
        ap.error("the doc needs the three seeds: add --no-write for a subset")
    numba.set_num_threads(1)
    command = "python benchmarks/dynamic_fracture_study.py" + "".join(
        f" {shlex.quote(a)}" for a in doc_args(sys.argv[1:] if argv is None else list(argv)))
    started = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    load0, t0 = load_average(), time.perf_counter()
    made, reused, rows = [], [], {}
    with tempfile.TemporaryDirectory(prefix="gdem-kalthoff-") as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        warm = False
        for case in todo:
            folder = work / case.name
            if args.reuse and finished_summary(folder, case) is not None:
                print(f"reusing {case.name}: {folder}", file=sys.stderr, flush=True)
                reused.append(case.name)
            else:
                if not warm:
                    print(f"warm-up: {warm_up():.1f} s", file=sys.stderr, flush=True)
                    warm = True
                print(f"running {case.name}: {case.command()}", file=sys.stderr, flush=True)
                run_case(case, folder)
                made.append(case.name)
            rows[case.name] = measure(case, folder)
        print(plain(list(rows.values())))
        if writing:
            rows["seed0"]["softening"] = slab_softening(next(c for c in todo if c.name == "seed0"))
            figures = args.figures or (args.doc.parent / "figures" / "dynamic")
            figs = make_figures(rows, figures)
            copied = copy_run_figures(list(rows.values()), figures)
            total = time.perf_counter() - t0
            write_doc(args.doc, figures, rows, command, started, (load0, load_average()), total, made, reused,
                      copied, figs)
            print(f"written: {args.doc} and {len(figs) + sum(map(len, copied.values()))} figures in {figures}")
    print(f"total {(time.perf_counter() - t0) / 60:.1f} min; load average {load0} at the start, "
          f"{load_average()} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
