"""A silent gmsh session for the built-in geometry builders, that leaves SIGINT as it found it.

gmsh's Python ``initialize(interruptible=True)`` (its default) sets SIGINT to the default
action, so that Ctrl-C kills a long meshing call at once, and its ``finalize`` means to put
the previous handler back but never does (gmsh 4.x stores it in a local variable). After
one mesh build the process would then die on Ctrl-C without any cleanup. This session:

* saves the SIGINT handler before ``gmsh.initialize`` and restores it after
  ``gmsh.finalize`` (also when either fails);
* re-installs the SIGTERM handler (and the SIGINT one when gmsh is not interruptible) right
  after ``gmsh.initialize``: the gmsh library installs its own C-level SIGTERM handler there,
  which ends the process without running the Python handler (seen with gmsh 4.15: a SIGTERM
  during meshing killed a guarded run with no cleanup; tests/test_run_interrupts.py);
* by default (``interruptible=None``) lets gmsh make itself interruptible only when nobody
  handles SIGINT yet (Python's default KeyboardInterrupt handler or SIG_DFL): inside a run
  guarded by :class:`gdem_fracture.interrupts.InterruptGuard` the guard's handler stays in
  place during meshing, and a Ctrl-C takes effect when the gmsh call returns;
* is never interruptible outside the main thread (signal handlers live there only).
"""
from __future__ import annotations

import signal
import threading

_UNSET = object()


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _nobody_handles_sigint() -> bool:
    handler = signal.getsignal(signal.SIGINT)
    return handler in (signal.default_int_handler, signal.SIG_DFL)


class GmshSession:
    """Initialise gmsh silently and always finalise it (also on error).

    If gmsh is already initialised by the caller, its session is reused and only the
    model created here (named ``model``) is removed afterwards; the caller's SIGINT
    handler is then not touched either.

    ``interruptible``: None (default) = only when nobody handles SIGINT yet (see the
    module doc); True/False = passed to gmsh (forced False outside the main thread).
    The SIGINT handler in place before ``gmsh.initialize`` is restored after
    ``gmsh.finalize`` in every case.
    """

    def __init__(self, model: str | None = "gdem", interruptible: bool | None = None):
        self.model = model
        self.interruptible = interruptible
        self._saved = _UNSET

    def __enter__(self):
        import gmsh

        self._own = not gmsh.isInitialized()
        if self._own:
            main = _in_main_thread()
            interruptible = self.interruptible
            if interruptible is None:
                interruptible = _nobody_handles_sigint()
            interruptible = bool(interruptible) and main
            if main:
                self._saved = signal.getsignal(signal.SIGINT)
                term = signal.getsignal(signal.SIGTERM)
            try:
                gmsh.initialize(readConfigFiles=False, interruptible=interruptible)
            except BaseException:
                self._restore_sigint()
                raise
            if main:  # point the C-level handlers back at Python's (gmsh replaced them)
                signal.signal(signal.SIGTERM, signal.SIG_DFL if term is None else term)
                if not interruptible:
                    signal.signal(signal.SIGINT, signal.SIG_DFL if self._saved is None else self._saved)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.Verbosity", 0)
            if self.model is not None:
                gmsh.model.add(self.model)
        except BaseException:
            if self._own:
                try:
                    gmsh.finalize()
                finally:
                    self._restore_sigint()
            raise
        return self

    def __exit__(self, *exc):
        import gmsh

        if self._own:
            try:
                gmsh.finalize()
            finally:
                self._restore_sigint()
        elif self.model is not None:
            gmsh.model.setCurrent(self.model)
            gmsh.model.remove()
        return False

    def _restore_sigint(self) -> None:
        saved, self._saved = self._saved, _UNSET
        if saved is _UNSET or not _in_main_thread():
            return
        # None: the handler was not installed from Python (unknown to it): the default is
        # the best that can be put back
        signal.signal(signal.SIGINT, signal.SIG_DFL if saved is None else saved)


def gmsh_session(model: str | None = "gdem", *, interruptible: bool | None = None) -> GmshSession:
    """``with gmsh_session("name"):`` -- an initialised, silent gmsh with model ``name``.

    Finalises gmsh on exit (if this session initialised it) and restores the SIGINT handler
    that was there before ``gmsh.initialize``. ``model=None`` adds no model.
    """
    return GmshSession(model, interruptible=interruptible)


__all__ = ["GmshSession", "gmsh_session"]
