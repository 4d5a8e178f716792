"""Error against wall time: particles / adaptive / continuum on the thesis rod, Petersson's notched
beam and the mode-I DCB, side by side in one process (issue 14), written to docs/error-vs-time.md.

    python benchmarks/error_vs_time.py                        # every case (40-60 min on one core), writes the doc
    python benchmarks/error_vs_time.py --only rod --no-write  # the rod only (~15 s), doc untouched
    python benchmarks/error_vs_time.py --quick --no-write     # the coarse scenarios (3-5 min), to check the script

The full run is mostly the particle DCB (20-40 min), then the particle notched beam (4-7 min) and
the adaptive DCB at 0.5 mm (~3 min).

Options: ``--only rod,petersson,dcb`` a subset of the benchmarks; ``--quick`` the coarse scenarios
(``scenarios/*_coarse.toml`` where they exist; the DCB's adaptive case on the coarse particle
scenario's mesh and loading by ``--set``, the rod as is, no 0.5 mm DCB); ``--out DIR`` keeps the run
folders in DIR (default: a temporary folder, removed at the end); ``--no-write`` prints the table
only (else it is written to docs/error-vs-time.md, or ``--doc PATH``).

Each case is a plain run of a scenario on one numba thread with ``output.plots = false``, in this
process, one after the other, each after a warm-up run of the same scene to 5 output intervals
(its kernels compiled or loaded from numba's cache, as on a user's second run: compile cost
excluded). Wall time: the run's summary ``wall_time_s``, end to end (mesh, setup, loop, results,
and for a notched beam or DCB the fracture report that ``gdem run`` makes at the end, when it makes
one; its share is given). Errors:

* rod (``scenarios/thesis_rod_longitudinal.toml``; continuum and adaptive by ``--set model.kind``,
  the adaptive run's linear elastic law never fails so no face is inserted): ``summary["errors"]``
  against the analytic semi-infinite rod at mid-rod, relative L2 of the velocity history (the
  headline), peak velocity and arrival time;
* Petersson's beam: the load at 0.365 mm and 0.607 mm mid-span deflection against 774 N and 598 N
  (code_aster ssnp166); headline the larger magnitude. From the summary's ``fracture`` block when
  the run has one (``load_error_0365`` / ``load_error_0607``), else from the run's results
  (``report.fracture.read_run``, ``load_curve``, ``gauge``, ``reference.fracture.petersson_errors``:
  the same first-crossing reading). The continuum (``scenarios/petersson_beam.toml --set
  model.kind=continuum``: the notch is in the mesh, no face can open) cannot crack: its row is the
  elastic line read at the two points;
* DCB: the peak load against corrected beam theory, ``P_c = B / (a0 + chi h) sqrt(E h^3 G_c / 12)``,
  and the exponent n of P ~ delta^n fitted on the propagation branch against -1/2 (after the peak,
  the crack front between a0 + 2 elements and L - 2.5 h; the front is the farthest deleted bond in
  particle mode, the farthest inserted face in adaptive mode); headline the larger of |peak error|
  and |n + 1/2| / (1/2). From the ``fracture`` block when present, else computed as
  ``benchmarks/adaptive_dcb.py`` does. No continuum run: the DCB mesh is conforming across the
  mid-plane, so without bonds there is no pre-crack either (an uncracked block pulled apart at its
  end): "cannot crack".
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gdem_fracture as gf  # noqa: E402
from gdem_fracture.reference.fracture import (  # noqa: E402
    PETERSSON,
    dcb_initiation_load,
    dcb_load_displacement,
    fit_power_law,
    petersson_errors,
)
from gdem_fracture.report.fracture import (crack_front, failure_log, gauge, generator_geometry, load_curve,  # noqa: E402
                                           read_run)

DOC = ROOT / "docs" / "error-vs-time.md"
BENCHMARKS = ("rod", "petersson", "dcb")
TITLES = {"rod": "thesis rod", "petersson": "Petersson beam", "dcb": "DCB"}
#: the DCB quick adaptive case: scenarios/dcb_mode1_coarse.toml's mesh, loading and end time
DCB_COARSE_SETS = {"mesh.element_size": 0.002, "loads.0.time_function.value": 0.5,
                   "loads.0.time_function.duration": 0.001, "loads.1.time_function.value": 0.5,
                   "loads.1.time_function.duration": 0.001, "time.end": 0.0041, "time.output_interval": 1.0e-5}
DCB_FINE_SETS = {"mesh.element_size": 0.0005, "time.mass_scaling_dt": 7.5e-8}
#: the DCB adaptive case on the particle scenario's 1 mm elements (6 through an arm; the scenario: 8)
DCB_1MM_SETS = {"mesh.element_size": 0.001, "time.mass_scaling_dt": 1.5e-7}


@dataclasses.dataclass(frozen=True)
class Case:
    bench: str
    model: str  # the row's label
    scenario: str | None  # file in scenarios/ (None: not run)
    sets: dict = dataclasses.field(default_factory=dict)
    note: str = ""  # why not run, or what the row means

    @property
    def slug(self) -> str:
        """The run folder's name: "dcb-adaptive_0.5_mm"."""
        return f"{self.bench}-" + "_".join("".join(c if c.isalnum() or c == "." else " " for c in self.model).split())

    def command(self) -> str:
        if self.scenario is None:
            return ""
        return " ".join([f"scenarios/{self.scenario}", *(f"--set {k}={v}" for k, v in self.sets.items())])


