from typer.testing import CliRunner

from orchestrator.cli import app
from sim.trace import read_trace

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, ["sim", *args])


def test_sim_run_writes_a_trace_and_sim_plot_draws_it(tmp_path):
    trace = tmp_path / "lab.jsonl"
    result = invoke("run", "lab", "--seed", "3", "-o", str(trace))
    assert result.exit_code == 0, result.output
    assert "idmind: 7/7 steps done, last dock SUCCESS" in result.output
    records = read_trace(trace)
    assert records[0].kind == "meta" and records[0].data["seed"] == 3
    png = tmp_path / "lab.png"
    result = invoke("plot", str(trace), "-o", str(png))
    assert result.exit_code == 0, result.output
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_sim_run_reports_the_failure_that_ended_a_script(tmp_path):
    result = invoke("run", "case_4_2", "-o", str(tmp_path / "t.jsonl"))
    assert result.exit_code == 0, result.output
    assert "1/7 steps done, last move_base FAILURE (PathPlanningProblem" in result.output


def test_sim_run_with_a_bad_scenario_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("map: nowhere.yaml\n", encoding="utf-8")
    result = invoke("run", str(bad), "-o", str(tmp_path / "t.jsonl"))
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and f"{bad}:1: map: map file" in lines[0]
    result = invoke("run", "atlantis", "-o", str(tmp_path / "t.jsonl"))
    assert result.exit_code == 2 and "not a shipped name" in result.output


def test_sim_plot_of_a_missing_or_bad_trace_exits_2(tmp_path):
    result = invoke("plot", str(tmp_path / "none.jsonl"), "-o", str(tmp_path / "x.png"))
    assert result.exit_code == 2 and "cannot read trace" in result.output
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0, "kind": "pose", "robot": "r", "x": 0, "y": 0}\n', encoding="utf-8")
    result = invoke("plot", str(bad), "-o", str(tmp_path / "x.png"))
    assert result.exit_code == 2 and "no 'meta' record" in result.output


def test_sim_run_can_append_its_trace_to_the_event_log(tmp_path):
    from orchestrator.events import ActionFinished, InventoryChanged
    from orchestrator.store import open_store

    url = f"sqlite:///{tmp_path / 'log.db'}"
    result = invoke("run", "case_4_1", "-o", str(tmp_path / "t.jsonl"), "--db", url, "--mission", "m41")
    assert result.exit_code == 0, result.output
    assert "appended" in result.output
    store = open_store(url)
    try:
        mission = store.read_stream("mission-m41")
        finished = [r.event for r in mission if isinstance(r.event, ActionFinished)]
        assert finished[-1].failure_kind == "ObjectNotFound"
        assert all(r.correlation_id == "m41" for r in mission)
        assert mission[-1].sim_time > 10.0
        assert store.read_stream("robot-idmind") and not any(
            isinstance(r.event, InventoryChanged) for r in store.read_stream("world")
        )
    finally:
        store.close()


def test_pose_period_option_sets_the_sampling_rate(tmp_path):
    def poses(*extra):
        out = tmp_path / "p.jsonl"
        assert invoke("run", "lab", "-o", str(out), "--until", "20", *extra).exit_code == 0
        return sum(1 for r in read_trace(out) if r.kind == "pose")

    assert poses("--pose-period", "0.1") > 3 * poses("--pose-period", "1.0")
    result = invoke("run", "lab", "-o", str(tmp_path / "p.jsonl"), "--pose-period", "0")
    assert result.exit_code == 2 and "--pose-period must be positive" in result.output
