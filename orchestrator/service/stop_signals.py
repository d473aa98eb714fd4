"""Stop on SIGINT/SIGTERM without setting a threading.Event inside a signal handler.

Python runs a signal handler in the main thread between two bytecodes, which may be
inside that very Event's `wait`, holding the lock of its condition: `Event.set()`
there waits for a lock its own thread holds, forever (seen: an `amrorch worker` that
never stopped after SIGTERM, its main thread in `Event.wait` under the handler's
`Event.set`). So the handler only writes a byte to a pipe, which takes no lock, and a
thread of its own reads the pipe and sets the Event.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from types import FrameType

_STOP, _DONE = b"s", b"d"

Handler = Callable[[int, FrameType | None], None]


@contextlib.contextmanager
def stop_on_signals(
    stop: threading.Event,
    signals: Sequence[signal.Signals] = (signal.SIGINT, signal.SIGTERM),
    *,
    also: Handler | None = None,
) -> Iterator[None]:
    """Within the block, each of `signals` sets `stop` (from a watcher thread) and calls `also` in the
    handler itself (it must take no lock; uvicorn's `handle_exit` only sets flags). The previous handlers
    come back at the end. Only the main thread may install handlers: elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)

    def handler(signum: int, frame: FrameType | None) -> None:
        with contextlib.suppress(OSError):  # a full pipe already holds a stop
            os.write(write_end, _STOP)
        if also is not None:
            also(signum, frame)

    def watch() -> None:
        while os.read(read_end, 1) == _STOP:
            stop.set()

    watcher = threading.Thread(target=watch, name="stop-signals", daemon=True)
    watcher.start()
    previous = {sig: signal.signal(sig, handler) for sig in signals}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        os.set_blocking(write_end, True)
        os.write(write_end, _DONE)
        watcher.join()
        os.close(read_end)
        os.close(write_end)


__all__ = ["stop_on_signals"]
