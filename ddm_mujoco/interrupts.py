"""Ctrl-C (and SIGTERM) that are not lost.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the main thread happens to be, and
an exception raised in some places is printed and dropped (measured: 3 of 6 SIGINTs were lost while
a sweep's worker was being forked, inside ``os.fork()``'s at-fork hooks; a run's Ctrl-C was lost
once in a fresh-clone CI run). :func:`remembered` raises the interrupt as usual and also remembers
it, so that a loop can raise it again at its next step.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def remembered(signals=(signal.SIGINT,)) -> Iterator[Callable[[], bool]]:
    """Within the block, ``signals`` raise ``KeyboardInterrupt`` and are remembered; yields
    ``interrupted()``, true once one came. Only in the main thread (elsewhere a signal cannot be
    handled), and SIGINT only where it has Python's default handler or an enclosing block's (a
    process that ignores Ctrl-C, such as a sweep's worker, keeps ignoring it); a signal in a nested
    block is remembered by the enclosing ones too."""
    hit: list[int] = []
    chosen = []
    if threading.current_thread() is threading.main_thread():
        ours = (signal.default_int_handler,)
        chosen = [
            s
            for s in signals
            if s != signal.SIGINT
            or signal.getsignal(s) in ours
            or hasattr(signal.getsignal(s), "remembered")
        ]
    previous = {s: signal.getsignal(s) for s in chosen}
    outer = [h.remembered for h in previous.values() if hasattr(h, "remembered")]  # nested blocks

    def on_signal(signum, frame):
        for record in (hit, *outer):
            record.append(signum)
        raise KeyboardInterrupt

    on_signal.remembered = hit
    for s in chosen:
        signal.signal(s, on_signal)
    try:
        yield lambda: bool(hit)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
