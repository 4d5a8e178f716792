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
    """gdem check: exactly the Python API's Simulation.from_toml(...).check()."""
    from gdem_fracture.api import Simulation
    from gdem_fracture.plausibility import describe_cost

    sim = Simulation.from_toml(args.scenario, args.overrides)
    c = sim.check(force=args.force)
    scaled = f" (mass scaling added {c['mass_scaling']['added_fraction']:.2%} of the mass)" if c["mass_scaling"] else ""
    print(f"{sim.scene.name}: valid. {c['n_tets']} tets, {c['n_bonds']} bonds ({c['mode']}); {c['limited_by']}; "
          f"dt = {c['dt']:.4g} s{scaled}, {c['n_steps']} steps to t = {sim.scene.time.end:g} s")
    print(f"  {describe_cost(c['cost'])}")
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
