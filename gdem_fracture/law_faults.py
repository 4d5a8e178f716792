"""Law faults: when a run's forces raise or go non-finite, is the bond law to blame?

The integrator (``gdem_fracture.integrator``) calls :func:`law_fault_from_exception` when the
force kernels raise and :func:`law_fault_at_nan` when the ledger finds a non-finite state; for a
user law it keeps a copy of the last sane state at each output step (:func:`keep_for_diagnosis`)
so that the last output interval can be replayed to the first bad step. A law that raises, or
returns NaN from a finite opening, is named with the bond, the opening and the time
(:class:`LawFaultError`, exit code 2); anything else stays the integrator's own instability
message.
"""
from __future__ import annotations

import numpy as np

from gdem_fracture.errors import EXIT_INPUT_ERROR, UnstableRunError

_sum = np.add.reduce


class LawFaultError(UnstableRunError):
    """The bond law raised, or returned NaN from a finite opening: the law's fault, not the time
    step's. Bad input (exit code 2); like an unstable run, the results written so far are kept."""

    exit_code = EXIT_INPUT_ERROR


#: largest state copy kept for replaying the last output interval (u, v, f and the law state)
DIAG_MAX_BYTES = 1.0e9
#: a replay (or a search over the bonds) longer than this is not tried
DIAG_MAX_REPLAY_STEPS = 20_000
DIAG_MAX_SECONDS = 20.0
_LAW_FIX = ("fix the law file: traction() must return 3 + n_state finite numbers for every opening and state "
            "(call it at that opening, or drive it with constitutive.point_driver.drive; docs/howto-user-law.md); "
            "the results so far are kept")


def _is_user_law(law) -> bool:
    """A law not among the built-in ones (a law file, or a law object given from Python)."""
    import constitutive

    return law is not None and not constitutive.is_builtin(law)


def _law_label(law) -> str:
    from gdem_fracture.kernels.codegen import _law_where

    return f"bond law '{law.name}'{_law_where(law)}"


def bond_openings(system, u, idx, in_frame: bool | None = None) -> np.ndarray:
    """(k, 3, 3) openings the law sees at bonds ``idx``, per node pair: (dn, ds1, ds2) in the bond
    frame (the mid-surface frame of the generated kernels), or global (dx, dy, dz) for a
    frame-free law (``in_frame`` True: in the bond frame whatever the law); owner view (partner
    minus owner)."""
    nodes = system.assembly.bonds.nodes[idx]
    q, p = nodes[:, 0, :], nodes[:, 1, :]  # (k, 3)
    d = u[:, p] - u[:, q]  # (3, k, 3)
    if system.law.frame_free if in_frame is None else not in_frame:
        return np.moveaxis(d, 0, -1)
    X = system.reference
    m = X[:, q] + 0.5 * (u[:, q] + u[:, p])
    e1, e2 = m[:, :, 1] - m[:, :, 0], m[:, :, 2] - m[:, :, 0]  # (3, k)
    with np.errstate(all="ignore"):
        n = np.cross(e1.T, e2.T).T
        n /= np.sqrt((n * n).sum(axis=0))
        a = e1 / np.sqrt((e1 * e1).sum(axis=0))
        b = np.cross(n.T, a.T).T
    return np.stack([(d * n[:, :, None]).sum(0), (d * a[:, :, None]).sum(0), (d * b[:, :, None]).sum(0)], axis=-1)


def _evaluate_law(law, args, opening) -> str | None:
    """What is wrong with the law's plain-Python traction at ``args``, or None."""
    import math

    try:
        with np.errstate(all="ignore"):
            out = law.traction(*args)
        values = [float(x) for x in out]
    except Exception as exc:  # noqa: BLE001 - the user's code: any exception is its fault
        return f"raised {type(exc).__name__}: {exc}"
    if not (all(math.isfinite(float(a)) for a in args) and max(abs(float(o)) for o in opening) < 1.0):
        return None  # a blown-up state (openings of metres, or overflowing): the step's fault, not the law's
    names = ["tn", "ts1", "ts2"] + [s.name for s in law.state]
    nan = [nm for nm, x in zip(names, values) if math.isnan(x)]
    if nan:
        return f"returned NaN ({', '.join(nan)})"
    big = [nm for nm, x in zip(names, values) if math.isinf(x)]
    if big:
        return f"returned an infinite {', '.join(big)}"
    return None


