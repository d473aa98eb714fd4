"""SIGTERM/SIGINT stop a worker or the daemon even when they arrive inside the stop Event's own wait."""

from __future__ import annotations

import signal
import threading

from orchestrator.service.stop_signals import stop_on_signals


def test_a_signal_arriving_while_the_main_thread_holds_the_events_lock_still_stops():
    """Inside `Event.wait` the main thread holds the lock of the Event's condition; a handler that called
    `Event.set()` there waited for that lock forever (a worker that never stopped after SIGTERM)."""
    stop = threading.Event()
    with stop_on_signals(stop):
        with stop._cond:  # where Event.wait is between waking up and returning
            signal.raise_signal(signal.SIGTERM)  # the handler runs here, in this thread
            assert not stop.is_set()
        assert stop.wait(5)


def test_the_previous_handlers_come_back_and_also_runs_in_the_handler():
    before = signal.getsignal(signal.SIGINT)
    stop, seen = threading.Event(), []
    with stop_on_signals(stop, (signal.SIGINT,), also=lambda signum, frame: seen.append(signum)):
        assert signal.getsignal(signal.SIGINT) is not before
        signal.raise_signal(signal.SIGINT)
        assert stop.wait(5)
    assert seen == [signal.SIGINT]
    assert signal.getsignal(signal.SIGINT) is before


def test_off_the_main_thread_it_installs_nothing():
    stop, handlers = threading.Event(), []

    def elsewhere():
        with stop_on_signals(stop):
            handlers.append(signal.getsignal(signal.SIGTERM))

    before = signal.getsignal(signal.SIGTERM)
    thread = threading.Thread(target=elsewhere)
    thread.start()
    thread.join()
    assert handlers == [before] and not stop.is_set()
