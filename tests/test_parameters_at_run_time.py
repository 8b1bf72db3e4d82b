"""Parameters set at run time take effect or are refused with a reason (clhero_core.ros.parameters):
the command interface's limits and timeout, the gait pattern interface's timeouts, the
simulation's real-time factor; read-only ones, use_sim_time, out-of-range values and a set that
is refused in part change nothing. Sets go through the nodes' set_parameters services, as
`ros2 param set` sends them."""

from __future__ import annotations

import time

import pytest
import rclpy
from chain_helpers import Chain, Spinner, leg_request, wait_until
from rclpy.parameter import Parameter
from rcl_interfaces.srv import SetParameters, SetParametersAtomically

from clhero_core.leg_commands import CommandLimits, LegCommandSet
from clhero_core.ros.parameters import USE_SIM_TIME_REFUSAL
from clhero_core.ros.services import call_blocking
from clhero_core.ros.topics import LEG_COMMAND_REQUEST
from clhero_gait_controller.command_gate import CommandGate
from clhero_msgs.msg import SimulationStatus
from clhero_msgs.srv import LegCommandRequest
from clhero_sim_control.sim_control_interface import SimControlInterfaceNode

from test_chain_in_process import start_spinning

Accepted = LegCommandRequest.Response.ACCEPTED
Invalid = LegCommandRequest.Response.INVALID_COMMAND


@pytest.fixture
def chain(ros_context):
    chain = Chain(ros_context)
    yield chain
    chain.close()


def set_parameters(node: rclpy.node.Node, target: str, atomically: bool = False, **values):
    """Set parameters of the node named target through its service; the results (one per
    parameter, or one for an atomic set)."""
    service_type = SetParametersAtomically if atomically else SetParameters
    client = node.create_client(service_type, f"/{target}/{'set_parameters_atomically' if atomically else 'set_parameters'}")
    try:
        assert client.wait_for_service(timeout_sec=5.0)
        request = service_type.Request(parameters=[Parameter(name, value=value).to_parameter_msg()
                                                   for name, value in values.items()])
        response = call_blocking(client, request, 5.0)
        assert response is not None
        return [response.result] if atomically else list(response.results)
    finally:
        node.destroy_client(client)


def test_a_lowered_velocity_limit_halts_the_faster_legs_and_refuses_faster_commands(chain, ros_context):
    start_spinning(chain, ros_context, 5.1)
    commander = chain.commander
    [result] = set_parameters(commander.node, "command_interface", max_leg_velocity=3.0)
    assert result.successful, result.reason
    assert chain.command_interface.get_parameter("max_leg_velocity").value == 3.0
    # at once, not at the next command: the latched 5.1 rad/s breaks the limit
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [0.0] * 6, 2.0)
    client = commander.node.create_client(LegCommandRequest, LEG_COMMAND_REQUEST)
    assert client.wait_for_service(timeout_sec=5.0)
    assert call_blocking(client, leg_request("spinner", vel=[3.001] * 6), 5.0).ans == Invalid  # just outside
    assert call_blocking(client, leg_request("spinner", vel=[-3.001] * 6), 5.0).ans == Invalid  # either sense
    time.sleep(0.3)  # the spinner's own 5.1 rad/s, sent at 50 Hz, is refused all along
    assert chain.recorder.last_state().vel.tolist() == [0.0] * 6
    assert call_blocking(client, leg_request("spinner", vel=[-3.0] * 6), 5.0).ans == Accepted  # just inside
    [result] = set_parameters(commander.node, "command_interface", max_leg_velocity=38.0)
    assert result.successful
    assert wait_until(lambda: chain.recorder.last_state().vel.tolist() == [5.1] * 6, 5.0)  # raised: obeyed again