def cases(bench: str, quick: bool) -> list[Case]:
    """The cases of one benchmark, full or quick."""
    cont = {"model.kind": "continuum"}
    if bench == "rod":
        rod = "thesis_rod_longitudinal.toml"
        return [Case("rod", "particles", rod), Case("rod", "adaptive", rod, {"model.kind": "adaptive"}),
                Case("rod", "continuum", rod, cont)]
    if bench == "petersson":
        part, adap = ("petersson_beam_coarse.toml", "petersson_beam_adaptive_coarse.toml") if quick else \
            ("petersson_beam.toml", "petersson_beam_adaptive.toml")
        return [Case("petersson", "particles", part), Case("petersson", "adaptive", adap),
                Case("petersson", "continuum", part, cont, note="cannot crack: the elastic line")]
    if bench == "dcb":
        out = [Case("dcb", "particles", "dcb_mode1_coarse.toml" if quick else "dcb_mode1.toml")]
        if quick:
            out.append(Case("dcb", "adaptive, 2 mm", "dcb_mode1_adaptive.toml", dict(DCB_COARSE_SETS)))
        else:
            out += [Case("dcb", "adaptive", "dcb_mode1_adaptive.toml"),
                    Case("dcb", "adaptive, 1 mm", "dcb_mode1_adaptive.toml", dict(DCB_1MM_SETS)),
                    Case("dcb", "adaptive, 0.5 mm", "dcb_mode1_adaptive.toml", dict(DCB_FINE_SETS))]
        out.append(Case("dcb", "continuum", None, note="cannot crack (not run: no pre-crack either, the mesh is "
                                                        "conforming across the mid-plane)"))
        return out
    raise ValueError(f"unknown benchmark {bench!r}: one of {', '.join(BENCHMARKS)}")


# ============================================================================ errors of one run
def rod_errors(summary: dict) -> dict:
    """The rod's errors against the analytic semi-infinite rod (summary["errors"]); headline: L2."""
    e = summary.get("errors") or {}
    out = {k: float(e.get(k, math.nan)) for k in ("l2_velocity_rel", "peak_velocity_rel", "arrival_time_rel")}
    out["error"] = abs(out["l2_velocity_rel"])
    out["source"] = "summary"
    out["digits"] = 2  # errors of ~1 %: two decimals
    return out


def petersson_from_results(run_dir, summary: dict | None = None) -> dict:
    """Load errors at Petersson's two points from a run folder's results (no fracture block needed)."""
    data = read_run(run_dir, summary)
    thickness = float(generator_geometry(data["scenario"]["mesh"]).get("thickness") or PETERSSON["thickness"])
    errs = petersson_errors(gauge(data, "deflection"), load_curve(data, "load"), thickness=thickness)
    P = load_curve(data, "load")
    return {"load_error_0365": errs[0]["relative_error"], "load_error_0607": errs[1]["relative_error"],
            "load_0365_N": errs[0]["measured"], "load_0607_N": errs[1]["measured"], "peak_load_N": float(P.max())}


def petersson_row_errors(run_dir, summary: dict) -> dict:
    block = summary.get("fracture") or {}
    if "load_error_0365" in block and "load_error_0607" in block:
        out = {k: float(block[k]) for k in ("load_error_0365", "load_error_0607")}
        out["peak_load_N"] = float(block.get("peak_load_N", math.nan))
        pts = block.get("reference_points") or []
        out["load_0365_N"] = float(pts[0]["measured"]) if len(pts) > 0 else math.nan
        out["load_0607_N"] = float(pts[1]["measured"]) if len(pts) > 1 else math.nan
        out["source"] = "summary"
    else:
        out = petersson_from_results(run_dir, summary)
        out["source"] = "results"
    out["error"] = max(abs(out["load_error_0365"]), abs(out["load_error_0607"]))
    return out


