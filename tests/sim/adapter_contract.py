"""The RobotAdapter contract, written once: subclass it with `make_adapter` and `wait` hooks.

The simulator's adapter runs it in test_adapter.py; a real robot adapter would
subclass it the same way (its robot docked at a dock, with a reachable `destination`).
"""

import pytest

from orchestrator.robot import FAILURE_KINDS, ActionRejected, ActionStatus, RobotAdapter


class RobotAdapterContract:
    robot = "idmind"
    source, destination = "dock", "workstation_2"

    def make_adapter(self):
        raise NotImplementedError

    def wait(self, adapter, seconds):
        raise NotImplementedError

    def finish(self, adapter, handle, limit=600.0):
        waited = 0.0
        while not adapter.poll(handle).done and waited < limit:
            self.wait(adapter, 0.1)
            waited += 0.1
        return adapter.poll(handle)

    def move(self):
        return {"destination": self.destination, "r": self.robot, "source": self.source}

    def test_is_a_robot_adapter_naming_its_robots(self):
        adapter = self.make_adapter()
        assert isinstance(adapter, RobotAdapter) and self.robot in adapter.robots()

    def test_handle_carries_the_ports_in_order_and_a_result_stays_once_done(self):
        adapter = self.make_adapter()
        assert self.finish(adapter, adapter.start("undock", {"r": self.robot})).status is ActionStatus.SUCCESS
        handle = adapter.start("move_base", self.move())
        assert handle.arg_values == (self.source, self.destination, self.robot)
        result = self.finish(adapter, handle)
        assert result.status is ActionStatus.SUCCESS
        self.wait(adapter, 1.0)
        assert adapter.poll(handle) == result

    def test_clock_moves_forward(self):
        adapter = self.make_adapter()
        before = adapter.now()
        self.wait(adapter, 1.0)
        assert adapter.now() > before

    @pytest.mark.parametrize(
        "action, args", [("fly", {}), ("move_base", {"r": "idmind"}), ("dock", {"r": "idmind", "x": "1"})]
    )
    def test_malformed_calls_raise_action_rejected(self, action, args):
        with pytest.raises(ActionRejected):
            self.make_adapter().start(action, args)

    def test_halt_ends_a_running_action_and_leaves_a_finished_one_alone(self):
        adapter = self.make_adapter()
        self.finish(adapter, adapter.start("undock", {"r": self.robot}))
        handle = adapter.start("move_base", self.move())
        self.wait(adapter, 1.0)
        adapter.halt(handle)
        halted = adapter.poll(handle)
        assert halted.status is ActionStatus.HALTED and halted.failure_kind is None
        adapter.halt(handle)
        assert adapter.poll(handle) == halted

    def test_failures_name_a_taxonomy_kind(self):
        adapter = self.make_adapter()
        result = self.finish(adapter, adapter.start("move_base", self.move()))  # still docked
        assert result.status is ActionStatus.FAILURE and result.failure_kind in FAILURE_KINDS and result.detail

    def test_system_recoveries_are_actions_too(self):
        adapter = self.make_adapter()
        for start in (adapter.relocalise, adapter.back_up_and_clear, adapter.restart_software):
            handle = start(self.robot)
            assert handle.action == start.__name__ and self.finish(adapter, handle).done

    def test_robot_state_names_the_robot_and_where_it_stands(self):
        state = self.make_adapter().robot_state(self.robot)
        assert state.robot == self.robot and state.location == self.source and state.docked
        assert 0.0 <= state.battery <= 1.0
