"""The robot in MuJoCo with its simulated drives: the sim interface's core, without ROS.

One concept: the simulated robot on the simulation's clock (its physics, its drives, its time in
whole nanosecond steps) and the timing of what the shell publishes from it.

`RobotSimulation` owns the compiled model (robot_model.py) and the drives (clhero_core.drive_law);
`take_command` takes a leg command (a re-send of the one being executed changes nothing), `step`
advances physics (the drives' profile runs once per control period, their PD at every physics
step) and halts every leg when no command has arrived for `command_timeout` of sim time (the
actuator's command watchdog: a paused simulation does not trip it), and the getters return what
the ROS shell publishes: leg angles wrapped to [0, 2*pi), velocities and motor torques, the
chassis' ground-truth pose and twist, and the IMU. `OutputSchedule`, `RealTimePacer`,
`RelayThrottle` and `CommandDelayLine` are the shell's timing: which stream is due at a sim time,
how long to sleep to keep a real-time factor, when to wait for the patterns' leg states to catch
up (free running), and when a lockstep tick's answer acts (docs/simulation.md "Lockstep").
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from typing import Optional, Sequence

import mujoco
import numpy as np

from clhero_core.actuator import LegStateSample
from clhero_core.angles import TWO_PI, yaw_from_quaternion
from clhero_core.drive_law import DriveParameters, LegDrives
from clhero_core.leg_commands import LegCommandSet
from clhero_core.leg_geometry import lowest_point_depth
from clhero_core.lockstep import stamp_ns_of, tick_period_ns
from clhero_core.robot_geometry import (CHASSIS_LENGTH_M, CHASSIS_WIDTH_M, HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M,
    HIP_POSITIONS_M, LEG_IDS, NUMBER_OF_LEGS)
from clhero_core.silence_watchdog import SilenceWatchdog

from .robot_model import RobotModelParameters, load_model
from .terrain import FlatWorld, TreadmillWorld, World

#: Start-up poses: lying = chassis on the floor with the legs up (the thesis' stand-by position,
#: pi); standing = legs at 0 on the floor.
INITIAL_POSES = {"lying": math.pi, "standing": 0.0}
#: Default of the command watchdog [s of sim time]: five missed keep-alives of the command
#: interface's 20 Hz re-send.
DEFAULT_COMMAND_TIMEOUT_S = 0.25
#: A pose set without a height is dropped from this far above its resting height [m].
POSE_DROP_HEIGHT_M = 0.002


@dataclass(frozen=True)
class BaseState:
    """Chassis ground truth: world position [m], orientation (w, x, y, z), twist in the base frame."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    linear_velocity: tuple[float, float, float]
    angular_velocity: tuple[float, float, float]

    @property
    def yaw(self) -> float:
        return yaw_from_quaternion(*self.orientation)


@dataclass(frozen=True)
class ImuReading:
    linear_acceleration: tuple[float, float, float]  # specific force in the IMU frame [m/s^2]
    angular_velocity: tuple[float, float, float]  # [rad/s]
    orientation: tuple[float, float, float, float]  # (w, x, y, z)


