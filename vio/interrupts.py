"""Ctrl-C and SIGTERM as `KeyboardInterrupt`, and sections they may not cut in half.

A `KeyboardInterrupt` raised between the header and the body of a pipe message leaves the backend child reading
a message that never ends: the run then waits for an answer forever. Inside `interrupts_deferred()` the signal
is only noted, and raised once the section is done.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def raise_interrupt(signum: int, frame: FrameType | None) -> None:
    """A signal handler: SIGTERM (or any signal) stops a command as Ctrl-C does."""
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold back SIGINT and SIGTERM for the duration of the block, then deliver them as their handlers say.

    Signals that are ignored stay ignored; outside the main thread (where Python runs no handlers) nothing
    changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {}
    for signum in _SIGNALS:
        handler = signal.getsignal(signum)
        if handler is not signal.SIG_IGN:
            previous[signum] = signal.SIG_DFL if handler is None else handler
            signal.signal(signum, lambda s, _f: caught.append(s))
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for caught_signum in dict.fromkeys(caught):
            signal.raise_signal(caught_signum)  # now under its own handler: KeyboardInterrupt, or the default's exit
