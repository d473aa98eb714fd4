"""GET /events/stream: Server-Sent Events from a position, resumable with Last-Event-ID."""

from __future__ import annotations

import httpx
import pytest

from tests.service.conftest import GOAL


def read_events(url: str, count: int, **kwargs) -> list[dict[str, str]]:
    """The first `count` SSE events of a GET, as dicts of their fields."""
    events, current = [], {}
    with httpx.stream("GET", url, timeout=30, **kwargs) as response:
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/event-stream")
        for line in response.iter_lines():
            if not line:
                if current:
                    events.append(current)
                    current = {}
                if len(events) == count:
                    break
                continue
            if line.startswith(":"):
                continue
            name, _, value = line.partition(": ")
            current[name] = value
    return events


@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
def test_event_stream_resumes_after_last_event_id(running):
    for i in range(3):
        running.client.post("/goals", json=dict(GOAL, mission_id=f"s{i}"))
    first = read_events(f"{running.url}/events/stream", 4)
    assert [int(e["id"]) for e in first] == [1, 2, 3, 4]
    assert first[1]["event"] == "PolicyConfigured" and first[2]["event"] == "GoalAccepted"
    resumed = read_events(f"{running.url}/events/stream", 3, headers={"Last-Event-ID": first[-1]["id"]})
    assert [int(e["id"]) for e in resumed] == [5, 6, 7]
    only = read_events(f"{running.url}/events/stream?from=2&mission=s2", 2)
    assert [e["event"] for e in only] == ["PolicyConfigured", "GoalAccepted"]
    assert all('"stream_id": "mission-s2"' in e["data"] for e in only)
    unknown = running.client.get("/events/stream", params={"mission": "nope"})
    assert unknown.status_code == 404 and "nope" in unknown.json()["detail"]


@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
def test_event_stream_delivers_events_appended_while_connected(running):
    import threading

    got: list[list[dict[str, str]]] = []
    reader = threading.Thread(
        target=lambda: got.append(read_events(f"{running.url}/events/stream", 2, headers={"Last-Event-ID": "1"}))
    )
    reader.start()
    running.client.post("/goals", json=dict(GOAL, mission_id="live"))
    reader.join(30)
    assert [e["event"] for e in got[0]] == ["PolicyConfigured", "GoalAccepted"]


@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
def test_a_malformed_last_event_id_is_422(running):
    response = running.client.get("/events/stream", headers={"Last-Event-ID": "abc"})
    assert response.status_code == 422 and response.json()["detail"][0]["loc"] == ["header", "last-event-id"]


def test_shutdown_ends_open_event_streams(tmp_path):
    import threading
    import time

    from tests.service.conftest import start_daemon

    daemon, thread = start_daemon(f"sqlite:///{tmp_path / 'log.db'}", **{"workers.count": 0})
    url = f"http://127.0.0.1:{daemon.port}/events/stream"
    ended = threading.Event()

    def listen() -> None:
        try:
            with httpx.stream("GET", url, timeout=30) as response:
                for _ in response.iter_lines():
                    pass
        except httpx.HTTPError:
            pass
        ended.set()

    listener = threading.Thread(target=listen, daemon=True)
    listener.start()
    time.sleep(0.5)
    started = time.monotonic()
    daemon.shutdown()
    thread.join(20)
    assert not thread.is_alive() and ended.wait(5)
    assert time.monotonic() - started < 10