class RobotSimulation:
    """The CLHeRo in MuJoCo, driven by six simulated drives."""

    def __init__(self, model_parameters: RobotModelParameters = RobotModelParameters(),
                 drive_parameters: DriveParameters = DriveParameters(), initial_pose: str = "lying",
                 control_period: float = 0.005, command_timeout: float = DEFAULT_COMMAND_TIMEOUT_S,
                 world: World = FlatWorld()) -> None:
        if initial_pose not in INITIAL_POSES:
            raise ValueError(f"initial_pose must be one of {sorted(INITIAL_POSES)}, got {initial_pose!r}")
        # The PD of the drives is applied by MuJoCo's actuators: one set of gains for both.
        self.model_parameters = replace(model_parameters, motor_position_gain=drive_parameters.position_gain,
                                        motor_velocity_gain=drive_parameters.velocity_gain,
                                        motor_peak_torque_nm=drive_parameters.peak_torque)
        self.world = world
        self.model = load_model(self.model_parameters, world)
        #: Time is counted in whole steps of a whole number of nanoseconds: MuJoCo's own sum of
        #: timesteps drifts off them (by 1 ns from about 181 s of sim time at 1 ms steps), and every
        #: stamp out of the simulation, the lockstep's tick grid above all, is an integer of them.
        self.timestep_ns = int(round(self.model.opt.timestep * 1e9))
        if self.timestep_ns <= 0:
            raise ValueError(f"the model's timestep {self.model.opt.timestep!r} s is under a nanosecond")
        self.model.opt.timestep = self.timestep_ns / 1e9
        self.steps_taken = 0
        self.data = mujoco.MjData(self.model)
        self.drives = LegDrives(drive_parameters)
        #: Halts every leg when no command arrives for command_timeout [s of sim time].
        self.command_watchdog = SilenceWatchdog(command_timeout)
        self._executing: Optional[tuple] = None  # command_identity of what the drives execute
        self.initial_pose = initial_pose
        #: Physics steps per run of the drives' law (the PD itself acts at every step, in MuJoCo).
        self.control_steps = max(1, int(round(control_period / self.timestep)))
        joint = self.model.joint
        self._hip_qpos = np.array([joint(f"leg_{leg}").qposadr[0] for leg in LEG_IDS])
        self._hip_dof = np.array([joint(f"leg_{leg}").dofadr[0] for leg in LEG_IDS])
        self._compliance_qpos = np.array([joint(f"leg_{leg}_compliance").qposadr[0] for leg in LEG_IDS])
        self._compliance_dof = np.array([joint(f"leg_{leg}_compliance").dofadr[0] for leg in LEG_IDS])
        self._actuators = np.array([self.model.actuator(f"leg_{leg}_motor").id for leg in LEG_IDS])
        self._sensor = {name: (self.model.sensor(name).adr[0], self.model.sensor(name).dim[0])
                        for name in ("imu_accelerometer", "imu_gyro", "imu_orientation")}
        #: The test bench's belt (a treadmill world): its joint's places and its motor.
        self.has_belt = isinstance(world, TreadmillWorld)
        if self.has_belt:
            belt = joint("belt")
            self._belt_qpos, self._belt_dof = belt.qposadr[0], belt.dofadr[0]
            self._belt_actuator = self.model.actuator("belt_motor").id
            self._bench_site = self.model.site("bench_centre").id
        self.reset()

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """[s]: the nearest double to time_ns (stamp_ns_of gives time_ns back for 26 days of sim time)."""
        return float(self.data.time)

    @property
    def time_ns(self) -> int:
        return self.steps_taken * self.timestep_ns

    # ----------------------------------------------------------------- world
    def reset(self) -> None:
        """Back to the initial pose at t = 0, drives holding."""
        mujoco.mj_resetData(self.model, self.data)
        self.set_pose(0.0, 0.0, 0.0, [INITIAL_POSES[self.initial_pose]] * NUMBER_OF_LEGS)
        self.steps_taken = 0
        self.data.time = 0.0

    def reset_world(self) -> None:
        """The robot back to the initial pose at the origin, drives holding; time runs on.

        (Time going backwards would confuse every node on sim time, so the services reset the
        world, not the clock.)
        """
        self.set_pose(0.0, 0.0, 0.0, [INITIAL_POSES[self.initial_pose]] * NUMBER_OF_LEGS)

    def set_pose(self, x: float, y: float, yaw: float, leg_angles: Optional[Sequence[float]] = None,
                 z: Optional[float] = None) -> None:
        """Place the robot upright at (x, y) facing yaw, at rest; legs keep their angles unless given.

        Without z the robot is dropped from just above the height at which its lowest leg (or the
        chassis) rests on the ground under it (the world's terrain included).
        """
        values = [x, y, yaw] + ([] if leg_angles is None else list(leg_angles)) + ([] if z is None else [z])
        if not all(math.isfinite(value) for value in values):
            raise ValueError("pose values must be finite")
        if leg_angles is not None and len(leg_angles) != NUMBER_OF_LEGS:
            raise ValueError(f"leg_angles needs {NUMBER_OF_LEGS} values, got {len(leg_angles)}")
        angles = self.leg_positions() if leg_angles is None else np.mod(np.asarray(leg_angles, dtype=float), TWO_PI)
        if z is None:
            z = self.resting_height(x, y, yaw, angles) + POSE_DROP_HEIGHT_M
        qpos, qvel = self.data.qpos, self.data.qvel
        qpos[0:3] = (x, y, z)
        qpos[3:7] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
        qpos[self._hip_qpos] = angles
        qpos[self._compliance_qpos] = 0.0
        qvel[:] = 0.0
        self.data.qacc_warmstart[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.drives.reset(angles)

    def show_state(self, position: Sequence[float], orientation: Sequence[float], leg_angles: Sequence[float],
                   compressions: Sequence[float]) -> None:
        """Put the model in a recorded state (chassis position [m] and orientation (w, x, y, z), the
        legs' unwrapped angles [rad] and compressions [m]) at rest, for a picture of it; the drives
        and the clock are not touched."""
        qpos = self.data.qpos
        qpos[0:3], qpos[3:7] = position, orientation
        qpos[self._hip_qpos] = leg_angles
        qpos[self._compliance_qpos] = compressions
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def resting_height(self, x: float, y: float, yaw: float, leg_angles: Sequence[float]) -> float:
        """Height of the hips at which the robot at (x, y, yaw) with these leg angles rests on the
        ground [m]: on its lowest leg over the ground under that hip, or on its chassis."""
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)

        def ground_under(offset_x: float, offset_y: float) -> float:
            return self.world.ground_height(x + offset_x * cos_yaw - offset_y * sin_yaw,
                                            y + offset_x * sin_yaw + offset_y * cos_yaw)

        shape = self.model_parameters.shape
        on_legs = [ground_under(*HIP_POSITIONS_M[leg]) + lowest_point_depth(shape, angle)
                   for leg, angle in zip(LEG_IDS, leg_angles)]
        half_length, half_width = 0.5 * CHASSIS_LENGTH_M, 0.5 * CHASSIS_WIDTH_M
        on_chassis = [ground_under(sx * half_length, sy * half_width) + HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M
                      for sx in (-1.0, 0.0, 1.0) for sy in (-1.0, 0.0, 1.0)]
        return max(on_legs + on_chassis)

    # ----------------------------------------------------------------- drives
    def take_command(self, command: LegCommandSet) -> bool:
        """A leg command arrived (six legs, see LegCommandSet.size_problem): feed the watchdog and
        apply it, unless it is a re-send of what the drives execute. True when it changed them."""
        self.command_watchdog.feed(self.time)
        identity = command.command_identity()
        if identity == self._executing:
            return False
        self.drives.command(command)
        self._executing = identity
        return True

    @property
    def command_timeouts(self) -> int:
        """How often the command watchdog has halted the legs."""
        return self.command_watchdog.trips

    def step(self, count: int = 1) -> None:
        """Advance count physics steps, running the drives' law (and the command watchdog) once
        per control period."""
        data = self.data
        while count > 0:
            if self.command_watchdog.expired(self.time):
                self.drives.command(LegCommandSet.halt(default_profile=True))
                self._executing = None  # whatever comes next is obeyed, a re-send included
            steps = min(count, self.control_steps)
            data.ctrl[self._actuators] = self.drives.update(steps * self.timestep, data.qpos[self._hip_qpos].tolist(),
                                                            data.qvel[self._hip_dof].tolist())
            mujoco.mj_step(self.model, data, nstep=steps)
            self.steps_taken += steps
            data.time = self.time_ns / 1e9  # MuJoCo's sum of timesteps replaced by the count's
            count -= steps

    # ----------------------------------------------------------------- state
    def leg_positions(self) -> np.ndarray:
        """Leg angles wrapped to [0, 2*pi) [rad], index = leg - 1."""
        return np.mod(self.data.qpos[self._hip_qpos], TWO_PI)

    # Plain-list forms for the publishers (cheaper than numpy for six values).
    def leg_state(self) -> LegStateSample:
        """The legs now (ActuatorBackEnd.leg_state)."""
        return LegStateSample(self.leg_positions_list(), self.leg_velocities_list(), self.leg_efforts_list())

    def leg_positions_list(self) -> list[float]:
        return [angle % TWO_PI for angle in self.data.qpos[self._hip_qpos].tolist()]

    def leg_velocities_list(self) -> list[float]:
        return self.data.qvel[self._hip_dof].tolist()

    def leg_efforts_list(self) -> list[float]:
        return self.data.actuator_force[self._actuators].tolist()

    def leg_joint_state(self, index: int) -> tuple[float, float, float]:
        """(unwrapped angle [rad], velocity [rad/s], motor torque [N m]) of the leg at index (= leg - 1)."""
        data = self.data
        return (float(data.qpos[self._hip_qpos[index]]), float(data.qvel[self._hip_dof[index]]),
                float(data.actuator_force[self._actuators[index]]))

    def leg_joint_angles(self) -> np.ndarray:
        """Leg angles as integrated (unwrapped) [rad]."""
        return self.data.qpos[self._hip_qpos].copy()

    def leg_velocities(self) -> np.ndarray:
        return self.data.qvel[self._hip_dof].copy()

    def leg_efforts(self) -> np.ndarray:
        """Motor torques applied in the last step [N m] (what a drive's current measures)."""
        return self.data.actuator_force[self._actuators].copy()

    def leg_compressions(self) -> np.ndarray:
        """Compression of each leg's compliance [m] (positive = shortened)."""
        return self.data.qpos[self._compliance_qpos].copy()

    def leg_compression_rates(self) -> np.ndarray:
        """Compression velocity of each leg's compliance [m/s]."""
        return self.data.qvel[self._compliance_dof].copy()

    def base_state(self) -> BaseState:
        qpos, qvel = self.data.qpos, self.data.qvel
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, qpos[3:7])
        linear_in_base = rotation.reshape(3, 3).T @ qvel[0:3]
        return BaseState(tuple(qpos[0:3]), tuple(qpos[3:7]), tuple(linear_in_base), tuple(qvel[3:6]))

    def imu(self) -> ImuReading:
        values = {name: tuple(self.data.sensordata[adr:adr + dim]) for name, (adr, dim) in self._sensor.items()}
        return ImuReading(values["imu_accelerometer"], values["imu_gyro"], values["imu_orientation"])

    # ----------------------------------------------------------------- the test bench's belt
    def set_belt_speed(self, speed: float) -> None:
        """Drive the belt at speed [m/s]: its top surface towards -x (the bench's rear)."""
        self.data.ctrl[self._belt_actuator] = -speed

    def belt_speed(self) -> float:
        """The belt's speed [m/s] (positive: carrying the robot towards -x)."""
        return -float(self.data.qvel[self._belt_dof])

    def belt_travel(self) -> float:
        """How far the belt has run since the start [m]."""
        return -float(self.data.qpos[self._belt_qpos])

    def bench_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """The bench's centre (its trackable): position [m] and orientation (w, x, y, z)."""
        return tuple(float(value) for value in self.data.site_xpos[self._bench_site]), (1.0, 0.0, 0.0, 0.0)

    def chassis_on_floor(self) -> bool:
        """True when the chassis box touches the floor."""
        chassis, floor = self.model.geom("chassis").id, self.model.geom("floor").id
        return any({int(contact.geom1), int(contact.geom2)} == {chassis, floor}
                   for contact in self.data.contact[:self.data.ncon])


