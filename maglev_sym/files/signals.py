"""SIGTERM handled as Ctrl-C is: one clean stop for every way a run is asked to end.

A process manager (systemd, a batch scheduler, ``timeout``, ``kill``) ends a job with
SIGTERM, a user with Ctrl-C (SIGINT).  Both must leave the same thing behind: finished
work saved (a sweep's finished runs as a resumable table), temporary files removed
(:func:`~maglev_sym.files.atomic_io.atomic_writer` removes its temporary on any
exception), worker processes ended, and the conventional exit status 128 + signal.

The package's clean-stop code already runs on :class:`KeyboardInterrupt`; inside
:func:`terminate_as_interrupt` SIGTERM raises :class:`Terminated`, a subclass of it
that remembers the signal, so the same code runs and the exit status can tell them
apart (130 for SIGINT, 143 for SIGTERM).
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["Terminated", "terminate_as_interrupt", "signal_of", "exit_status", "interruption",
           "signal_name"]


class Terminated(KeyboardInterrupt):
    """A termination signal (SIGTERM), raised where Ctrl-C raises KeyboardInterrupt.

    Attributes
    ----------
    signum : int
        The signal received.
    """

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(signal_name(signum))
        self.signum = int(signum)


def signal_name(signum: int) -> str:
    """``"SIGTERM"`` for 15 (``"signal N"`` for a number without a name)."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def signal_of(exc: BaseException) -> int:
    """The signal behind an interruption: :attr:`Terminated.signum`, else SIGINT (Ctrl-C)."""
    return int(getattr(exc, "signum", signal.SIGINT))


def exit_status(exc_or_signum) -> int:
    """The conventional exit status of a process ended by a signal: 128 + its number."""
    signum = exc_or_signum if isinstance(exc_or_signum, int) else signal_of(exc_or_signum)
    return 128 + int(signum)


def interruption(signum: int | None) -> KeyboardInterrupt:
    """The exception that re-raises a stop by ``signum`` (None or SIGINT: KeyboardInterrupt)."""
    if signum is None or int(signum) == signal.SIGINT:
        return KeyboardInterrupt()
    return Terminated(int(signum))


def _raise_terminated(signum, frame):
    raise Terminated(signum)


@contextlib.contextmanager
def terminate_as_interrupt(signals=(signal.SIGTERM,)):
    """Within the block, the ``signals`` raise :class:`Terminated` in the main thread.

    Parameters
    ----------
    signals : tuple of int
        Default SIGTERM.  A signal whose disposition is "ignore" (``nohup``, a parent that
        asked for it) stays ignored: that choice belongs to whoever started the process.

    Outside the main thread (where Python cannot install a handler) the block runs
    unchanged.  The previous handlers are restored when the block exits.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for s in signals:
        if signal.getsignal(s) is signal.SIG_IGN:
            continue
        previous[s] = signal.signal(s, _raise_terminated)
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
