"""Limits at exactly their value: the emulated CAN controller's transmit queue holds exactly
tx_queue_length frames, and wall-clock stamps map to sim time through the latest ground truth
(both senses, none before it)."""

from __future__ import annotations

import itertools

import can
import pytest

from clhero_harness.sim_observer import ClockRelation
from clhero_hw_control.emulated_can import EmulatedController

_channels = itertools.count()


@pytest.mark.parametrize("length", [1, 4, 10])
def test_the_transmit_queue_holds_exactly_its_length(length):
    inner = can.Bus(interface="virtual", channel=f"queue_length_{next(_channels)}")
    # the bus is held by another node's frame for a while: what is sent meanwhile queues up
    controller = EmulatedController(inner, tx_queue_length=length, arbitration_delay_s=2.0)
    try:
        for index in range(length):
            controller.send(can.Message(arbitration_id=0x100 + index, data=b"\x00", is_extended_id=False))
        assert controller.queued() == length
        with pytest.raises(can.CanOperationError, match="Transmit buffer full"):
            controller.send(can.Message(arbitration_id=0x200, data=b"\x00", is_extended_id=False))
        assert controller.queued() == length  # the refused frame took no place
    finally:
        controller.shutdown()


def test_wall_stamps_map_to_sim_time_through_the_latest_ground_truth():
    relation = ClockRelation(wall_stamps=True)
    assert relation.sim_time_of(1000.0) is None  # no ground truth yet
    relation.heard(wall_s=1000.0, sim_s=5.0)
    assert relation.sim_time_of(1000.25) == pytest.approx(5.25)  # later
    assert relation.sim_time_of(999.75) == pytest.approx(4.75)  # earlier
    assert relation.sim_time_of(1000.0) == pytest.approx(5.0)
    relation.heard(wall_s=1010.0, sim_s=14.0)  # the simulation ran a little slower than the wall
    assert relation.sim_time_of(1010.5) == pytest.approx(14.5)
    relation.heard(wall_s=0.0, sim_s=0.0)  # a wall clock at its epoch is a pair like any other
    assert relation.sim_time_of(0.5) == pytest.approx(0.5)
    on_sim_time = ClockRelation(wall_stamps=False)
    assert on_sim_time.sim_time_of(3.5) == 3.5  # a sim-time stamp is what it says