def dcb_from_results(run_dir, summary: dict | None = None, G_c: float | None = None) -> dict:
    """Peak against corrected beam theory and the propagation exponent, from a run folder's results."""
    data = read_run(run_dir, summary)
    doc = data["scenario"]
    geo = generator_geometry(doc["mesh"])
    B, h, a0, L = (float(geo[k]) for k in ("width", "arm_thickness", "crack_length", "length"))
    es = float(geo.get("element_size") or h / 3.0)
    E = float(doc["material"]["young_modulus"])  # the DCB scenarios are narrow beams: plane stress, E
    if G_c is None:
        bond = doc.get("bond") or {}
        G_c = float(bond.get("G_c", bond.get("G_Ic", math.nan)))
    P, op, t = load_curve(data, "load_top"), gauge(data, "opening"), data["time"]
    front = crack_front(failure_log(data), t, a0, h, L)[0]
    Pc = dcb_initiation_load(a0, E, B, h, G_c)
    ip = int(np.argmax(P))
    out = {"peak_load_N": float(P[ip]), "cbt_peak_load_N": float(Pc), "peak_error": float(P[ip] / Pc - 1.0),
           "propagation_exponent": math.nan, "propagation_load_error_mean": math.nan}
    br = (np.arange(t.size) > ip) & (front >= a0 + 2 * es) & (front <= L - 2.5 * h) & (P > 0) & (op > 0)
    if br.sum() >= 5:
        out["propagation_exponent"] = float(fit_power_law(op[br], P[br]))
        ref = dcb_load_displacement(op[br], a0, E, B, h, G_c)
        out["propagation_load_error_mean"] = float(np.mean(np.abs(P[br] / ref - 1.0)))
    return out


def dcb_row_errors(run_dir, summary: dict, G_c: float | None = None) -> dict:
    block = summary.get("fracture") or {}
    if "peak_error" in block and "propagation_exponent" in block:
        out = {k: float(block.get(k, math.nan)) for k in ("peak_load_N", "cbt_peak_load_N", "peak_error",
                                                          "propagation_exponent", "propagation_load_error_mean")}
        out["source"] = "summary"
    else:
        out = dcb_from_results(run_dir, summary, G_c)
        out["source"] = "results"
    n = out["propagation_exponent"]
    out["exponent_error"] = abs(n + 0.5) / 0.5 if math.isfinite(n) else math.nan
    out["error"] = max(abs(out["peak_error"]), out["exponent_error"] if math.isfinite(n) else math.inf)
    return out


# ============================================================================ running one case
def run_case(case: Case, work: Path, log=print) -> dict:
    """Warm-up, run, errors of one case: a row of the table."""
    row = {"bench": case.bench, "model": case.model, "command": case.command(), "note": case.note}
    if case.scenario is None:
        return row
    sim = gf.Simulation.from_toml(ROOT / "scenarios" / case.scenario, {"output.plots": False, **case.sets})
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gdem-warm-") as tmp:  # compile (or load from the cache) the kernels
        sim.run(t_end=5 * sim.scene.time.output_interval, out=Path(tmp) / "warm", progress=False)
    warm = time.perf_counter() - t0
    out = work / case.slug
    res = sim.run(out=out, progress=False, overwrite=True)
    s = res.summary
    adaptive = s.get("adaptive") or {}
    row.update({"folder": str(out), "tets": s["n_tets"], "dofs": adaptive.get("dofs_end", 3 * s["n_nodes"]),
                "steps": s["n_steps"], "wall_s": s["wall_time_s"], "loop_s": s["loop_time_s"],
                "report_s": float((s.get("fracture") or {}).get("report_time_s", 0.0) or 0.0),
                "warmup_s": warm, "balance": s["energy_balance_error"], "status": s["status"],
                "inserted_faces": adaptive.get("inserted_faces"), "bonds_deleted": s.get("n_bonds_deleted")})
    if case.bench == "rod":
        row.update(rod_errors(s))
    elif case.bench == "petersson":
        row.update(petersson_row_errors(out, s))
    else:
        p = sim.scene.bond.parameters
        row.update(dcb_row_errors(out, s, float(p.get("G_c", p.get("G_Ic", math.nan)))))
    log(f"  {case.bench} / {case.model}: {row['steps']} steps, wall {row['wall_s']:.1f} s (warm-up {warm:.1f} s), "
        f"error {_pct(row['error'], signed=False)}")
    return row