def test_the_gate_applies_new_limits_and_timeouts_at_once():
    now = [0.0]
    gate = CommandGate(CommandLimits(max_velocity=10.0, max_acceleration=100.0), 0.5, clock=lambda: now[0])
    gate.set_active("p")
    command = LegCommandSet(new_command=[True] * 6, vel=[2.0] * 6, acel=[80.0] * 6, decel=[80.0] * 6,
                            new_acel_profile=[True] * 6)
    answer, why, _ = gate.request("p", command)
    assert answer.name == "ACCEPTED", why
    assert gate.set_limits(CommandLimits(max_velocity=2.0, max_acceleration=80.0)) is None  # at the limits: runs on
    halted = gate.set_limits(CommandLimits(max_velocity=2.0, max_acceleration=79.9))  # its profile breaks it
    assert halted is not None and halted.table.vel == [0.0] * 6
    assert gate.request("p", command)[0].name == "INVALID_COMMAND"
    gate.set_limits(CommandLimits(max_velocity=1.99, max_acceleration=80.0))
    assert gate.request("p", command)[0].name == "INVALID_COMMAND"
    gate.set_limits(CommandLimits(max_velocity=2.0, max_acceleration=80.0))
    assert gate.request("p", command)[0].name == "ACCEPTED"
    # a shorter pattern timeout, from the last heartbeat on
    gate.heard_from("p")
    gate.set_pattern_timeout(0.2)
    assert gate.pattern_timeout == 0.2
    now[0] = 0.2
    assert gate.check_silence() is None
    now[0] = 0.2001
    assert gate.check_silence() is not None


def test_refused_sets_say_why_and_change_nothing(chain):
    node = chain.commander.node
    command_interface = chain.command_interface
    [read_only] = set_parameters(node, "command_interface", watchdog_rate_hz=30.0)
    assert not read_only.successful and "read-only" in read_only.reason
    assert command_interface.get_parameter("watchdog_rate_hz").value == 50.0
    [sim_time] = set_parameters(node, "command_interface", use_sim_time=True)
    assert not sim_time.successful and sim_time.reason == USE_SIM_TIME_REFUSAL
    assert command_interface.get_parameter("use_sim_time").value is False
    [negative] = set_parameters(node, "command_interface", max_leg_velocity=-1.0)
    assert not negative.successful and "range" in negative.reason
    [above] = set_parameters(node, "command_interface", max_leg_velocity=1000.1)
    assert not above.successful
    assert command_interface.get_parameter("max_leg_velocity").value == pytest.approx(38.0, abs=0.01)
    # all or nothing: a set refused in part changes no parameter of it
    [partly] = set_parameters(node, "command_interface", atomically=True, max_leg_velocity=3.0, watchdog_rate_hz=30.0)
    assert not partly.successful
    assert command_interface.get_parameter("max_leg_velocity").value == pytest.approx(38.0, abs=0.01)
    assert command_interface._gate.limits.max_velocity == pytest.approx(38.0, abs=0.01)
    [timeout] = set_parameters(node, "command_interface", pattern_timeout_s=0.3)
    assert timeout.successful and command_interface._gate.pattern_timeout == 0.3


def test_the_gait_pattern_interface_timeouts_take_effect(chain):
    node, manager = chain.commander.node, chain.manager
    [operator] = set_parameters(node, "gait_pattern_interface", operator_timeout_s=0.3)
    assert operator.successful
    watch = manager._manager.operators
    assert watch.timeout_s == 0.3
    watch.heard("pad", 0.0)
    assert watch.is_heard("pad", 0.3) and not watch.is_heard("pad", 0.3001)
    [liveness] = set_parameters(node, "gait_pattern_interface", pattern_liveness_timeout_s=5.0)
    assert liveness.successful and manager._liveness_timeout == 5.0
    [refused] = set_parameters(node, "gait_pattern_interface", operator_timeout_s=0.05)  # below its range
    assert not refused.successful and watch.timeout_s == 0.3


def test_the_real_time_factor_set_at_run_time_paces_the_simulation(ros_context):
    simulation = SimControlInterfaceNode(context=ros_context, parameter_overrides=[
        Parameter("real_time_factor", value=1.0), Parameter("status_rate_hz", value=20.0)])
    node = rclpy.create_node("rtf_setter", context=ros_context)
    statuses: list[SimulationStatus] = []
    node.create_subscription(SimulationStatus, "/sim_control_interface/status", statuses.append, 50)
    spinner = Spinner([simulation, node])

    def sim_time_advance_over(wall_s: float) -> float:
        start = statuses[-1].sim_time
        time.sleep(wall_s)
        return statuses[-1].sim_time - start

    try:
        assert wait_until(lambda: len(statuses) > 2, 10.0)
        at_one = sim_time_advance_over(1.0)
        [result] = set_parameters(node, "sim_control_interface", real_time_factor=0.25)
        assert result.successful
        time.sleep(0.2)
        at_a_quarter = sim_time_advance_over(1.0)
        # paced on wall time: a quarter of the advance, whatever the machine (it keeps up with 1x)
        assert 0.8 < at_one < 1.2, at_one
        assert 0.15 < at_a_quarter < 0.35, at_a_quarter
    finally:
        spinner.stop()
        simulation.destroy_node()
        node.destroy_node()