class OutputSchedule:
    """The sim-time period of one published stream: due() is True once per period, at the first
    call at or after each point of a grid of whole nanoseconds from 0 (a float sum of periods
    would drift off the lockstep's tick grid in a long run)."""

    def __init__(self, rate_hz: float) -> None:
        self.period_ns: Optional[int] = tick_period_ns(rate_hz) if rate_hz > 0.0 else None
        self.next_ns: Optional[int] = 0

    def due(self, sim_time: float) -> bool:
        now_ns = stamp_ns_of(sim_time)
        if self.next_ns is None or now_ns < self.next_ns:
            return False
        if self.period_ns is None:
            self.next_ns = None
        else:  # the next grid point after now: periods missed are skipped, not made up in a burst
            self.next_ns += self.period_ns * ((now_ns - self.next_ns) // self.period_ns + 1)
        return True


class RealTimePacer:
    """Keeps sim time at `real_time_factor` x wall time from an anchor (0 = as fast as possible).

    When the simulation falls more than `max_lag` [s of wall time] behind its schedule it stops
    trying to catch up and re-anchors (a burst of catch-up steps would starve the rest of the stack).
    """

    def __init__(self, real_time_factor: float, max_lag: float = 0.1) -> None:
        self.real_time_factor = real_time_factor
        self.max_lag = max_lag
        self._anchor = (0.0, 0.0)

    def anchor(self, wall_time: float, sim_time: float) -> None:
        self._anchor = (wall_time, sim_time)

    def sleep_needed(self, wall_time: float, sim_time: float) -> float:
        """How long to sleep before the next step [s] (0 when behind; re-anchors when far behind)."""
        if self.real_time_factor <= 0.0:
            return 0.0
        wall_start, sim_start = self._anchor
        ahead = wall_start + (sim_time - sim_start) / self.real_time_factor - wall_time
        if ahead < -self.max_lag:
            self.anchor(wall_time, sim_time)
        return max(0.0, ahead)


class RelayThrottle:
    """Holds the simulation back when the stack does not keep up with it (real_time_factor 0 or high).

    The patterns see leg states through the command interface's relay (legs_state_com). When the
    newest relayed state is more than `max_lag` [s of sim time] older than the simulation, the
    simulation waits, so that the patterns keep getting every relay slot instead of a thinned,
    late stream (running ahead of them would only buy speed with control quality). A relay that
    has been silent for `stale_after` [s of wall time] (no command interface, or a dead one) holds
    nothing back. max_lag 0 turns the throttle off.
    """

    def __init__(self, max_lag: float, stale_after: float = 0.5) -> None:
        self.max_lag = max_lag
        self.stale_after = stale_after
        self._relayed_sim_time = -math.inf
        self._relayed_wall_time = -math.inf
        self.waited_s = 0.0  # wall time spent holding back, in total

    @property
    def enabled(self) -> bool:
        return self.max_lag > 0.0

    def relayed(self, sim_time: float, wall_time: float) -> None:
        """A relayed state stamped sim_time arrived at wall_time."""
        self._relayed_sim_time = max(self._relayed_sim_time, sim_time)
        self._relayed_wall_time = wall_time

    def must_wait(self, sim_time: float, wall_time: float) -> bool:
        if not self.enabled or wall_time - self._relayed_wall_time > self.stale_after:
            return False
        return sim_time - self._relayed_sim_time > self.max_lag


class CommandDelayLine:
    """Lockstep: the answer to a tick acts `delay_ns` of sim time after the tick, whatever the
    machine's speed (a fixed latency instead of the wall time a free-running stack takes)."""

    def __init__(self, delay_ns: int) -> None:
        if delay_ns < 0:
            raise ValueError("the command delay cannot be negative")
        self.delay_ns = delay_ns
        self._line: deque = deque()  # (acts at [ns of sim time], command), in tick order

    def put(self, tick_ns: int, command: LegCommandSet) -> None:
        self._line.append((tick_ns + self.delay_ns, command))

    def due(self, now_ns: int) -> Optional[LegCommandSet]:
        """The newest command whose time has come (None when none has); older due ones are superseded."""
        command = None
        while self._line and self._line[0][0] <= now_ns:
            command = self._line.popleft()[1]
        return command

    def clear(self) -> None:
        self._line.clear()