def find_faulty_bond(system, u, state, candidates, seconds: float = 2.0):
    """(bond, pair, opening, what) of the first of ``candidates`` (largest openings first) where the
    law's plain-Python traction raises or returns NaN, with law state ``state``; None if none does
    within ``seconds``."""
    import time

    law = system.law
    candidates = np.asarray(candidates, dtype=np.int64)
    if candidates.size == 0:
        return None
    op = bond_openings(system, u, candidates)
    with np.errstate(invalid="ignore"):
        order = np.argsort(-np.nan_to_num(np.abs(op).max(axis=(1, 2)), nan=-1.0), kind="stable")
    params = [system.law_parameters[p.name] for p in law.parameters]
    ns = len(law.state)
    t0 = time.perf_counter()
    for j in order:
        b = int(candidates[j])
        pv = [float(np.asarray(v).ravel()[b]) if np.ndim(v) > 0 else float(v) for v in params]
        for i in range(3):
            opening = tuple(float(x) for x in op[j, i])
            args = (*opening, *pv, *(float(state[k, i, b]) for k in range(ns)))
            what = _evaluate_law(law, args, opening)
            if what is not None:
                return b, i, opening, what
        if time.perf_counter() - t0 > seconds:
            return None
    return None


def _where_text(law, hit, s) -> str:
    at = f"t = {s.time:.6g} s (step {s.step})"
    if hit is None:
        return f" at {at} (the bond was not identified)"
    b, i, opening, _ = hit
    names = "(dx, dy, dz), global axes" if law.frame_free else "(dn, ds1, ds2)"
    return f" at bond {b} (node pair {i}), opening {names} = ({', '.join(f'{x:.4g}' for x in opening)}) m, {at}"


def _raised_in_law(exc, law) -> bool:
    """Whether ``exc``'s traceback passes through the law's source file (numba keeps the frame)."""
    import inspect
    import traceback
    from pathlib import Path

    files = set()
    for fn in (law.traction, law.energy):
        try:
            files.add(str(Path(inspect.getsourcefile(fn)).resolve()))
        except (TypeError, OSError):
            pass
    for frame in traceback.extract_tb(exc.__traceback__):
        try:
            if str(Path(frame.filename).resolve()) in files:
                return True
        except OSError:
            pass
    return False


def law_fault_from_exception(integ, exc) -> None:
    """Raise the law's fault for ``exc`` raised by the force kernels when the bond law is to blame
    (it raised in its traction, or numba cannot compile the kernel it is inlined in); return (the
    caller re-raises ``exc``: an engine bug keeps its traceback) otherwise."""
    from gdem_fracture.errors import GdemError, InputError

    system = integ.system
    law = getattr(system, "law", None)
    if law is None or isinstance(exc, GdemError):
        return
    from numba.core.errors import NumbaError

    from gdem_fracture.kernels.codegen import LAW_RULES, numba_error_summary

    if isinstance(exc, NumbaError):
        raise InputError(f"{_law_label(law)}: numba cannot compile the bond kernel it is inlined in: "
                         f"{numba_error_summary(exc)}", LAW_RULES) from exc
    in_law = _raised_in_law(exc, law)
    if not (in_law or _is_user_law(law)):
        return
    s = integ.state
    hit = None
    if system.kind == "particles" and np.isfinite(s.u).all():
        # the kernel stopped before the state swap: state_old is the state the law was given
        hit = find_faulty_bond(system, s.u, system.state_old, np.nonzero(system.active != 0)[0])
    if hit is None and not in_law:
        return
    raise LawFaultError(f"{_law_label(law)} raised {type(exc).__name__}: {exc}{_where_text(law, hit, s)}",
                        _LAW_FIX, time=s.time, step=s.step) from exc


