"""Ctrl-C, obeyed: one flag per process that SIGINT sets, checked between units of work.

A plain ``KeyboardInterrupt`` is not enough with CasADi: a SIGINT that lands while CasADi's C
layer converts an argument (a NumPy array, a shape) raises inside that conversion, and CasADi
clears the error and goes on. So the command line (:func:`handling`) records every SIGINT in a
flag before raising, and

* :func:`check` raises ``KeyboardInterrupt`` when the flag is set. :mod:`airship_casadi.outputs`
  calls it before any output is put in place, and the long loops (simulation segments, parallel
  runs) after each unit of work: an interrupted run never replaces an output;
* while the flag is set, the signal is sent again to the main thread every
  :data:`REDELIVERY` s, so that an interrupt CasADi swallowed is raised again at the next Python
  instruction (or the next signal check inside CasADi) rather than never;
* :func:`deferred` marks a block that must not be cut in two (putting a set of files in place,
  removing a staging folder): a SIGINT inside it only sets the flag, and the block ends with
  :func:`check`.

Without :func:`handling` (a library user, a notebook) the flag is never set and :func:`check`
does nothing: Ctrl-C behaves as Python's default. A command that starts with SIGINT ignored
keeps it ignored, as every Unix tool does: a shell without job control (a script, a tool running
``command &``) starts its background commands so, and ``kill -INT`` then does nothing at all.
Stop such a run with SIGTERM (a study's journal keeps every finished case), or start it with
SIGINT reset (``env --default-signal=INT airship-casadi …``, or from a script that begins with
``set -m``); on Linux, ``/proc/PID/status`` shows ``0x2`` set in its ``SigIgn`` mask when SIGINT
is ignored.

:func:`ready` prints ``airship-casadi: ready: EVENT`` on stderr when the environment variable
:data:`READY_ENV` is ``1`` — for supervisors and tests that must know when a command started or
put an output in place, instead of guessing with a sleep.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = [
    "REDELIVERY",
    "READY_ENV",
    "handling",
    "interrupted",
    "check",
    "deferred",
    "settle",
    "ready",
]

#: Seconds between repeated SIGINTs to the main thread while an interrupt is pending.
REDELIVERY = 0.25
#: Environment variable that turns on the ``ready`` lines on stderr (value ``1``).
READY_ENV = "AIRSHIP_CASADI_READY_LINES"

_flag = threading.Event()
_lock = threading.Lock()  # held while a redelivery is sent and while it is stopped
_state: dict = {"defer": 0, "quiet": False, "installed": False, "stop": None, "thread": None}


def interrupted() -> bool:
    """Whether Ctrl-C was pressed while :func:`handling` is active in this process."""
    return _flag.is_set()


def check() -> None:
    """Raise ``KeyboardInterrupt`` if Ctrl-C was pressed (and not yet reported, :func:`settle`).

    Examples
    --------
    >>> check()  # no interrupt pending: nothing happens
    """
    if _flag.is_set() and not _state["quiet"]:
        raise KeyboardInterrupt


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A block that a SIGINT does not cut in two: inside it an interrupt only sets the flag; the
    block ends with :func:`check` (unless it raised already). Signals are handled in the main
    thread, so only the main thread's blocks count; in another thread this is :func:`check` at
    the end."""
    main = threading.current_thread() is threading.main_thread()
    _state["defer"] += main
    try:
        yield
    finally:
        _state["defer"] -= main
    if not _state["defer"]:
        check()


def settle() -> None:
    """The interrupt has been reported: further SIGINTs only set the flag, :func:`check` no longer
    raises, and the redelivery stops (the command is on its way out)."""
    _state["quiet"] = True
    _end_redelivery()


def _end_redelivery() -> None:
    with _lock:
        if _state["stop"] is not None:
            _state["stop"].set()


def _redeliver(main_ident: int, stop: threading.Event) -> None:
    kill = getattr(signal, "pthread_kill", None)
    while not stop.wait(REDELIVERY):
        with _lock:
            if stop.is_set():
                return
            if kill is not None:
                kill(main_ident, signal.SIGINT)
            else:  # pragma: no cover - platforms without pthread_kill
                import _thread

                _thread.interrupt_main()


def _handler(signum, frame) -> None:
    _flag.set()
    if _state["thread"] is None and not _state["quiet"] and _state["stop"] is not None:
        _state["thread"] = threading.Thread(
            target=_redeliver,
            args=(threading.main_thread().ident, _state["stop"]),
            name="airship-casadi-interrupt",
            daemon=True,
        )
        _state["thread"].start()
    if _state["defer"] or _state["quiet"]:
        return
    raise KeyboardInterrupt


@contextlib.contextmanager
def handling() -> Iterator[threading.Event]:
    """Install the SIGINT handler for the block and yield the flag (set from the first SIGINT in
    the block; cleared on entry and exit). The previous handler is restored on exit. A SIGINT
    that was blocked until now (pending) is delivered on entry.

    A no-op outside the main thread, inside another ``handling`` block, and when SIGINT is not
    Python's default handler: ignored (a background job, a pool worker) or the user's own."""
    if (
        threading.current_thread() is not threading.main_thread()
        or _state["installed"]
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield _flag
        return
    _flag.clear()
    _state.update(defer=0, quiet=False, installed=True, stop=threading.Event(), thread=None)
    previous = signal.signal(signal.SIGINT, _handler)
    previous_hook = sys.unraisablehook

    def unraisable(info) -> None:
        # an interrupt raised where Python cannot propagate it (a weakref callback, __del__) is
        # not printed: the flag is set and the redelivery raises it again where it can go
        if not isinstance(info.exc_value, KeyboardInterrupt):
            previous_hook(info)

    sys.unraisablehook = unraisable
    if hasattr(signal, "pthread_sigmask"):  # a pending SIGINT only sets the flag here
        _state["defer"] = 1
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        _state["defer"] = 0
    try:
        yield _flag
    finally:
        _end_redelivery()
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = previous_hook
        _flag.clear()
        _state.update(defer=0, quiet=False, installed=False, stop=None, thread=None)


def ready(event: str) -> None:
    """Print ``airship-casadi: ready: <event>`` on stderr if :data:`READY_ENV` is ``1``.

    Parameters
    ----------
    event : str
        What happened (``start``, ``commit PATH`` …).
    """
    if os.environ.get(READY_ENV) == "1":
        print(f"airship-casadi: ready: {event}", file=sys.stderr, flush=True)
