"""Six emulated drives (motor model) on a python-can virtual bus of their own: the tests' robot."""

from __future__ import annotations

import itertools
import time
from typing import Sequence

import canopen

from clhero_hw_control.can_bus import NOTIFIER_CYCLE_S
from clhero_hw_control.drive_profiles import MCD_EPOS_60W, DriveProfile
from clhero_hw_control.epos_emulator import EposEmulator, MotorModel

_channels = itertools.count()


class EmulatedDrives:
    """The drives, their motor model and the bus they are on (`channel`: open it to reach them)."""

    def __init__(self, name: str, initial_angles: Sequence[float] = (0.0,) * 6,
                 profile: DriveProfile = MCD_EPOS_60W) -> None:
        self.channel = f"{name}_{next(_channels)}_{time.monotonic_ns()}"
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = NOTIFIER_CYCLE_S  # a disconnect waits this long, not 1 s
        self.network.connect(interface="virtual", channel=self.channel, receive_own_messages=False)
        self.model = MotorModel(initial_angles=list(initial_angles))
        self.emulator = EposEmulator(self.network, self.model, profile=profile)
        self.emulator.start_ticker(0.001, self.model.advance)

    def close(self) -> None:
        self.emulator.stop()
        self.network.disconnect()
