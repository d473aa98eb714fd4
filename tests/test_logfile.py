"""`amrorch events export|import`: JSON Lines out and back in, and bad input named by file and line."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.store import open_store
from tests.golden.goldens import golden_lines, golden_path

runner = CliRunner()
GOLDEN = golden_path("case_4_1")


def _write(tmp_path, lines: list[str], name: str = "log.jsonl"):
    path = tmp_path / name
    path.write_text("".join(t + "\n" for t in lines))
    return path


def _events(url: str) -> int:
    with open_store(url) as store:
        return store.last_position()


def test_import_then_export_gives_the_file_back(tmp_path, sqlite_url):
    result = runner.invoke(app, ["events", "import", str(GOLDEN), "--db", sqlite_url])
    assert result.exit_code == 0, result.output
    lines = golden_lines(GOLDEN)
    assert f"imported {len(lines)} of {len(lines)} events" in result.output
    out = tmp_path / "out.jsonl"
    result = runner.invoke(app, ["events", "export", "--zero-wall-clock", "--out", str(out), "--db", sqlite_url])
    assert result.exit_code == 0, result.output
    assert out.read_text() == GOLDEN.read_text()
    result = runner.invoke(app, ["events", "export", "--db", sqlite_url])
    assert result.output.splitlines() == lines


def test_export_zeroes_the_wall_clock_only_when_asked(tmp_path, sqlite_url):
    lines = golden_lines(GOLDEN)
    n = next(i for i, t in enumerate(lines, start=1) if json.loads(t)["type"] == "PlanProduced")
    path = _write(tmp_path, _mutate(lines, n, lambda o: o["payload"].update(wall_time=1.25)))
    assert runner.invoke(app, ["events", "import", str(path), "--db", sqlite_url]).exit_code == 0

    def wall_time(*flags: str) -> float:
        result = runner.invoke(app, ["events", "export", *flags, "--db", sqlite_url])
        assert "recorded_at" not in result.output
        return json.loads(result.output.splitlines()[n - 1])["payload"]["wall_time"]

    assert (wall_time(), wall_time("--zero-wall-clock")) == (1.25, 0.0)


def test_import_keeps_metadata_and_sim_time(sqlite_url):
    runner.invoke(app, ["events", "import", str(GOLDEN), "--db", sqlite_url])
    lines = [json.loads(t) for t in golden_lines(GOLDEN)]
    with open_store(sqlite_url) as store:
        records = store.read_all(decode=False)
    assert [(r.stream_id, r.stream_version, r.metadata, r.sim_time) for r in records] == [
        (x["stream"], x["version"], x["metadata"], x["sim_time"]) for x in lines
    ]
    assert any(r.causation_id for r in records) or all("causation_id" not in x["metadata"] for x in lines)


def _mutate(lines: list[str], n: int, change) -> list[str]:
    obj = json.loads(lines[n - 1])
    change(obj)
    return [*lines[: n - 1], json.dumps(obj), *lines[n:]]


BAD_LINES = {
    "not json": (lambda lines: [*lines[:4], "{not json", *lines[5:]], 5, "not JSON"),
    "NaN": (
        lambda lines: [*lines[:5], lines[5].replace('"sim_time": 0.0', '"sim_time": NaN'), *lines[6:]],
        6,
        "NaN is not a JSON value",
    ),
    "version gap": (lambda lines: _mutate(lines, 5, lambda o: o.update(version=o["version"] + 1)), 5, "expected"),
    "unknown type": (
        lambda lines: _mutate(lines, 7, lambda o: o.update(type="RobotTeleported")),
        7,
        "unknown event type 'RobotTeleported'",
    ),
    "missing key": (lambda lines: _mutate(lines, 3, lambda o: o.pop("sim_time")), 3, "missing sim_time"),
    "bad payload": (lambda lines: _mutate(lines, 4, lambda o: o["payload"].update(bogus=1)), 4, "payload does not fit"),
    "unknown metadata": (
        lambda lines: _mutate(lines, 6, lambda o: o["metadata"].update(user="x")),
        6,
        "metadata user cannot be imported",
    ),
    "newer schema": (
        lambda lines: _mutate(lines, 8, lambda o: o.update(schema_version=99)),
        8,
        "newer than this code knows",
    ),
    "bad epoch": (
        lambda lines: _mutate(lines, 9, lambda o: o["metadata"].update(epoch="two")),
        9,
        "metadata epoch must be a positive integer",
    ),
}


@pytest.mark.parametrize("case", list(BAD_LINES))
def test_a_bad_line_names_the_file_and_line_exits_2_and_writes_nothing(case, tmp_path, sqlite_url):
    make, n, words = BAD_LINES[case]
    path = _write(tmp_path, make(golden_lines(GOLDEN)))
    result = runner.invoke(app, ["events", "import", str(path), "--db", sqlite_url])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(f"amrorch: error: {path}:{n}: ")
    assert words in result.output
    assert _events(sqlite_url) == 0


def test_a_payload_field_the_file_lacks_takes_its_default(tmp_path, sqlite_url):
    # An export from before a field with a default was added still imports.
    lines = golden_lines(GOLDEN)
    n = next(i for i, text in enumerate(lines, start=1) if json.loads(text)["type"] == "PolicyConfigured")
    path = _write(tmp_path, _mutate(lines, n, lambda o: o["payload"].pop("name")))
    assert runner.invoke(app, ["events", "import", str(path), "--db", sqlite_url]).exit_code == 0
    with open_store(sqlite_url) as store:
        assert store.read_all(n, 1, decode=False)[0].payload["name"] == "default"


def test_a_command_id_used_twice_is_refused(tmp_path, sqlite_url):
    lines = golden_lines(GOLDEN)
    # Two appends of one event each (a tick's events share their append's command_id).
    ids = [json.loads(text)["metadata"].get("command_id") for text in lines]
    first, second = [n for n, cid in enumerate(ids, start=1) if cid and ids.count(cid) == 1 and n > 1][:2]
    lines = _mutate(lines, first, lambda o: o["metadata"].update(command_id="c1"))
    lines = _mutate(lines, second, lambda o: o["metadata"].update(command_id="c1"))
    result = runner.invoke(app, ["events", "import", str(_write(tmp_path, lines)), "--db", sqlite_url])
    assert result.exit_code == 2, result.output
    assert f":{second}: command_id 'c1' was used for another append (line {first})" in result.output


def test_import_after_db_upgrade_skips_the_lab_world_it_already_holds(sqlite_url):
    assert runner.invoke(app, ["db", "upgrade", "--db", sqlite_url]).exit_code == 0
    assert _events(sqlite_url) == 1
    result = runner.invoke(app, ["events", "import", str(GOLDEN), "--db", sqlite_url])
    assert result.exit_code == 0, result.output
    total = len(golden_lines(GOLDEN))
    assert f"imported {total - 1} of {total} events" in result.output
    assert _events(sqlite_url) == total


def test_import_into_a_log_that_holds_other_events_is_refused(sqlite_url):
    other = golden_path("case_4_2")
    assert runner.invoke(app, ["events", "import", str(other), "--db", sqlite_url]).exit_code == 0
    before = _events(sqlite_url)
    result = runner.invoke(app, ["events", "import", str(GOLDEN), "--db", sqlite_url])
    assert result.exit_code == 2
    assert f"{GOLDEN}:" in result.output and "import into an empty database" in result.output
    assert _events(sqlite_url) == before


def test_a_missing_file_is_a_one_line_error(tmp_path, sqlite_url):
    result = runner.invoke(app, ["events", "import", str(tmp_path / "nope.jsonl"), "--db", sqlite_url])
    assert result.exit_code == 2
    assert result.output.strip() == f"amrorch: error: {tmp_path / 'nope.jsonl'}: no such file"


def test_a_log_written_by_leased_workers_imports_with_its_epochs(tmp_path, sqlite_url):
    """Events a lease holder wrote carry its epoch; an import writes them again under that epoch."""
    import threading
    import time

    from orchestrator.events import PolicyConfigured
    from orchestrator.runtime.claims import LeasedClaims
    from orchestrator.runtime.worker import FleetSource, FleetWorker
    from orchestrator.service.goals import GoalIn, accept_goal

    source = f"sqlite:///{tmp_path / 'source.db'}"
    with open_store(source) as store:
        goal = {
            "robot": "idmind",
            "mission_id": "m1",
            "orders": [
                {"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}
            ],
        }
        accept_goal(store, GoalIn.model_validate(goal), PolicyConfigured())
        stop = threading.Event()
        first = FleetWorker(store, FleetSource("lab"), worker_id="w1", claims=LeasedClaims(store, ttl=0.2), pace=0.0)
        first.heartbeat()
        while first.stats.sim_time < 20.0:
            first.step(stop)
        time.sleep(0.3)
        second = FleetWorker(store, FleetSource("lab"), worker_id="w2", claims=LeasedClaims(store, ttl=60), pace=0.0)
        second.heartbeat()
        while second.drivers:
            second.step(stop)
        written = [(r.stream_id, r.metadata) for r in store.read_all(decode=False)]
    assert {m.get("epoch") for _, m in written} >= {1, 2}
    out = tmp_path / "leased.jsonl"
    assert runner.invoke(app, ["events", "export", "--out", str(out), "--db", source]).exit_code == 0
    result = runner.invoke(app, ["events", "import", str(out), "--db", sqlite_url])
    assert result.exit_code == 0, result.output
    with open_store(sqlite_url) as store:
        assert [(r.stream_id, r.metadata) for r in store.read_all(decode=False)] == written


def test_a_command_that_writes_a_stream_twice_with_another_between_is_refused(tmp_path, sqlite_url):
    lines = golden_lines(GOLDEN)
    objs = [json.loads(t) for t in lines]
    n = next(
        i for i in range(1, len(objs) - 1) if objs[i - 1]["stream"] == objs[i + 1]["stream"] != objs[i]["stream"]
    )  # lines n, n+1, n+2 (1-based): streams A, B, A

    def same_append(o):
        o["metadata"] = {"command_id": "c2"}

    for k in (n, n + 1, n + 2):
        lines = _mutate(lines, k, same_append)
    result = runner.invoke(app, ["events", "import", str(_write(tmp_path, lines)), "--db", sqlite_url])
    assert result.exit_code == 2 and f":{n + 2}: command_id 'c2' appends to" in result.output
    assert _events(sqlite_url) <= 1  # nothing of the file (the lab world of `db upgrade` at most)


def test_a_line_that_is_not_utf8_is_named_by_its_number_and_nothing_is_imported(tmp_path, sqlite_url):
    path = tmp_path / "bytes.jsonl"
    path.write_bytes("\n".join(golden_lines(GOLDEN)[:5]).encode() + b"\n\xff\xfe\n")
    result = runner.invoke(app, ["events", "import", str(path), "--db", sqlite_url])
    assert result.exit_code == 2 and f"{path}:6: not UTF-8 text (byte 0xff at column 1)" in result.output
    with open_store(sqlite_url) as store:
        assert store.last_position() <= 1  # at most the lab world an empty log is given
