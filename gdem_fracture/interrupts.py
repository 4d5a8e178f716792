"""SIGINT and SIGTERM end a run cleanly instead of killing it mid-write.

Install one :class:`InterruptGuard` around a whole run (meshing, time-step estimate,
stepping, writing)::

    with InterruptGuard(fix=f"continue with gdem run --resume {out}") as guard:
        try:
            model = build_model(scenario)
            guard.check()                      # a signal during meshing stops here at the latest
            for k in ...:
                with guard.critical():         # never an exception in the middle of these writes
                    advance(); record(); write_checkpoint()
                guard.check()                  # poll point between output steps
        except RunInterrupted as exc:          # write the final checkpoint, results, summary
            status, error = "interrupted", exc
        ...

What a signal does
------------------
* The first SIGINT or SIGTERM is recorded (:attr:`InterruptGuard.interrupted`,
  :attr:`~InterruptGuard.signal_name`). Outside a :meth:`~InterruptGuard.critical`
  section the handler raises :class:`RunInterrupted` at once (unless the guard was made
  with ``raise_at_once=False``: then only :meth:`~InterruptGuard.check` raises). Inside a
  critical section the signal is deferred: :class:`RunInterrupted` is raised when the
  outermost section exits, so an HDF5 write in progress is always completed.
* :meth:`~InterruptGuard.check` raises :class:`RunInterrupted` every time it is called
  once a signal has arrived (outside critical sections), also after the first raise. So an
  interrupt that some library swallowed (a broad ``except Exception`` turning it into
  another error, e.g. gmsh's wrappers in the mesh builders) is raised again at the next
  poll point. Code that cleans up after an interrupt simply does not call ``check()``.
* Further signals after the first never raise (the cleanup must finish); the
  ``force_after``-th signal (default 3: "press Ctrl-C three times") restores the default
  action and re-sends the signal: the process ends at once, like ``kill -9`` (checkpoints
  are written atomically, so the last one survives).
* A signal that was ignored (``SIG_IGN``) when the guard was entered stays ignored, as a
  background job started with ``&`` in a script expects.

A C library call (numba kernels, gmsh meshing, an HDF5 write) is never interrupted: Python
runs signal handlers between bytecodes in the main thread, so the signal takes effect when
the call returns.

Exit codes: :data:`EXIT_INTERRUPTED_SIGINT` = 130 and :data:`EXIT_TERMINATED` = 143
(128 + the signal number, as a shell reports a process killed by that signal);
:attr:`RunInterrupted.exit_code` carries the one that applies.

Libraries that replace the handler: :meth:`InterruptGuard.reassert` re-installs the
guard's handlers (call it after such a call); :func:`gdem_fracture.mesh.gmsh_session.gmsh_session`
keeps gmsh from replacing it in the first place (gmsh's ``initialize(interruptible=True)``
sets SIGINT to the default action and its ``finalize`` never restores it).

Threads: signal handlers can only be installed from the main thread. A guard entered in
any other thread is inactive: it installs nothing, ``critical()`` is a plain context,
``check()`` never raises and ``interrupted`` stays False. Use one guard's ``critical()``
and ``check()`` from the thread that entered it.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
from typing import Callable, Iterable

from gdem_fracture.errors import GdemError

EXIT_INTERRUPTED_SIGINT = 128 + signal.SIGINT   # 130
EXIT_TERMINATED = 128 + signal.SIGTERM          # 143

DEFAULT_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_DESCRIPTION = {signal.SIGINT: "SIGINT (Ctrl-C)", signal.SIGTERM: "SIGTERM"}


def exit_code_for(signum: int) -> int:
    """The process exit code for a run ended by signal ``signum``: 128 + signum."""
    return 128 + int(signum)


def signal_name(signum: int) -> str:
    """``"SIGINT"`` for 2, ``"SIGTERM"`` for 15, ..."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {int(signum)}"


class RunInterrupted(GdemError):
    """The run was stopped by a signal; what was written so far is kept.

    ``exit_code`` is 130 for SIGINT, 143 for SIGTERM (128 + the signal number).
    ``time`` and ``step`` may be filled in by the run loop.
    """

    exit_code = EXIT_INTERRUPTED_SIGINT

    def __init__(self, signum: int = signal.SIGINT, problem: str = "", fix: str = "",
                 time: float | None = None, step: int | None = None):
        self.signum = int(signum)
        self.signal_name = signal_name(signum)
        self.exit_code = exit_code_for(signum)
        self.time = time
        self.step = step
        if not problem:
            verb = "interrupted" if self.signum == signal.SIGINT else "stopped"
            problem = f"the run was {verb} by {_DESCRIPTION.get(self.signum, self.signal_name)}"
        super().__init__(problem, fix or "continue it with gdem run --resume DIR")


