"""The ``gdem`` command.

    gdem run SCENARIO.toml [--set section.key=value ...] [--out DIR] [--overwrite] [--no-progress] [--force] [--debug]
    gdem run --resume DIR [--set time.end=...]   (continue a stopped run from its checkpoint)
    gdem check SCENARIO.toml [--set ...] [--force]   (validate, estimate steps, wall time and memory)
    gdem study STUDY.toml [--quick] [--out DIR] [--reuse]   (the thesis reproduction study, issue 3)
    gdem advise SCENARIO.toml [--target-softening 0.005] [--set ...]

check and run refuse an implausible scenario before it costs anything (more than 1e9 steps, 7 days
of estimated wall time, the RAM available, 1e7 tets asked of a mesh generator, a bond stiffness at
or below 1e-6 E per metre: the unit trap); the limits are GDEM_MAX_STEPS, GDEM_MAX_WALL_HOURS,
GDEM_MAX_MEMORY_GB and GDEM_MAX_TETS, --force goes on with a warning (gdem_fracture/plausibility.py).

Exit codes: 0 success, 2 bad input (one line, no traceback; --debug shows it; also a bond law that
raises or returns NaN during the run, named with the bond, opening and time),
3 run stopped as unstable (results written so far are kept), 130 interrupted by SIGINT (Ctrl-C),
143 stopped by SIGTERM (results, summary and a checkpoint kept: continue with --resume DIR).
"""
from __future__ import annotations

import argparse
import sys
import traceback

from pathlib import Path

from constitutive.errors import LawError
from gdem_fracture.errors import EXIT_OK, GdemError, InputError, as_gdem_error


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gdem", description="Galerkin-DEM bonded-particle engine")
    sub = p.add_subparsers(dest="command", required=True)
    for name, help_ in (("run", "run a scenario"), ("check", "validate a scenario and its mesh, run nothing")):
        c = sub.add_parser(name, help=help_)
        c.add_argument("scenario", nargs="?" if name == "run" else None, help="scenario TOML file")
        c.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override a scenario value (repeatable), e.g. --set bond.stiffness.multiple_of_E=10")
        c.add_argument("--debug", action="store_true", help="show the traceback of errors")
        c.add_argument("--force", action="store_true",
                       help="go on beyond the plausibility limits (steps, wall time, memory, mesh size, a unit-trap "
                       "bond stiffness; gdem_fracture/plausibility.py), with a warning")
        if name == "run":
            c.add_argument("--out", default=None, help="output folder (default results/<scenario name>)")
            c.add_argument("--no-progress", action="store_true", help="no progress bar")
            c.add_argument("--resume", metavar="DIR", default=None,
                           help="continue the run whose results are in DIR from its last checkpoint "
                           "(--set may then only extend time.end or change output/checkpoint intervals)")
            c.add_argument("--overwrite", action="store_true",
                           help="replace the results of an earlier run in the --out folder (fields/ included)")
    c = sub.add_parser("study", help="run a study file (e.g. scenarios/thesis_study.toml) and write its report")
    c.add_argument("study", help="study TOML file")
    c.add_argument("--quick", action="store_true", help="run the study's quick variant ([study] quick)")
    c.add_argument("--out", default=None, help="put runs, report and figures under DIR")
    c.add_argument("--reuse", action="store_true",
                   help="keep runs already finished with the same scenario; rerun only the rest, rewrite the report")
    c.add_argument("--debug", action="store_true", help="show the traceback of errors")
    c = sub.add_parser("advise", help="predict bond softening and time-step cost of a scenario, pick K")
    c.add_argument("scenario", help="scenario TOML file")
    c.add_argument("--target-softening", type=float, default=0.005, metavar="S",
                   help="wanted 1 - E_eff/E (default 0.005 = 0.5 %%)")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario value (repeatable)")
    c.add_argument("--no-static", action="store_true", help="skip the static solve (S formula only)")
    c.add_argument("--debug", action="store_true", help="show the traceback of errors")
    return p


def _study(args) -> int:
    from gdem_fracture.study import run_study

    run_study(args.study, quick=args.quick, out=args.out, reuse=args.reuse)
    return EXIT_OK