# ============================================================================ the table
def _pct(x, signed: bool = True, digits: int = 1) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:+.{digits}%}" if signed else f"{x:.{digits}%}"


def details(row: dict) -> str:
    """The benchmark's error measures, as text."""
    if "error" not in row:
        return ""
    if row["bench"] == "rod":
        return (f"L2 {_pct(row['l2_velocity_rel'], digits=2)}, peak {_pct(row['peak_velocity_rel'], digits=2)}, "
                f"arrival {_pct(row['arrival_time_rel'], digits=2)}")
    if row["bench"] == "petersson":
        return (f"0.365 mm {_pct(row['load_error_0365'])} ({row['load_0365_N']:.0f} N), "
                f"0.607 mm {_pct(row['load_error_0607'])} ({row['load_0607_N']:.0f} N); "
                f"peak {row['peak_load_N']:.0f} N")
    n = row["propagation_exponent"]
    return (f"peak {_pct(row['peak_error'])} ({row['peak_load_N']:.2f} N vs {row['cbt_peak_load_N']:.2f} N); "
            f"exponent {n:.3f} ({_pct(row['exponent_error'], signed=False)} off -1/2)" if math.isfinite(n) else
            f"peak {_pct(row['peak_error'])} ({row['peak_load_N']:.2f} N vs {row['cbt_peak_load_N']:.2f} N); "
            "no propagation branch (< 5 points)")


HEADER = ("benchmark", "model", "run", "tets", "dofs", "steps", "wall s", "particles' wall / wall", "error",
          "errors")


def table_rows(rows: list[dict]) -> list[tuple[str, ...]]:
    """One tuple of cells per row (the columns of HEADER)."""
    base = {r["bench"]: r["wall_s"] for r in rows if r["model"] == "particles" and "wall_s" in r}
    out = []
    for r in rows:
        if "wall_s" not in r:
            out.append((TITLES[r["bench"]], r["model"], r["command"] or "-", "-", "-", "-", "-", "-", r["note"] or "-",
                        "-"))
            continue
        ratio = f"{base[r['bench']] / r['wall_s']:.1f}" if r["bench"] in base else "-"
        wall = f"{r['wall_s']:.1f}" + (f" ({r['report_s']:.1f} report)" if r.get("report_s", 0.0) >= 0.05 else "")
        err = _pct(r["error"], signed=False, digits=r.get("digits", 1)) + (f" ({r['note']})" if r["note"] else "")
        more = details(r) + (" [from the results]" if r.get("source") == "results" and r["bench"] != "rod" else "")
        out.append((TITLES[r["bench"]], r["model"], f"`{r['command']}`", str(r["tets"]), f"{r['dofs']:,}",
                    f"{r['steps']:,}", wall, ratio, err, more))
    return out


