"""The fracture benchmark campaign: error against run time on the notched beam and the DCB.

    python -m gdem_fracture.study.fracture_campaign [--work results/fracture_benchmarks]
        [--scenarios scenarios] [--doc docs/fracture-benchmarks.md] [--only NAME,...] [--no-run]

runs every case of :data:`CASES` -- Petersson's beam at 2 mesh sizes x 2 loading times, one law
for every bond, the separation, the three softening laws at equal fracture energy, the DCB at two
mesh sizes -- each as a plain ``gdem run`` subprocess of a scenario of the ``--scenarios``
folder with ``--set`` overrides (one numba thread; wall and CPU time recorded), then writes the
page ``--doc`` and its figures in ``<doc folder>/figures/fracture/`` from the runs' fracture
reports (:mod:`gdem_fracture.report.fracture`). ``--no-run`` rewrites the page from the finished
runs in ``--work``. All paths are the caller's (relative to the current folder).
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

COMMAND = "python -m gdem_fracture.study.fracture_campaign"

#: (name, group, scenario file[@law], overrides, what). Petersson: mesh size x loading time;
#: separation (energy check); one law for every bond; the three laws at equal G_F on the coarse
#: mesh with the full loading. DCB: two mesh sizes. The crack path (the bulk 4 x stronger) is in
#: the scenarios ([[bond.regions]]); "one law" removes it.
CASES = [
    ("petersson_coarse", "petersson", "petersson_beam_coarse.toml", (), "coarse mesh, fast loading (the test)"),
    ("petersson_coarse_slow", "petersson", "petersson_beam_coarse.toml",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "coarse mesh, the full scenario's loading"),
    ("petersson_full_fast", "petersson", "petersson_beam.toml",
     ("loads.0.time_function.value=@V_FAST", "loads.0.time_function.duration=@T_FAST", "time.end=@END_FAST",
      "time.output_interval=5.0e-5"), "full mesh, the coarse scenario's loading"),
    ("petersson_full", "petersson", "petersson_beam.toml", (), "the full scenario"),
    ("petersson_coarse_one_law", "petersson_other", "petersson_beam_coarse.toml", ("bond.regions=[]",),
     "coarse, fast, one law for every bond (no crack path)"),
    ("petersson_separation", "petersson_other", "petersson_beam_coarse.toml",
     ("loads.0.time_function.value=0.1", "loads.0.time_function.duration=0.01", "time.end=0.105",
      "output.field_interval=0.0105"), "coarse, 0.1 m/s to 10 mm: energy as the ligament separates"),
    ("law_exponential_softening", "laws", "petersson_beam_coarse.toml",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "exponential softening, the scenario's law (= petersson_coarse_slow)"),
    ("law_petersson_bilinear", "laws", "petersson_beam_coarse.toml@petersson_bilinear",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "Petersson's bilinear softening, same G_F, f_t and K"),
    ("law_linear_softening", "laws", "petersson_beam_coarse.toml@linear_softening",
     ("loads.0.time_function.value=@V_SLOW", "loads.0.time_function.duration=@T_SLOW", "time.end=@END_SLOW",
      "time.output_interval=1.0e-4"), "linear softening, same G_F, f_t and K"),
    ("dcb_coarse", "dcb", "dcb_mode1_coarse.toml", (), "coarse DCB (the test)"),
    ("dcb_full_fast", "dcb", "dcb_mode1.toml",
     ("loads.0.time_function.value=0.25", "loads.1.time_function.value=0.25", "loads.0.time_function.duration=0.0015",
      "loads.1.time_function.duration=0.0015", "time.end=0.01075", "output.field_interval=0.001075"),
     "full mesh, loading twice as fast"),
    ("dcb_full", "dcb", "dcb_mode1.toml", (), "the full DCB scenario"),
    ("dcb_separation", "dcb_other", "dcb_mode1_coarse.toml", ("time.end=0.0075", "output.field_interval=0.00075"),
     "coarse DCB opened to 7 mm: the interface separated up to the held far end"),
]
#: the scenario files the cases start from
BASES = ("petersson_beam.toml", "petersson_beam_coarse.toml", "dcb_mode1.toml", "dcb_mode1_coarse.toml")


# ============================================================================ running a case
def run_case(scenario: Path, out: Path, overrides=(), threads: int = 1, log=print) -> dict:
    """``gdem run scenario --out out --set ...`` in a subprocess with ``threads`` numba threads;
    returns its summary with ``wall_time_measured_s`` and ``cpu_time_s`` (user + system of the
    child) added."""
    cmd = [sys.executable, "-m", "gdem_fracture", "run", str(scenario), "--out", str(out), "--no-progress"]
    for o in overrides:
        cmd += ["--set", o]
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    log("  $ gdem " + " ".join(cmd[3:]))
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"run failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stdout[-2000:]}")
    summ = json.loads((Path(out) / "summary.json").read_text())
    summ["wall_time_measured_s"] = wall
    summ["cpu_time_s"] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    (Path(out) / "summary.json").write_text(json.dumps(summ, indent=2) + "\n")
    return summ


# ============================================================================ law variants
def _mode_one_of(b: dict) -> tuple[float, float, float]:
    """(G_Ic, strength, G_IIc / G_Ic) of a [bond] table (or a region's parameters over it)."""
    law = b["law"]
    if law == "bilinear":
        return float(b["G_Ic"]), float(b["strength_normal"]), float(b["G_IIc"]) / float(b["G_Ic"])
    if law == "linear_softening":
        return 0.5 * float(b["sigma_c"]) * float(b["delta_c"]), float(b["sigma_c"]), float(b.get("kappa", 1.0))
    if law in ("petersson_bilinear", "exponential_softening"):
        return float(b["G_c"]), float(b["sigma_c"]), float(b.get("kappa", 1.0))
    raise ValueError(f"no mode-I rule for bond law {law!r}")


def _law_table(law: str, G: float, N: float, kappa: float, stiffness) -> dict:
    if law == "linear_softening":
        return dict(law="linear_softening", sigma_c=N, delta_c=2 * G / N, beta=1.0, kappa=kappa,
                    stiffness=stiffness, penalty=stiffness)
    if law in ("petersson_bilinear", "exponential_softening"):
        return dict(law=law, sigma_c=N, G_c=G, kappa=kappa, stiffness=stiffness, penalty=stiffness)
    if law == "bilinear":
        return dict(law="bilinear", stiffness=stiffness, strength_normal=N, strength_shear=N * math.sqrt(kappa),
                    G_Ic=G, G_IIc=kappa * G, bk_eta=2.0)
    if law == "exponential":
        return dict(law="exponential", sigma_max=N, delta_n=G / (math.e * N), beta=1.0, failure_ratio=10.0)
    raise ValueError(law)


def law_variant(doc: dict, law: str) -> dict:
    """The scenario document with its bond law replaced by ``law`` at the same mode-I fracture
    energy G_Ic, strength and ratio G_IIc / G_Ic, on every region too: the laws with an elastic
    branch keep the penalty stiffness K (bilinear: shear strength N sqrt(G_IIc / G_Ic), Turon's
    consistency, BK exponent 2); the exponential (Xu-Needleman) law has no separate stiffness,
    k0 = e sigma_max / delta_n = e^2 sigma_max^2 / G follows from G and the strength."""
    d = copy.deepcopy(doc)
    b = d["bond"]
    if b["law"] == law:
        return d
    new = _law_table(law, *_mode_one_of(b), b.get("stiffness"))
    regions = []
    for r in b.get("regions", []):
        over = {**b, **r["parameters"]}
        full = _law_table(law, *_mode_one_of(over), over.get("stiffness"))
        regions.append({**{k: v for k, v in r.items() if k != "parameters"},
                        "parameters": {k: v for k, v in full.items() if k != "law" and new.get(k) != v}})
    d["bond"] = {**new, **({"unbonded": b["unbonded"]} if "unbonded" in b else {}),
                 **({"regions": regions} if regions else {})}
    d["scenario"]["name"] = f"{d['scenario']['name']}_{law}"
    return d


def to_toml(doc: dict) -> str:
    """A scenario document (dict of sections) as TOML text (the bad-input catalogue's writer)."""
    from gdem_fracture.error_catalogue import dump_toml

    return dump_toml(doc)


def _loading(doc: dict) -> tuple[float, float, float]:
    tf = doc["loads"][0]["time_function"]
    return float(tf["value"]), float(tf["duration"]), float(doc["time"]["end"])


def _case_overrides(overrides, docs) -> list[str]:
    full, coarse = docs["petersson_beam.toml"], docs["petersson_beam_coarse.toml"]
    vs, ts, es = _loading(full)
    vf, tf, ef = _loading(coarse)
    sub = {"@V_SLOW": vs, "@T_SLOW": ts, "@END_SLOW": es, "@V_FAST": vf, "@T_FAST": tf, "@END_FAST": ef}
    out = []
    for o in overrides:
        k, val = o.split("=", 1)
        out.append(f"{k}={sub[val]!r}" if val in sub else o)
    return out


# ============================================================================ the campaign
def benchmarks(work: Path, scenarios: Path, doc: Path, only=(), run: bool = True, render: bool = True,
               log=print) -> list[dict]:
    """Run (or collect) every case of CASES, report on each and write ``doc`` with its figures."""
    import tomllib

    from gdem_fracture.report.fracture import report

    work, scenarios, doc = Path(work), Path(scenarios), Path(doc)
    fig_dir = doc.parent / "figures" / "fracture"
    docs = {n: tomllib.loads((scenarios / n).read_text()) for n in BASES}
    rows = []
    for name, group, scen, overrides, what in CASES:
        out = work / name
        if name == "law_exponential_softening" and not (out / "summary.json").exists():
            out = work / "petersson_coarse_slow"  # the same run
        ov = _case_overrides(overrides, docs)
        path = scenarios / scen
        if "@" in scen:  # a law variant: written next to its run
            base, law = scen.split("@")
            out.mkdir(parents=True, exist_ok=True)
            path = out / f"{Path(base).stem}_{law}.toml"
            path.write_text(to_toml(law_variant(docs[base], law)))
        if run and (not only or name in only) and out.name == name:
            log(f"[{name}] {what}")
            run_case(path, out, ov, log=log)
        if not (out / "summary.json").exists():
            log(f"[{name}] no finished run in {out}: skipped")
            continue
        res = report(out, render=render)
        summ = json.loads((out / "summary.json").read_text())
        rows.append({"name": name, "group": group, "scenario": scen, "overrides": ov, "what": what,
                     "dir": str(out), "res": res, "cpu_time_s": summ.get("cpu_time_s"),
                     "wall_time_s": summ.get("wall_time_measured_s", summ.get("wall_time_s"))})
        for f in res.get("figures", []):
            src = out / f
            if src.exists():
                fig_dir.mkdir(parents=True, exist_ok=True)
                (fig_dir / f"{name}_{f}").write_bytes(src.read_bytes())
    if not rows:  # never overwrite the page with an empty one
        log(f"no finished run in {work}: {doc} left as it is")
        return rows
    write_benchmark_doc(rows, doc, scenarios)
    return rows


def _fmt(x, spec="+.1%"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, spec)


def _plot_error_vs_time(rows, fig_dir: Path) -> Path | None:
    from gdem_fracture.report.fracture_plots import _plt, save

    pts = [r for r in rows if r["group"] == "petersson"]
    if not pts:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for key, mk, lab in (("load_error_0365", "o", "0.365 mm (774 N)"), ("load_error_0607", "s", "0.607 mm (598 N)")):
        for r in pts:
            e = r["res"].get(key)
            t = r["cpu_time_s"] or r["wall_time_s"]
            if e is not None and math.isfinite(e):
                ax.plot(t, abs(e) * 100, mk, color="C0" if key.endswith("0365") else "C1")
                ax.annotate(r["name"].replace("petersson_", ""), (t, abs(e) * 100), fontsize=7,
                            textcoords="offset points", xytext=(4, 3))
        ax.plot([], [], mk, color="C0" if key.endswith("0365") else "C1", label=lab)
    ax.axhline(5.0, color="crimson", lw=0.8, ls="--", label="5 % floor")
    ax.set_xscale("log")
    ax.set_xlabel("run time, CPU s (1 thread)")
    ax.set_ylabel("|load error| (%)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("Petersson beam: error against run time")
    return save(fig, fig_dir / "petersson_error_vs_time.png")


def _plot_overlay(rows, group, path, xlabel, title) -> Path | None:
    from gdem_fracture.reference.fracture import PETERSSON, dcb_load_displacement
    from gdem_fracture.report.fracture import gauge, load_curve, read_run
    from gdem_fracture.report.fracture_plots import _plt, save

    sel = [r for r in rows if r["group"] == group]
    if not sel:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for r in sel:
        data = read_run(r["dir"])
        if group != "dcb":
            x, P = gauge(data, "deflection"), load_curve(data, "load")
        else:
            x, P = gauge(data, "opening"), load_curve(data, "load_top")
        ax.plot(x * 1e3, P, lw=1.2, label=r["name"])
    if group != "dcb":
        if all(r["res"]["published_reference"]["available"] for r in sel):
            for d, p in PETERSSON["points"]:
                ax.errorbar(d * 1e3, p, yerr=0.05 * p, fmt="o", color="crimson", capsize=4)
    else:
        res = sel[0]["res"]
        g = res["geometry"]
        dd = np.linspace(1e-7, max(gauge(read_run(sel[0]["dir"]), "opening").max(), 1e-6), 300)
        ax.plot(dd * 1e3, dcb_load_displacement(dd, g["crack_length"], res["E_beam_theory"], g["width"],
                                                g["arm_thickness"], res["G_c"]), "k--", lw=1.0,
                label="corrected beam theory")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("load (N)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(title)
    return save(fig, path)


def write_benchmark_doc(rows, doc: Path, scenarios: Path = Path("scenarios")) -> Path:
    doc = Path(doc)
    fig_dir = doc.parent / "figures" / "fracture"
    fig_dir.mkdir(parents=True, exist_ok=True)
    figs = [_plot_error_vs_time(rows, fig_dir),
            _plot_overlay(rows, "petersson", fig_dir / "petersson_overlay.png", "mid-span deflection (mm)",
                          "Petersson beam: all runs"),
            _plot_overlay(rows, "dcb", fig_dir / "dcb_overlay.png", "opening (mm)", "DCB: mesh sizes"),
            _plot_overlay(rows, "laws", fig_dir / "petersson_laws.png", "mid-span deflection (mm)",
                          "Petersson beam (coarse mesh, full loading): three laws at equal G_F")]
    L = ["# Fracture benchmarks: error against run time", "",
         f"<!-- Generated by `{COMMAND}` (study.fracture_campaign.write_benchmark_doc). Do not edit by hand. -->", "",
         f"Generated by `{COMMAND}` on {time.strftime('%Y-%m-%d')} (runs every case in `--work`, default "
         "`results/fracture_benchmarks`; `--only NAME,...` reruns some, `--no-run` rewrites this page from the "
         "finished runs). Each case is a plain `gdem run` of a scenario "
         f"in `{scenarios}/` (with the `--set` overrides listed) on one numba thread; the numbers are the "
         "`fracture` block the run writes into its summary.json. *CPU* is the run's "
         "user + system time, *wall* its elapsed time (the machine was shared, so wall >= CPU). "
         "Errors are signed (run - reference) / reference.", ""]
    pet = [r for r in rows if r["group"] in ("petersson", "petersson_other", "laws")]
    if pet:
        L += ["## Petersson notched beam (reference: 774 N at 0.365 mm, 598 N at 0.607 mm, 5 %)", "",
              "| case | what | tets | steps | 0.365 mm | 0.607 mm | peak (N) | vs implicit same law, 0.365 / 0.607 / peak | "
              "KE/U pre-peak | added mass | damping / ext. work | dissipated / G_F A_lig (off the hinge) | energy on ligament | "
              "balance | CPU s | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in pet:
            e = r["res"]
            L.append(f"| {r['name']} | {r['what']} | {e.get('n_tets')} | {e.get('n_steps')} | "
                     f"{_fmt(e.get('load_error_0365'))} | {_fmt(e.get('load_error_0607'))} | "
                     f"{e.get('peak_load_N', float('nan')):.0f} | {_fmt(e.get('run_vs_cohesive_reference_0365'))} / "
                     f"{_fmt(e.get('run_vs_cohesive_reference_0607'))} / {_fmt(e.get('run_vs_cohesive_reference_peak'))} | "
                     f"{_fmt(e.get('kinetic_ratio_prepeak'), '.1%')} | {_fmt(e.get('added_mass_fraction'), '.1%')} | "
                     f"{_fmt(e.get('damping_work_over_external'), '.1%')} | {_fmt(e.get('dissipated_over_GF_ligament'), '.3f')} ({_fmt(e.get('dissipated_over_GF_ligament_off_hinge'), '.3f')}) | "
                     f"{_fmt(e.get('ligament_energy_share'), '.0%')} | {_fmt(e.get('energy_balance_error'), '.1e')} | "
                     f"{_fmt(r['cpu_time_s'], '.0f')} | {_fmt(r['wall_time_s'], '.0f')} |")
        ref = next((r["res"].get("cohesive_reference") for r in pet
                    if (r["res"].get("cohesive_reference") or {}).get("available")), None)
        if ref:
            L += ["", f"Implicit continuum computation of the same cohesive law ({ref['softening']} softening, mesh "
                  f"{ref['mesh']['element_size']:g} / {ref['mesh']['band_size']:g} m): {ref['load_0365']:.0f} N at 0.365 mm, "
                  f"{ref['load_0607']:.0f} N at 0.607 mm, peak {ref['peak_load_N']:.0f} N "
                  f"(`reference.cohesive_beam.cohesive_reference`)."]
        L += ["", "*dissipated / G_F A_lig*: the energy the bonds dissipated over G_F x the ligament area; in "
              "brackets over G_F x the part of the ligament off the hinge. In three-point bending the two halves "
              "rotate about the top line under the load, whose node pairs stay closed (in compression), so the "
              "ligament never separates completely: the hinge holds "
              + ", ".join(sorted({f"{r['res']['ligament_hinge_share']:.2%}" for r in pet
                                  if r["res"].get("ligament_hinge_share") is not None}))
              + " of the ligament's (lumped) area on these meshes, and the separation case shows the rest "
              "dissipating G_F x its area."]
        L.append("")
    dcb = [r for r in rows if r["group"] in ("dcb", "dcb_other")]
    if dcb:
        L += ["## Mode-I DCB (reference: corrected beam theory, a + 0.64 h)", "",
              "| case | what | tets | steps | peak vs CBT: raw maximum / averaged over 0.1 mm of opening | "
              "exponent (-0.5) | branch load error (mean) | "
              "dissipated / G_c B (L - a0) | KE/U pre-peak | balance | CPU s | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in dcb:
            e = r["res"]
            L.append(f"| {r['name']} | {r['what']} | {e.get('n_tets')} | {e.get('n_steps')} | {_fmt(e.get('peak_error'))} / "
                     f"{_fmt(e.get('peak_error_smoothed'))} | "
                     f"{_fmt(e.get('propagation_exponent'), '.3f')} | {_fmt(e.get('propagation_load_error_mean'), '.1%')} | "
                     f"{_fmt(e.get('dissipated_over_Gc_interface'), '.3f')} | {_fmt(e.get('kinetic_ratio_prepeak'), '.1%')} | "
                     f"{_fmt(e.get('energy_balance_error'), '.1e')} | {_fmt(r['cpu_time_s'], '.0f')} | "
                     f"{_fmt(r['wall_time_s'], '.0f')} |")
        L.append("")
    L += ["## Figures", ""]
    for f in figs:
        if f is not None:
            L.append(f"![{f.stem}](figures/fracture/{f.name})")
    for r in rows:
        for f in ("load_deflection.png", "damage.png"):
            if (fig_dir / f"{r['name']}_{f}").exists():
                L.append(f"![{r['name']} {f}](figures/fracture/{r['name']}_{f})")
    L += ["", "## Cases", ""]
    for r in rows:
        base, _, law = r["scenario"].partition("@")
        L.append(f"* `{r['name']}`: `gdem run {scenarios}/{base}" + "".join(f" --set '{o}'" for o in r["overrides"])
                 + "`" + (f", bond law replaced by `{law}` (`study.fracture_campaign.law_variant`)" if law else ""))
    doc.write_text("\n".join(L) + "\n")
    return doc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=COMMAND, description="Fracture benchmark campaign (Petersson beam, DCB): "
                                 "error against run time, written to a Markdown page.")
    ap.add_argument("--work", default="results/fracture_benchmarks", help="folder for the runs")
    ap.add_argument("--scenarios", default="scenarios", help="folder of the base scenarios")
    ap.add_argument("--doc", default="docs/fracture-benchmarks.md", help="the page to write")
    ap.add_argument("--only", default="", help="comma-separated case names to (re)run")
    ap.add_argument("--no-run", action="store_true", help="only collect finished runs and write the page")
    ap.add_argument("--no-render", action="store_true")
    args = ap.parse_args(argv)
    only = [c for c in args.only.split(",") if c]
    benchmarks(Path(args.work), Path(args.scenarios), Path(args.doc), only=only, run=not args.no_run,
               render=not args.no_render)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