def _advise(args) -> int:
    from gdem_fracture.advisor import advise, format_advice

    print(format_advice(advise(args.scenario, args.overrides, target_softening=args.target_softening,
                               static=not args.no_static, log=lambda *a: None)))
    return EXIT_OK


def _check(args) -> int:
    import numpy as np

    from gdem_fracture.loads.nodal import resolve_loads
    from gdem_fracture.model_builder import build_model
    from gdem_fracture.run import choose_time_step
    from gdem_fracture.scenario import load_scenario

    from gdem_fracture.plausibility import check_plausible, describe_cost

    scenario = load_scenario(args.scenario, args.overrides)
    check_plausible(scenario, force=args.force)  # a mesh target or a user dt beyond the limits: before meshing
    model = build_model(scenario)
    import numba

    from gdem_fracture.kernels import threads_for

    numba.set_num_threads(threads_for(model.system.n_tets))  # as gdem run: a small scene on one thread
    resolve_loads(model.system, scenario.loads)
    scaled = ""
    if scenario.time.mass_scaling_dt:
        from gdem_fracture.stable_dt import mass_scaling

        info = mass_scaling(model.system, scenario.time.mass_scaling_dt, scenario.time.safety_factor)
        scaled = f" (mass scaling added {info['added_fraction']:.2%} of the mass)"
    from gdem_fracture.run import resolve_gauges

    resolve_gauges(model.system, scenario.output.gauges)
    check_plausible(scenario, model.system, force=args.force)  # steps (Gershgorin), memory, stiffness: before the Lanczos
    dt, stable = choose_time_step(scenario, model.system)
    s = model.system
    if scenario.output.sections:
        from gdem_fracture.sampling import section_average_matrix

        section_average_matrix(s.mesh, s.cells, s.n_nodes, scenario.output.section_axis, scenario.output.sections)
    n_steps = int(np.ceil(scenario.time.end / dt * (1 - 1e-12)))
    cost = check_plausible(scenario, s, dt, n_steps, force=args.force, warn=None)
    print(f"{scenario.name}: valid. {s.n_tets} tets, {s.n_bonds} bonds ({s.kind}); {stable.describe()}; "
          f"dt = {dt:.4g} s{scaled}, {n_steps} steps to t = {scenario.time.end:g} s")
    print(f"  {describe_cost(cost)}")
    return EXIT_OK


def _run(args) -> int:
    """gdem run: exactly the Python API's Simulation.from_toml(...).run(...) (or Simulation.resume)."""
    from gdem_fracture.api import Simulation

    if args.resume is None and args.scenario is None:
        raise InputError("gdem run needs a scenario file or --resume DIR",
                         "write gdem run SCENARIO.toml, or gdem run --resume RESULTS_DIR")
    if args.resume is not None and args.scenario is not None:
        raise InputError("gdem run takes a scenario file or --resume DIR, not both (a resumed run keeps the scenario "
                         "it started with)", f"write gdem run --resume {args.resume} alone, or gdem run "
                         f"{args.scenario} --out NEWDIR for a new run")
    if args.resume is not None:
        sim, out = Simulation.resume(args.resume, args.overrides), Path(args.resume)
    else:
        sim = Simulation.from_toml(args.scenario, args.overrides)
        out = Path(args.out) if args.out else Path("results") / sim.scene.name
    # --force reaches the plausibility checks of the run (gdem_fracture/plausibility.py)
    sim.run(progress=False if args.no_progress else None, out=out, log=print, overwrite=args.overwrite,
            **({"force": True} if args.force else {}))
    return EXIT_OK


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "check":
            return _check(args)
        if args.command == "study":
            return _study(args)
        if args.command == "advise":
            return _advise(args)
        return _run(args)
    except (GdemError, LawError) as exc:  # a law error (constitutive's own type) is an input error
        if args.debug:
            traceback.print_exc()
        exc = as_gdem_error(exc)
        print(f"gdem: error: {exc.one_line()}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:  # Ctrl-C before a run started (a run itself turns it into RunInterrupted)
        if args.debug:
            traceback.print_exc()
        print("gdem: interrupted (Ctrl-C) before anything was written.", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
