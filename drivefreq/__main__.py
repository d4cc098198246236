"""The ``drivefreq`` console script and ``python -m drivefreq``: the command line, interrupts handled first.

:func:`main` installs the handlers of SIGINT (Ctrl-C), SIGTERM and SIGHUP
before it imports anything heavy, so an interrupt at any moment — imports
included — ends the command with one line on stderr and the exit code
``128 + signal number`` (130, 143, 129), never a traceback. The handler
raises :class:`Interrupted`, which unwinds the job: temporary files are
removed (:func:`drivefreq._files.write_atomic`) and the second process of
``drivefreq bode`` is ended. Later signals are ignored while it unwinds, so
the clean-up itself is not interrupted.

A signal that arrives while a module is being imported, or inside a
section of :func:`drivefreq._interrupts.held`, is held until the import or
the section has finished (checked again every :data:`_RETRY_S` seconds
with SIGALRM): an exception raised inside a module's initialization does
not reach the command as itself — a C extension reports "initialization
failed", a ``try: import … except:`` swallows it — and one raised while the
second process starts leaves that process half-started. Everything else —
options, errors, exit codes 0/1/2 — is :func:`drivefreq.cli.main`.
"""

import signal
import sys
from collections.abc import Callable
from typing import Any

from ._interrupts import holding

__all__ = ["main", "Interrupted"]

#: The signals that end a command, with the word its message uses.
SIGNALS: dict[int, str] = {signal.SIGINT: "interrupted"}
for _name, _word in (("SIGTERM", "terminated"), ("SIGHUP", "hung up")):
    if hasattr(signal, _name):
        SIGNALS[getattr(signal, _name)] = _word


class Interrupted(BaseException):
    """A signal ended the command (not an Exception: no ``except Exception`` swallows it).

    Attributes
    ----------
    signum : int
        The signal's number; the exit code is ``128 + signum``.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = int(signum)


#: How often a signal held during an import is tried again, s.
_RETRY_S = 0.02
_RETRY = getattr(signal, "SIGALRM", None) if hasattr(signal, "setitimer") else None


def _importing(frame: Any) -> bool:
    """True when *frame* runs inside an import (a frame of importlib's bootstrap below it)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib._bootstrap"):
            return True
        frame = frame.f_back
    return False


class _Handlers:
    """The handlers of :data:`SIGNALS` while a command runs: the first signal raises, later ones are ignored.

    A signal during an import or a held section is held and raised once it
    is done (module docstring). With *restore*, the previous handlers come back at
    the end (a call from a program); without, ours stay until the
    interpreter exits, so that a signal between the command's end and the
    exit is ignored too (the console script).
    """

    def __init__(self, *, restore: bool) -> None:
        self._old: dict[int, Any] = {}
        self._restore = restore
        self.caught: int | None = None
        self.held: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        if signum == _RETRY:
            held, self.held = self.held, None
            if held is None:
                return
            signum = held
        if self.caught is not None:
            return
        if _RETRY is not None and (holding() or _importing(frame)):
            self.held = self.held or signum
            signal.setitimer(signal.ITIMER_REAL, _RETRY_S)
            return
        self.caught = signum
        raise Interrupted(signum)

    def __enter__(self) -> "_Handlers":
        import threading

        if threading.current_thread() is threading.main_thread():  # only the main thread may set handlers
            for sig in (*SIGNALS, *([_RETRY] if _RETRY is not None else [])):
                self._old[sig] = signal.signal(sig, self)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._restore:
            if _RETRY is not None and self._old:
                signal.setitimer(signal.ITIMER_REAL, 0.0)
            for sig, old in self._old.items():
                signal.signal(sig, old)
        else:
            self.caught = self.caught or signal.SIGINT  # from here on every signal is ignored


def _say(signum: int) -> int:
    try:
        sys.stderr.write(f"drivefreq: {SIGNALS.get(signum, 'interrupted')}\n")
        sys.stderr.flush()
    except (OSError, ValueError):  # stderr closed (a hung-up terminal): the exit code still says it
        pass
    return 128 + signum


def main(argv: list[str] | None = None, *, run: Callable[[list[str] | None], int] | None = None) -> int:
    """Run the command line (:func:`drivefreq.cli.main`) with the interrupt handlers; returns the exit code.

    *argv* None (the console script): the arguments of the process, and the
    handlers stay installed until the interpreter exits; a list (a call from
    a program or a test): the previous handlers are restored. *run*
    replaces :func:`drivefreq.cli.main` (for tests).
    """
    try:
        with _Handlers(restore=argv is not None):
            if run is None:
                from .cli import main as cli_main

                run = cli_main
            return run(argv)
    except Interrupted as exc:
        return _say(exc.signum)
    except KeyboardInterrupt:  # before the handlers were installed, or raised by a library
        return _say(signal.SIGINT)
    finally:
        if argv is None:
            _quiet_until_exit()


def _quiet_until_exit() -> None:
    """Ignore the command's signals (and cancel a held one's retry) until the process exits.

    The interpreter resets the signals that have a Python handler to their
    default action while it finalizes (joining threads and child processes,
    flushing), so a Ctrl-C in that moment — delivered to any thread — would
    kill the process by the signal (exit -2, no line) after the command has
    already ended. Ignored signals are left ignored by the finalization.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    if _RETRY is not None:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
    for sig in (*SIGNALS, *([_RETRY] if _RETRY is not None else [])):
        signal.signal(sig, signal.SIG_IGN)


if __name__ == "__main__":  # not when a spawned worker process imports it as __mp_main__
    sys.exit(main())