def markdown(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |" for cells in table_rows(rows)]
    return "\n".join(lines)


def plain(rows: list[dict]) -> str:
    """The table as text for the terminal: without the run and errors columns, which follow it per row."""
    keep = [i for i, h in enumerate(HEADER) if h not in ("run", "errors")]
    cells = [tuple(HEADER[i] for i in keep)] + [tuple(c[i] for i in keep) for c in table_rows(rows)]
    widths = [max(len(row[i]) for row in cells) for i in range(len(keep))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    lines.append("")
    for r in rows:
        if r["command"]:
            lines.append(f"{TITLES[r['bench']]} / {r['model']}: {details(r)}"
                         + (" [from the results]" if r.get("source") == "results" and r["bench"] != "rod" else "")
                         + f"\n    {r['command']}")
    return "\n".join(lines)


# ============================================================================ the doc
def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{os.cpu_count()} cores, {cpu}; numba {numba.__version__}, numpy {np.__version__}, "
            f"Python {platform.python_version()}")


def load_average() -> str:
    try:
        return " / ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def git_version() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return head + (" + uncommitted changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


NOTES = """\
Each case is a plain run of its scenario on one numba thread (`output.plots = false`), in one
process, one after the other, each after a warm-up run of the same scene to 5 output intervals
(compile cost excluded). Wall time: the run's `summary.json` `wall_time_s`, end to end (mesh,
setup, loop, results; for a notched beam or DCB it includes the fracture report `gdem run` makes
at the end when it makes one, its share in brackets: for the particle notched beam mostly the
implicit same-law reference). Dofs: 3 x nodes (adaptive: at the end of the run, after the splits).
"particles' wall / wall": how many times less wall time than the benchmark's particle run. Error:

* thesis rod: relative L2 error of the mid-rod velocity history against the analytic
  semi-infinite rod (`summary["errors"]["l2_velocity_rel"]`); peak velocity and arrival time
  beside it. Continuum and adaptive by `--set model.kind=...`: the rod's linear elastic bond law
  never fails, so the adaptive run inserts no face (the continuum's nodes and step).
* Petersson beam: the larger magnitude of the load errors at 0.365 mm and 0.607 mm mid-span
  deflection against 774 N and 598 N (code_aster ssnp166; the scenarios' floor is 5 %). The
  continuum (the particle scenario with `--set model.kind=continuum`: the notch is in the mesh, the
  bond and failure sections are validated but unused) cannot crack: its row is the elastic line
  read at the two points.
* DCB: the larger of |peak load / corrected beam theory - 1| and |n + 1/2| / (1/2), n the exponent
  of P ~ delta^n fitted on the propagation branch (the scenarios' floors: 3 % and 5 %). No
  continuum run: the DCB mesh is conforming across the mid-plane, so a continuum run would have no
  pre-crack either.

Errors from the run's `summary.json` `fracture` block where it has them, else (marked "from the
results") read from `results.h5` the same way (`gdem_fracture.report.fracture.read_run`,
`load_curve`, `gauge`; the crack front of an adaptive DCB from its insertion log).
"""


def write_doc(path: Path, rows: list[dict], command: str, started: str, loads: tuple[str, str], total_s: float,
              quick: bool) -> None:
    text = [
        "# Error against wall time: particles, adaptive, continuum",
        "",
        f"Generated by `{command}` on {started}; do not edit by hand.",
        "",
        f"Machine: {machine()}; 1 numba thread (NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'unset')}); "
        f"gdem {gf.__version__}, commit {git_version()}. Load average (1 min / 5 min / 15 min) {loads[0]} at the "
        f"start, {loads[1]} at the end (above about 1 on this machine another job shared the cores and the wall "
        f"times are high). The whole command: {total_s / 60:.1f} min.",
        "",
    ]
    if quick:
        text += ["**Quick run (`--quick`): coarse scenarios, for checking the script; not the benchmark.**", ""]
    text += [markdown(rows), "", NOTES]
    path.write_text("\n".join(text))


# ============================================================================ main
def doc_args(argv: list[str], valued=("--out", "--doc"), flags=("--no-write",)) -> list[str]:
    """The command's arguments as the doc names them: without the options in ``valued`` (and
    their value: ``--out DIR`` or ``--out=DIR``) and the ``flags``."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a in valued:
            skip = True
        elif not (a.split("=")[0] in valued or a in flags):
            out.append(a)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(BENCHMARKS), help="comma-separated subset of rod,petersson,dcb")
    ap.add_argument("--quick", action="store_true", help="the coarse scenarios (*_coarse.toml), to check the script")
    ap.add_argument("--out", type=Path, default=None, help="folder for the run folders (default: a temporary one)")
    ap.add_argument("--no-write", action="store_true", help="print the table only, leave the doc alone")
    ap.add_argument("--doc", type=Path, default=DOC,
                    help=f"the markdown file written (default {DOC.relative_to(ROOT)})")
    args = ap.parse_args(argv)
    only = [b.strip() for b in args.only.split(",") if b.strip()]
    bad = [b for b in only if b not in BENCHMARKS]
    if bad or not only:
        ap.error(f"--only takes a comma-separated subset of {','.join(BENCHMARKS)}, got {args.only!r}")
    numba.set_num_threads(1)
    command = "python benchmarks/error_vs_time.py" + "".join(f" {shlex.quote(a)}" for a in doc_args(
        sys.argv[1:] if argv is None else list(argv)))
    started = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    load0, t0 = load_average(), time.perf_counter()
    todo = [c for b in BENCHMARKS if b in only for c in cases(b, args.quick)]
    rows = []
    with tempfile.TemporaryDirectory(prefix="gdem-error-vs-time-") as tmp:
        work = args.out or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        for case in todo:
            if case.scenario:
                print(f"running {case.bench} / {case.model}: {case.command()}", file=sys.stderr, flush=True)
            rows.append(run_case(case, work, log=lambda m: print(m, file=sys.stderr, flush=True)))
    total = time.perf_counter() - t0
    print(plain(rows))
    print(f"\ntotal {total / 60:.1f} min; load average {load0} at the start, {load_average()} at the end")
    if args.out:
        (args.out / "error_vs_time.json").write_text(json.dumps(rows, indent=2, default=float) + "\n")
    if not args.no_write:
        write_doc(args.doc, rows, command, started, (load0, load_average()), total, args.quick)
        print(f"written: {args.doc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