class InterruptGuard:
    """Context manager: SIGINT/SIGTERM become :class:`RunInterrupted`, never a half-written file.

    ``signals``: the signals handled (default SIGINT and SIGTERM).
    ``raise_at_once``: raise from the handler outside critical sections (default); with
    False a signal only sets the flag and :meth:`check` / the end of a critical section
    raise.
    ``force_after``: the n-th signal ends the process at once with the default action
    (0 or None: never).
    ``fix``: the fix text of the raised :class:`RunInterrupted` (e.g. the resume command).
    ``notify``: called with one line when a signal arrives (e.g. the run's log); its
    errors are ignored.
    """

    def __init__(self, signals: Iterable[int] = DEFAULT_SIGNALS, *, raise_at_once: bool = True,
                 force_after: int | None = 3, fix: str = "", notify: Callable[[str], None] | None = None):
        self.signals = tuple(signal.Signals(s) for s in signals)
        self.raise_at_once = raise_at_once
        self.force_after = force_after or 0
        self.fix = fix
        self.notify = notify
        self.active = False
        self.signum: int | None = None     # the first signal received
        self.count = 0                      # signals received so far
        self._previous: dict[int, object] = {}
        self._depth = 0                     # critical-section nesting
        self._delivered = False             # RunInterrupted raised at least once
        self._entered = False

    # ------------------------------------------------------------------ state
    @property
    def interrupted(self) -> bool:
        """True once a handled signal has arrived."""
        return self.signum is not None

    @property
    def signal_name(self) -> str | None:
        """``"SIGINT"`` / ``"SIGTERM"`` of the first signal received, or None."""
        return signal_name(self.signum) if self.signum is not None else None

    @property
    def exit_code(self) -> int | None:
        """130 / 143 once interrupted, else None."""
        return exit_code_for(self.signum) if self.signum is not None else None

    @property
    def in_critical(self) -> bool:
        return self._depth > 0

    def exception(self) -> RunInterrupted | None:
        """A fresh :class:`RunInterrupted` for the signal received, or None.

        Use it when another exception escaped while ``interrupted`` is True (a library
        wrapped the interrupt): the run was interrupted, whatever the exception says.
        """
        return RunInterrupted(self.signum, fix=self.fix) if self.signum is not None else None

    # ------------------------------------------------------------------ install / restore
    def __enter__(self) -> "InterruptGuard":
        if self._entered:
            raise RuntimeError("an InterruptGuard can be entered only once")
        self._entered = True
        if threading.current_thread() is not threading.main_thread():
            return self                      # inactive: handlers exist only in the main thread
        for sig in self.signals:
            previous = signal.getsignal(sig)
            if previous == signal.SIG_IGN:
                continue                     # an ignored signal stays ignored
            self._previous[sig] = previous
        try:
            for sig in self._previous:
                signal.signal(sig, self._handle)
        except BaseException:
            self._restore()
            raise
        self.active = True
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        self._restore()
        if self.active and exc_type is None and self.signum is not None and not self._delivered:
            # a signal deferred to the end (raise_at_once=False and no check() after it):
            # it is reported, never lost
            self._delivered = True
            self.active = False
            raise RunInterrupted(self.signum, fix=self.fix)
        self.active = False
        return False

    def _restore(self) -> None:
        for sig, previous in self._previous.items():
            # None: the handler was not installed from Python; the default is the best guess
            signal.signal(sig, signal.SIG_DFL if previous is None else previous)
        self._previous.clear()

    def reassert(self) -> list[str]:
        """Re-install the guard's handlers (after a library call that may have replaced them).

        Returns the names of the signals whose handler had been replaced (as far as Python
        can tell; the handlers are re-installed at the C level in any case).
        """
        if not self.active:
            return []
        replaced = []
        for sig in self._previous:
            if signal.getsignal(sig) != self._handle:
                replaced.append(sig.name)
            signal.signal(sig, self._handle)
        return replaced

    # ------------------------------------------------------------------ the handler
    def _handle(self, signum, frame) -> None:
        self.count += 1
        if self.signum is None:
            self.signum = signum
        if self.force_after and self.count >= self.force_after:
            self._say(f"gdem: {signal_name(signum)} received {self.count} times: stopping at once, without cleanup")
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if self.count == 1:
            more = (f" ({self.force_after - 1} more to stop at once)" if self.force_after > 1 else "")
            self._say(f"gdem: {signal_name(signum)} received: stopping cleanly at the next safe point{more}")
        if self.raise_at_once and self._depth == 0 and not self._delivered:
            self._delivered = True
            raise RunInterrupted(self.signum, fix=self.fix)

    def _say(self, line: str) -> None:
        if self.notify is not None:
            try:
                self.notify(line)
            except Exception:  # noqa: BLE001 - e.g. a re-entrant write to a stream being written
                pass

    # ------------------------------------------------------------------ use in the loop
    @contextlib.contextmanager
    def critical(self):
        """A section (an HDF5 write, a checkpoint) that a signal never interrupts.

        A signal received inside is deferred: :class:`RunInterrupted` is raised when the
        outermost section exits normally (if it exits with an exception, that exception
        propagates and the signal stays recorded in ``interrupted``). Sections nest.
        """
        if not self.active:
            yield self
            return
        self._depth += 1
        try:
            yield self
        finally:
            self._depth -= 1
        # reached only when the body did not raise
        if self._depth == 0 and self.signum is not None and not self._delivered:
            self._delivered = True
            raise RunInterrupted(self.signum, fix=self.fix)

    def check(self) -> None:
        """Raise :class:`RunInterrupted` if a signal has arrived (a poll point).

        Raises every time it is called once interrupted (so an interrupt a library
        swallowed is raised again); does nothing inside a critical section.
        """
        if self.active and self.signum is not None and self._depth == 0:
            self._delivered = True
            raise RunInterrupted(self.signum, fix=self.fix)


__all__ = ["DEFAULT_SIGNALS", "EXIT_INTERRUPTED_SIGINT", "EXIT_TERMINATED", "InterruptGuard", "RunInterrupted",
           "exit_code_for", "signal_name"]
