"""The robot's six emulated EPOS drives on one python-can bus (no ROS): the hardware interface's test
peer. Each drive is an EmulatedEpos (emulated_epos.py: built from its type's own object table,
speaking real CANopen frames); their motion comes from a MotionBackend (motor_model.MotorModel, or
the MuJoCo simulation in hil_simulation).
"""


from __future__ import annotations

import threading
import time
from typing import Callable, Optional

import canopen


from . import epos_objects as obj
from .drive_commands import DriveWiring
from .drive_profiles import MCD_EPOS_60W, DriveProfile


from .emulated_epos import EmulatedEpos, EmulatorSettings, emulated_serial_number
from .motor_model import MotionBackend, MotorModel

#: The emulator's API: the six drives, and what building them takes (defined beside it).
__all__ = ["EposEmulator", "EmulatedEpos", "EmulatorSettings", "MotionBackend", "MotorModel", "emulated_serial_number"]


class EposEmulator:
    """The robot's six drives on one bus (the wiring says which node turns which leg)."""

    def __init__(self, network: canopen.Network, backend: MotionBackend, wiring: DriveWiring = DriveWiring(),
                 settings: EmulatorSettings = EmulatorSettings(), clock: Callable[[], float] = time.monotonic,
                 profile: DriveProfile = MCD_EPOS_60W) -> None:
        self.network, self.backend, self.wiring, self.clock = network, backend, wiring, clock
        self.drives = {node: EmulatedEpos(node, wiring.leg_of(node) - 1, wiring.sense(node), backend, network,
                                          settings, clock, profile)
                       for node in sorted(wiring.leg_nodes)}
        network.subscribe(obj.SYNC_COB_ID, self._on_sync)
        self._ticker: Optional[threading.Thread] = None
        self._running = False

    def _on_sync(self, can_id: int, data: bytes, timestamp: float) -> None:
        for drive in self.drives.values():
            drive.on_sync()

    def drive_of_leg(self, leg: int) -> EmulatedEpos:
        return self.drives[self.wiring.node_of(leg)]

    def tick(self, now: Optional[float] = None) -> None:
        """The drives' motion: call it from the thread that moves the backend, after each step."""
        now = self.clock() if now is None else now
        for drive in self.drives.values():
            drive.tick(now)

    def start_ticker(self, period: float = 0.001, advance: Optional[Callable[[float], None]] = None) -> None:
        """Run the drives' bus timers (heartbeats) every `period` on a thread of their own, and
        with `advance` (a MotorModel's) also move the backend and tick the motion there. A
        simulation that moves the backend itself calls tick() after its steps: its stalls (a
        rendered frame) then never silence the drives' heartbeats."""
        self._running = True

        def run() -> None:
            next_time = time.monotonic()
            while self._running:
                if advance is not None:
                    advance(period)
                    self.tick()
                now = self.clock()
                for drive in self.drives.values():
                    drive.tick_bus(now)
                next_time += period
                delay = next_time - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
                elif delay < -0.1:
                    next_time = time.monotonic()

        self._ticker = threading.Thread(target=run, name="epos-emulator", daemon=True)
        self._ticker.start()

    def stop(self) -> None:
        self._running = False
        if self._ticker is not None:
            self._ticker.join(timeout=2.0)
            self._ticker = None
