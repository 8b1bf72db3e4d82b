"""The simulation node (real node in-process, real DDS): its relay throttle (it waits while the leg
states relayed to the patterns lag more than max_relay_lag_s behind it, and runs free again when
the relay catches up or falls silent), and its world parameter."""

from __future__ import annotations

import threading
import time

import pytest
import rclpy
from chain_helpers import Spinner, wait_until
from rclpy.parameter import Parameter

from clhero_core.ros.qos import STATE_QOS
from clhero_core.ros.topics import LEGS_STATE_COM
from clhero_msgs.msg import LegState, SimulationStatus
from std_srvs.srv import SetBool
from clhero_sim_control.sim_control_interface import SimControlInterfaceNode


def test_the_simulation_waits_for_a_lagging_relay(ros_context):
    simulation = SimControlInterfaceNode(context=ros_context, parameter_overrides=[
        Parameter("real_time_factor", value=0.0), Parameter("max_relay_lag_s", value=0.05),
        Parameter("status_rate_hz", value=50.0), Parameter("start_paused", value=True)])
    node = rclpy.create_node("fake_relay", context=ros_context)
    relay = node.create_publisher(LegState, LEGS_STATE_COM, STATE_QOS)
    statuses: list[SimulationStatus] = []
    node.create_subscription(SimulationStatus, "/sim_control_interface/status", statuses.append, 50)
    relaying = threading.Event()
    relayed_stamp = [1.0]  # the relay is stuck at 1 s of sim time

    def relay_loop() -> None:
        while relaying.is_set():
            message = LegState(pos=[0.0] * 6, vel=[0.0] * 6, torq=[0.0] * 6)
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(int(relayed_stamp[0] * 1e9), 10**9)
            relay.publish(message)
            time.sleep(0.02)

    spinner = Spinner([simulation, node])
    thread = threading.Thread(target=relay_loop, daemon=True)
    try:
        assert wait_until(lambda: relay.get_subscription_count() > 0 and statuses, 5.0)
        relaying.set()
        thread.start()
        # paused until the relay is heard: running free before it, the simulation could be past
        # the relay's 1 s already
        assert wait_until(lambda: simulation._throttle._relayed_sim_time == 1.0, 5.0)
        pause = node.create_client(SetBool, "/sim_control_interface/pause")
        assert pause.wait_for_service(timeout_sec=5.0)
        future = pause.call_async(SetBool.Request(data=False))
        assert wait_until(future.done, 5.0) and future.result().success
        time.sleep(1.0)
        held = statuses[-1]
        assert held.sim_time < 1.0 + 0.05 + 0.01, held.sim_time  # waits at 50 ms ahead of the relay
        assert held.relay_wait_wall_s > 0.5
        relayed_stamp[0] = 3.0  # the relay catches up to 3 s: the simulation runs on to 3.05 s and waits
        assert wait_until(lambda: 3.0 < statuses[-1].sim_time < 3.0 + 0.05 + 0.01, 5.0), statuses[-1].sim_time
        relaying.clear()
        thread.join()
        # a relay silent for 0.5 s holds nothing back: as fast as possible again
        assert wait_until(lambda: statuses[-1].sim_time > 10.0, 10.0), statuses[-1].sim_time
    finally:
        relaying.clear()
        spinner.stop()
        simulation.destroy_node()
        node.destroy_node()


def test_a_bad_world_stops_the_node_with_the_reason(ros_context):
    with pytest.raises(SystemExit, match="parameter world: unknown world 'moon'"):
        SimControlInterfaceNode(context=ros_context, parameter_overrides=[Parameter("world", value="moon")])


def test_the_world_parameter_builds_the_terrain(ros_context):
    simulation = SimControlInterfaceNode(context=ros_context, parameter_overrides=[
        Parameter("world", value="step:height_m=0.07"), Parameter("start_paused", value=True)])
    try:
        assert simulation.simulation.world.height_m == 0.07
        assert simulation.simulation.model.geom("step_0").size[2] == pytest.approx(0.035)
    finally:
        simulation.destroy_node()
