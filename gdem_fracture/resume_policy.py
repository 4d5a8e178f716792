"""What a resumed run may change: only what cannot change the part already computed.

A checkpoint stores the validated scenario document of its run (``scenario.document``, the
TOML document with the ``--set`` overrides applied). On ``gdem run --resume DIR`` the
document of the continued run (the saved one with the new ``--set`` overrides, or an edited
scenario file) is compared with it by :func:`check_resume`:

* ``time.end`` may change, as long as it stays beyond the checkpoint (a shorter end, or
  resuming a run that already reached its end, is refused);
* ``output.checkpoint_interval``, ``output.progress``, ``output.plots`` and
  ``output.field_interval`` may change freely (they only say what is written from now on);
* ``time.output_interval`` may change only to a whole number of time steps ``dt`` (the
  record grid stays uniform in steps: ``choose_time_step`` picked ``dt`` so that the old
  interval was a whole number of steps) whose grid passes through the checkpoint time.
  The default interval follows ``time.end`` (``min(1e-6 s, end)``), so a longer end can
  change it too: that is checked the same way;
* anything else (material, bond, mesh, loads, dt, sections, gauges, ...) is refused with
  one message naming every differing key as a dotted path (``bond.parameters.K``,
  ``loads.0.time_function.value``).

:func:`apply_resume_overrides` applies ``--set`` overrides to the saved document and checks
the result. :func:`merge_allowed` takes the allowed keys of a new document into the saved
one. :func:`array_fingerprint` gives a digest of the built mesh, for the run loop to
refuse a mesh file edited on disk (the document only holds its path).
"""
from __future__ import annotations

import copy
import hashlib
from typing import Iterable

import numpy as np

from gdem_fracture.errors import InputError

#: the keys that may differ on resume (dotted paths into the scenario document)
FREE_KEYS = ("output.checkpoint_interval", "output.progress", "output.plots", "output.field_interval")
END_KEY = "time.end"
INTERVAL_KEY = "time.output_interval"
ALLOWED_KEYS = (END_KEY,) + FREE_KEYS + (INTERVAL_KEY,)
_ALLOWED_TEXT = ("only time.end (beyond the checkpoint), output.checkpoint_interval, output.progress, "
                 "output.plots, output.field_interval and time.output_interval (a whole number of steps) "
                 "may change on resume")
_REL = 1e-9  # tolerance of "a whole number of steps" (float intervals like 2.5e-5 / 2.9e-8)


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


MISSING = _Missing()


def _same(a, b) -> bool:
    """Equal as scenario values: 2 == 2.0, but True != 1; NaN == NaN; a TOML date equals its
    JSON text (the checkpoint stores the document as JSON)."""
    if a is MISSING or b is MISSING:
        return a is b
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a == b or (a != a and b != b)
    if isinstance(a, str) != isinstance(b, str):
        return str(a) == str(b)
    return a == b


def differing_keys(saved, new, prefix: str = "") -> list[str]:
    """Dotted paths (``a.b.0.c``) of every leaf that differs between two documents.

    A key present on one side only counts as differing; lists are compared element by
    element (``loads.2`` for an entry added or removed).
    """
    out: list[str] = []
    path = prefix[:-1] if prefix.endswith(".") else prefix
    if isinstance(saved, dict) or isinstance(new, dict):
        if not (isinstance(saved, (dict, _Missing)) and isinstance(new, (dict, _Missing))):
            return [path or "<document>"]
        a = saved if isinstance(saved, dict) else {}
        b = new if isinstance(new, dict) else {}
        keys = list(a) + [k for k in b if k not in a]
        for k in keys:
            out += differing_keys(a.get(k, MISSING), b.get(k, MISSING), f"{prefix}{k}.")
        return out
    if isinstance(saved, (list, tuple)) and isinstance(new, (list, tuple)):
        for i in range(max(len(saved), len(new))):
            x = saved[i] if i < len(saved) else MISSING
            y = new[i] if i < len(new) else MISSING
            if x is MISSING or y is MISSING:
                out.append(f"{path}.{i}")
            else:
                out += differing_keys(x, y, f"{path}.{i}.")
        return out
    if saved is MISSING and new is MISSING:
        return []
    if not _same(saved, new):
        return [path]
    return []


def _get(document: dict, dotted: str, default=MISSING):
    node = document
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def _number(x) -> float | None:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else None


def _output_interval(document: dict) -> float | None:
    """The effective time.output_interval (the loader's default: min(1e-6 s, end))."""
    given = _get(document, INTERVAL_KEY)
    if given is not MISSING:
        return _number(given)
    end = _number(_get(document, END_KEY))
    return min(1.0e-6, end) if end is not None else None


def _whole(ratio: float) -> bool:
    m = round(ratio)
    return m >= 1 and abs(ratio - m) <= _REL * max(1.0, abs(ratio))


def _g(x: float) -> str:
    return f"{x:.6g}"


