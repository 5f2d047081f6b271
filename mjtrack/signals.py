"""Ctrl-C across native solvers and code that swallows it.

OSQP installs its own process-wide SIGINT handler while it solves; a Ctrl-C that lands then,
outside its iteration checks, is swallowed and the run goes on as if nothing happened.
filterpy's ``update`` catches every exception around inv(S) with a bare ``except:``, so a
``KeyboardInterrupt`` raised there is lost too. Two measures keep every SIGINT for Python,
which raises ``KeyboardInterrupt`` in the main thread:

- native helper threads (BLAS) start with SIGINT blocked (:func:`held`, around importing
  numpy when mjtrack is imported first), so the kernel never hands them the signal;
- inside :func:`held` the main thread blocks SIGINT too, around each native solve and each
  filter update; on leaving, a pending SIGINT reaches Python's handler at once. Both last
  milliseconds, so Ctrl-C still stops a command within a second.
"""

import signal
import threading
from contextlib import contextmanager

_INTERRUPT = {signal.SIGINT}


@contextmanager
def held():
    """Hold SIGINT back from this thread (and from threads it starts) for the block; in a
    thread other than the main one, where Python never takes SIGINT, it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _INTERRUPT)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