def _capture(integ, into: dict | None = None) -> dict:
    """Copies of what a replay changes (into the buffers of ``into`` when their shapes fit)."""
    import copy
    import dataclasses

    s, sy = integ.state, integ.system
    arrays = {"u": s.u, "v": s.v, "f": s.f, **{"h_" + k: v for k, v in sy.history().items()}}
    snap = into if into is not None else {}
    for k, a in arrays.items():
        buf = snap.get(k)
        if isinstance(buf, np.ndarray) and buf.shape == a.shape and buf.dtype == a.dtype:
            np.copyto(buf, a)
        else:
            snap[k] = np.array(a, copy=True)
    snap.update(time=s.time, step=s.step, amp=list(integ._amp), n_deleted=len(integ.deletions),
                violations=(integ._violations, integ._last_violation),
                ledger={f.name: copy.deepcopy(getattr(integ.ledger, f.name)) for f in dataclasses.fields(integ.ledger)})
    return snap


def _restore(integ, snap: dict) -> None:
    s, sy = integ.state, integ.system
    for k in ("u", "v", "f"):
        np.copyto(getattr(s, k), snap[k])
    sy.restore_history({k[2:]: v for k, v in snap.items() if k.startswith("h_")})
    s.time, s.step = snap["time"], snap["step"]
    integ._amp[:] = snap["amp"]
    del integ.deletions[snap["n_deleted"]:]
    integ._violations, integ._last_violation = snap["violations"]
    for name, value in snap["ledger"].items():
        setattr(integ.ledger, name, value)


def keep_for_diagnosis(integ) -> None:
    """Keep a copy of the sane state now (a user law's particle system only, up to DIAG_MAX_BYTES):
    should the state go non-finite by the next output, law_fault_at_nan replays from it."""
    system = integ.system
    if system.kind != "particles" or not _is_user_law(getattr(system, "law", None)):
        return
    s = integ.state
    size = 3 * s.u.nbytes + sum(a.nbytes for a in system.history().values())
    if size > DIAG_MAX_BYTES:
        integ._diag = None
        return
    integ._diag = _capture(integ, getattr(integ, "_diag", None))


def law_fault_at_nan(integ) -> None:
    """The state went non-finite: replay from the last sane state (keep_for_diagnosis) step by
    step to the first step whose forces are not finite, and evaluate the law in plain Python at
    the openings of the bonds on its non-finite nodes. If the law raises or returns NaN there,
    raise its fault (law, bond, opening, time); else return (the caller blames the step)."""
    import math
    import time

    snap = getattr(integ, "_diag", None)
    s = integ.state
    if snap is None or not (0 <= s.step - snap["step"] <= DIAG_MAX_REPLAY_STEPS):
        return
    system = integ.system
    law = system.law
    now = _capture(integ)
    hit = at = None
    t0 = time.perf_counter()
    try:
        _restore(integ, snap)
        bonds = system.assembly.bonds
        with np.errstate(all="ignore"):
            while s.step < now["step"] and time.perf_counter() - t0 < DIAG_MAX_SECONDS:
                state_read = system.state_old.copy()  # the state the law is given in this step
                integ.step()
                if not math.isfinite(float(_sum(s.f, None))):
                    bad = ~np.isfinite(s.f).all(axis=0)
                    candidates = np.nonzero(bad[bonds.nodes.reshape(bonds.n, 6)].any(axis=1) & (system.active != 0))[0]
                    if np.isfinite(s.u).all():
                        hit = find_faulty_bond(system, s.u, state_read, candidates)
                    at = (s.time, s.step)
                    break
    finally:
        _restore(integ, now)
    if hit is None:
        return
    where = _where_text(law, hit, type("At", (), {"time": at[0], "step": at[1]}))
    raise LawFaultError(f"{_law_label(law)} {hit[3]}{where}; the state went non-finite from there (seen at "
                        f"t = {s.time:.6g} s, step {s.step})", _LAW_FIX, time=at[0], step=at[1])