def check_resume(saved_document: dict, new_document: dict, *, dt: float | None = None,
                 checkpoint_time: float | None = None) -> list[str]:
    """Check that resuming ``saved_document``'s run as ``new_document`` cannot change its past.

    ``dt``: the run's time step (from the checkpoint); needed only if the output interval
    changes (without it such a change is refused). ``checkpoint_time``: the time the run
    resumes from; without it a ``time.end`` shorter than the saved one is refused.

    Returns the dotted paths of the (allowed) keys that change, in document order; raises
    :class:`InputError` (one line, naming every offending key) otherwise.
    """
    changed = differing_keys(saved_document, new_document)
    refused = [k for k in changed if k not in ALLOWED_KEYS]
    problems = []
    if refused:
        problems.append("resume would change " + ", ".join(refused) + "; " + _ALLOWED_TEXT)
    fixes = []
    if refused:
        fixes.append("resume with the scenario as it was (drop those --set overrides or edits), "
                     "or start the changed scenario as a new run with --out NEWDIR")

    # time.end: beyond the checkpoint (or not shorter than before when that time is unknown)
    old_end, new_end = _number(_get(saved_document, END_KEY)), _number(_get(new_document, END_KEY))
    if new_end is not None:
        if checkpoint_time is not None:
            if new_end <= checkpoint_time * (1.0 + 1e-12):
                if END_KEY in changed:
                    problems.append(f"resume would set time.end = {_g(new_end)} s, not beyond the checkpoint "
                                    f"at t = {_g(checkpoint_time)} s")
                else:
                    problems.append(f"the run already reached its end time.end = {_g(new_end)} s "
                                    f"(checkpoint at t = {_g(checkpoint_time)} s): nothing to resume")
                fixes.append(f"extend it with --set time.end=<a time beyond {_g(checkpoint_time)} s>")
        elif old_end is not None and new_end < old_end:
            problems.append(f"resume would shorten time.end from {_g(old_end)} s to {_g(new_end)} s")
            fixes.append(f"give time.end >= {_g(old_end)} s")

    # the record grid: the effective output interval (explicit, or the default that follows end)
    old_iv, new_iv = _output_interval(saved_document), _output_interval(new_document)
    interval_changes = old_iv is not None and new_iv is not None and not _same(old_iv, new_iv)
    if interval_changes:
        if INTERVAL_KEY not in changed:
            changed.append(INTERVAL_KEY)  # the default interval followed time.end
        how = ("time.output_interval" if _get(new_document, INTERVAL_KEY) is not MISSING
               else "time.output_interval (its default follows time.end)")
        if dt is None:
            problems.append(f"resume would change {how} from {_g(old_iv)} s to {_g(new_iv)} s, "
                            "and the run's time step is not known to check it")
            fixes.append(f"keep time.output_interval = {_g(old_iv)}")
        elif not _whole(new_iv / dt):
            problems.append(f"resume would change {how} from {_g(old_iv)} s to {_g(new_iv)} s, "
                            f"not a whole number of time steps dt = {_g(dt)} s")
            fixes.append(f"keep time.output_interval = {_g(old_iv)} or give a multiple of dt, e.g. "
                         f"{_g(max(1, round(new_iv / dt)) * dt)}")
        elif checkpoint_time is not None and checkpoint_time > 0 and not _whole(checkpoint_time / new_iv):
            problems.append(f"resume would change {how} to {_g(new_iv)} s, whose output times do not pass "
                            f"through the checkpoint at t = {_g(checkpoint_time)} s")
            fixes.append(f"keep time.output_interval = {_g(old_iv)} or give one that divides {_g(checkpoint_time)} s")

    if problems:
        raise InputError("; ".join(problems), "; ".join(dict.fromkeys(fixes)))
    return changed


def merge_allowed(saved_document: dict, new_document: dict) -> dict:
    """A copy of ``saved_document`` with the allowed keys (:data:`ALLOWED_KEYS`) taken from
    ``new_document`` (a key absent there is removed, i.e. back to its default). Other
    differences are ignored here: :func:`check_resume` refuses them."""
    merged = copy.deepcopy(saved_document)
    for key in ALLOWED_KEYS:
        *parents, leaf = key.split(".")
        value = _get(new_document, key)
        node = merged
        for part in parents:
            if value is MISSING and not isinstance(node.get(part), dict):
                node = None
                break
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                node = None
                break
        if node is None:
            continue
        if value is MISSING:
            node.pop(leaf, None)
        else:
            node[leaf] = copy.deepcopy(value)
    return merged


def apply_resume_overrides(saved_document: dict, overrides: Iterable[str] = (), *, dt: float | None = None,
                           checkpoint_time: float | None = None) -> tuple[dict, list[str]]:
    """``--set`` overrides on resume: (the saved document with them applied, the changed keys).

    Raises :class:`InputError` if an override targets a key that may not change on resume
    (or changes an allowed one in a way that would alter the past); see :func:`check_resume`.
    The returned document still has to be validated (``parse_scenario``).
    """
    from gdem_fracture.scenario.overrides import apply_overrides

    new = apply_overrides(saved_document, overrides)
    changed = check_resume(saved_document, new, dt=dt, checkpoint_time=checkpoint_time)
    return new, changed


def array_fingerprint(*arrays) -> str:
    """A SHA-256 digest of arrays (dtype, shape and bytes), e.g. of the built mesh's points and
    tets: store it in the checkpoint and compare on resume to refuse a mesh file changed on disk."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


__all__ = ["ALLOWED_KEYS", "FREE_KEYS", "apply_resume_overrides", "array_fingerprint", "check_resume",
           "differing_keys", "merge_allowed"]
