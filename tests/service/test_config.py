"""Configuration: TOML file, environment and CLI overrides, and the checks the daemon refuses to start on."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.errors import ConfigurationError
from orchestrator.log import configure_logging
from orchestrator.service.config import ServiceConfig, load_config

EXAMPLE = Path(__file__).resolve().parents[2] / "ops" / "amrorch.example.toml"


def test_the_shipped_example_is_the_defaults():
    assert load_config(EXAMPLE, environ={}) == ServiceConfig()


def test_environment_overrides_the_file_and_options_override_both(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[http]\nport = 9001\nhost = "127.0.0.1"\n[policy]\ntick_period = 0.5\n')
    env = {"AMRORCH_HTTP_PORT": "9002", "AMRORCH_DATABASE_URL": "sqlite:///x.db", "AMRORCH_FLEET_PACE": "4"}
    config = load_config(path, environ=env, overrides={"http.port": 9003, "http.host": None})
    assert config.http.port == 9003 and config.http.host == "127.0.0.1"
    assert config.database.url == "sqlite:///x.db" and config.fleet.pace == 4.0
    assert config.policy.tick_period == 0.5 and config.policy.event().tick_period == 0.5
    assert load_config(environ={"AMRORCH_CONFIG": str(path)}).http.port == 9001


def test_every_goal_records_the_fleets_sim_time_limit_in_its_policy():
    config = load_config(environ={"AMRORCH_FLEET_MAX_SIM_TIME": "900", "AMRORCH_POLICY_HELP_TIMEOUT": "60"})
    policy = config.goal_policy()
    assert (policy.max_sim_time, policy.help_timeout, policy.tick_period) == (900.0, 60.0, 0.1)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[htp]\nport = 1\n", "unknown section [htp]"),
        ("[http]\nprot = 1\n", "unknown key http.prot"),
        ("[http]\nport = 'x'\n", "http.port: expected int"),
        ("[http\n", "line 1"),
    ],
)
def test_a_bad_file_names_the_file_and_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigurationError, match="bad.toml") as info:
        load_config(path, environ={})
    assert message in str(info.value)


def test_a_bad_environment_value_names_the_variable():
    with pytest.raises(ConfigurationError, match="AMRORCH_WORKERS_COUNT: expected int"):
        load_config(environ={"AMRORCH_WORKERS_COUNT": "many"})


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"http.host": "0.0.0.0"}, "set http.token"),
        ({"workers.count": -1}, "must be >= 0"),
        ({"workers.heartbeat": 6.0}, "at most half of workers.lease_ttl"),
        ({"workers.capacity": 0}, "must be >= 1"),
        ({"fleet.source": "ros:lab"}, "use `sim:<scenario>` or `vda5050:mqtt://HOST:PORT`"),
        ({"fleet.source": "vda5050:tcp://x"}, "fleet.source 'tcp://x': expected mqtt://HOST:PORT"),
        ({"fleet.source": "vda5050:mqtt://127.0.0.1:1883", "fleet.robots": "r=a/b"}, "fleet.map: a vda5050 fleet"),
        (
            {"fleet.source": "vda5050:mqtt://127.0.0.1:1883", "fleet.map": "lab", "fleet.robots": "idmind"},
            "fleet.robots: 'idmind' is not name=manufacturer/serialNumber",
        ),
        (
            {"fleet.source": "vda5050:mqtt://127.0.0.1:1883", "fleet.map": "lab", "fleet.robots": "a=m/1, a=m/2"},
            "robot 'a' is listed twice",
        ),
        ({"fleet.pace": -1.0}, "must be >= 0"),
        ({"fleet.max_sim_time": 0.0}, "fleet.max_sim_time 0.0: must be > 0"),
        ({"world.snapshot_every": 0.0}, "must be > 0"),
    ],
)
def test_refused_combinations(overrides, message):
    with pytest.raises(ConfigurationError, match=message):
        load_config(environ={}, overrides=overrides).check()


def test_serve_refuses_a_public_bind_without_a_token(tmp_path, monkeypatch):
    monkeypatch.delenv("AMRORCH_HTTP_TOKEN", raising=False)
    try:
        result = CliRunner().invoke(app, ["serve", "--db", f"sqlite:///{tmp_path / 'a.db'}", "--host", "0.0.0.0"])
    finally:
        configure_logging("warning")  # the runner's stderr, which logging was bound to, is closed now
    assert result.exit_code == 2
    assert "is not a loopback address: set http.token" in result.output


@pytest.mark.parametrize("unit", ["amrorch.service", "amrorch-worker@.service"])
def test_the_systemd_units_start_commands_with_options_the_cli_has(unit):
    from typer.testing import CliRunner

    from orchestrator.cli import app

    text = (EXAMPLE.parent / unit).read_text()
    (exec_start,) = [line for line in text.splitlines() if line.startswith("ExecStart=")]
    command, *args = exec_start.removeprefix("ExecStart=").split()[1:]
    helped = CliRunner().invoke(app, [command, "--help"])
    assert helped.exit_code == 0, helped.output
    for option in (a for a in args if a.startswith("--")):
        assert option in helped.output, f"{unit}: {command} has no option {option}"


def test_a_vda5050_fleet_names_its_broker_map_and_robots():
    overrides = {
        "fleet.source": "vda5050:mqtt://127.0.0.1:1883",
        "fleet.map": "lab",
        "fleet.robots": "idmind=amrorch/idmind, r2=acme/SN-42",
    }
    config = load_config(environ={}, overrides=overrides).check()
    assert config.fleet.is_vda5050 and config.fleet.scenario == "lab"
    from orchestrator.adapters.vda5050.fleet import vda_fleet

    fleet = vda_fleet(config.fleet.source, config.fleet.map, config.fleet.robots)
    assert (fleet.broker.host, fleet.broker.port) == ("127.0.0.1", 1883)
    assert [str(v) for v in fleet.robots.values()] == ["amrorch/idmind", "acme/SN-42"]
    assert set(fleet.locations) >= {"dock", "warehouse_1", "workstation_2"}
