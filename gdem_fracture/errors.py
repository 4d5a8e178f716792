"""Error types of the engine.

Two kinds of failure end a run with a readable message and no traceback:

* :class:`InputError` -- the user's input is wrong (scenario, mesh, parameter,
  time step). The CLI prints one line ``error: <problem>. fix: <fix>`` and exits
  with code 2.
* :class:`UnstableRunError` -- the run went unstable (NaN, energy growth). The
  CLI keeps everything written so far, prints where and when it went wrong and
  exits with code 3.

The laws package (``constitutive``) imports nothing from the engine and raises its own
``constitutive.errors.LawError`` (same ``problem``/``fix``, same one-line wording);
:func:`as_gdem_error` turns it into an :class:`InputError` at the engine's boundary (the
scenario loader, the CLI).

Anything else is a bug in the engine and keeps its traceback.
"""
from __future__ import annotations

EXIT_OK = 0
EXIT_INPUT_ERROR = 2
EXIT_UNSTABLE = 3


class GdemError(Exception):
    """Base class of the engine's own errors: a problem plus how to fix it."""

    exit_code = 1

    def __init__(self, problem: str, fix: str = ""):
        self.problem = problem.rstrip(". ")
        self.fix = fix.rstrip(". ")
        super().__init__(self.one_line())

    def one_line(self) -> str:
        from constitutive.errors import one_line  # the one wording, shared with the laws' LawError

        return one_line(self.problem, self.fix)  # "<problem>. Fix: <fix>." on one line


class InputError(GdemError):
    """Bad user input: scenario file, mesh, parameters, time step."""

    exit_code = EXIT_INPUT_ERROR


class UnstableRunError(GdemError):
    """The explicit run went unstable; results written so far are kept."""

    exit_code = EXIT_UNSTABLE

    def __init__(self, problem: str, fix: str = "", time: float | None = None, step: int | None = None):
        self.time = time
        self.step = step
        super().__init__(problem, fix)


def as_gdem_error(exc: BaseException) -> GdemError | None:
    """The engine's error for ``exc``: a :class:`GdemError` as it is; a law error of the laws
    package (``constitutive.errors.LawError``) as an :class:`InputError` with the same problem
    and fix (so the same one line, exit code 2); None for anything else (a bug: keep its traceback)."""
    if isinstance(exc, GdemError):
        return exc
    from constitutive.errors import LawError  # (imported here: importing the errors stays cheap)

    if isinstance(exc, LawError):
        return InputError(exc.problem, exc.fix)
    return None
