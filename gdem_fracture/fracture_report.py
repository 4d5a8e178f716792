"""Former home of the fracture report; kept as a command-line front-end and for old imports.

The pieces now live where they belong:

* :mod:`gdem_fracture.reference.cohesive_beam` -- the implicit cohesive-crack reference of the
  notched beam (any span, depth, notch);
* :mod:`gdem_fracture.report.fracture` (+ ``fracture_plots``) -- the report of a finished run,
  which ``gdem run`` writes itself at the end of a notched-beam or DCB run (the ``fracture``
  block of summary.json);
* :mod:`gdem_fracture.study.fracture_campaign` -- the benchmark campaign that writes
  docs/fracture-benchmarks.md.

The crack path (bonds off the ligament / interface stronger) is a scenario key,
``[[bond.regions]]`` (docs/method.md), not a patch of the engine.

Command line (same as before)::

    python -m gdem_fracture.fracture_report RUN_DIR [RUN_DIR ...]      # report on finished runs
    python -m gdem_fracture.fracture_report --run SCENARIO [--out DIR] [--set K=V ...]
        [--crack-path GROUP --bulk-factor F]                          # gdem run, then the report
    python -m gdem_fracture.fracture_report --benchmarks [--work DIR]   # the campaign

``--crack-path GROUP --bulk-factor F`` adds a ``[[bond.regions]]`` entry to the scenario (every
face off GROUP gets F x the law's strengths and fracture energies) through ``--set`` overrides;
the fracture scenarios already carry theirs.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from gdem_fracture.reference.cohesive_beam import REFERENCE_MESH, cohesive_reference  # noqa: F401
from gdem_fracture.report.fracture import (  # noqa: F401
    dcb_analysis,
    gauge,
    jsonable,
    load_curve,
    notched_beam_analysis,
    read_run,
    report,
)

#: bond parameters that scale a law's strength / fracture energy (the stiffness is kept)
_STRENGTHS = {"bilinear": ("strength_normal", "strength_shear", "G_Ic", "G_IIc"),
              "linear_softening": ("sigma_c",), "petersson_bilinear": ("sigma_c", "G_c"),
              "exponential_softening": ("sigma_c", "G_c")}


def bulk_parameters(law_name: str, params: dict, factor: float) -> dict:
    """Bond parameters for the bonds OFF a crack path: ``factor`` x the strengths (and, for laws
    with a fracture energy parameter, x the fracture energy), the elastic stiffness kept. The
    exponential (Xu-Needleman) law has no separate stiffness: its bulk bonds get sigma_max x
    factor and delta_n / factor (k0 x factor^2, same G_c), so they are also stiffer."""
    if law_name in _STRENGTHS:
        return {k: factor * float(params[k]) for k in _STRENGTHS[law_name]}
    if law_name == "exponential":
        return {"sigma_max": factor * float(params["sigma_max"]), "delta_n": float(params["delta_n"]) / factor}
    raise ValueError(f"no bulk rule for bond law {law_name!r}")


def crack_path_overrides(scenario, overrides, group: str, factor: float) -> list[str]:
    """``--set`` overrides that append a [[bond.regions]] entry: every face off face group
    ``group`` gets :func:`bulk_parameters` (``factor`` x stronger)."""
    from gdem_fracture.scenario import load_scenario
    from gdem_fracture.scenario.overrides import apply_overrides
    from gdem_fracture.scenario.loader import read_toml

    sc = load_scenario(scenario, overrides)
    n = len(apply_overrides(read_toml(Path(scenario)), overrides).get("bond", {}).get("regions", []))
    bulk = bulk_parameters(sc.bond.law, sc.bond.parameters, factor)
    inline = ", ".join(f"{k} = {v!r}" for k, v in bulk.items())
    return [f'bond.regions.{n}.name="crack_path_bulk"', f'bond.regions.{n}.faces={{ group = "{group}" }}',
            f"bond.regions.{n}.outside=true", f"bond.regions.{n}.parameters={{ {inline} }}"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gdem_fracture.fracture_report",
                                 description="Fracture report (Petersson beam, DCB) and its benchmark campaign.")
    ap.add_argument("runs", nargs="*", help="finished run folders to report on")
    ap.add_argument("--benchmarks", action="store_true", help="run the benchmark campaign "
                    "(python -m gdem_fracture.study.fracture_campaign) and write docs/fracture-benchmarks.md")
    ap.add_argument("--work", default="results/fracture_benchmarks", help="folder for the benchmark runs")
    ap.add_argument("--only", default="", help="comma-separated benchmark case names to (re)run")
    ap.add_argument("--no-run", action="store_true", help="benchmarks: only collect finished runs and write the doc")
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--run", metavar="SCENARIO", help="run SCENARIO (like gdem run) then report on it")
    ap.add_argument("--out", help="--run: output folder (default results/<scenario name>)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="--run: scenario override")
    ap.add_argument("--crack-path", metavar="GROUP", help="--run: add a [[bond.regions]] entry: the bonds off "
                    "face group GROUP get --bulk-factor x their strength and fracture energy")
    ap.add_argument("--bulk-factor", type=float, default=4.0)
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args(argv)
    if args.run:
        from gdem_fracture.run import run_scenario
        from gdem_fracture.scenario import load_scenario

        overrides = list(args.set)
        if args.crack_path:
            overrides += crack_path_overrides(args.run, overrides, args.crack_path, args.bulk_factor)
        out = Path(args.out) if args.out else Path("results") / load_scenario(args.run, overrides).name
        run_scenario(args.run, overrides, out=out, progress=args.progress)
        args.runs = [str(out)] + list(args.runs)
    if args.benchmarks:
        from gdem_fracture.study.fracture_campaign import benchmarks

        only = [c for c in args.only.split(",") if c]
        benchmarks(Path(args.work), Path("scenarios"), Path("docs/fracture-benchmarks.md"), only=only,
                   run=not args.no_run, render=not args.no_render)
    for r in args.runs:
        res = report(r, render=not args.no_render)
        print(json.dumps(jsonable({k: v for k, v in res.items() if k != "crack_history"}), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
