"""The parameters of the simulation node (sim_control_interface and hil_simulation): declared
with their descriptors and ranges, read into one SimNodeSettings record."""


from __future__ import annotations

from dataclasses import dataclass

from rclpy.node import Node

from clhero_core.drive_law import DriveParameters
from clhero_core.lockstep import ANNOUNCE_PERIOD_S
from clhero_core.robot_geometry import LEG_SHAPES
from clhero_core.ros.actuator_node import declare_command_timeout
from clhero_core.ros.parameters import LiveParameter, parameter_declarer

from .laser import LaserSettings
from .mocap import MocapSettings
from .rendering import CAMERA_AZIMUTH_DEG, CAMERA_DISTANCE_M, CAMERA_ELEVATION_DEG, CameraView
from .robot_model import RobotModelParameters
from .simulation import INITIAL_POSES
from .treadmill import TreadmillSettings

#: The shortest lockstep_timeout_s: several of the command interface's announcements of a tick it
#: holds for a participant fit in it, so a participant deciding never passes for a silent command interface.
LOCKSTEP_TIMEOUT_MIN_S = 4 * ANNOUNCE_PERIOD_S


@dataclass(frozen=True)
class LockstepSettings:
    """The lockstep parameters (docs/simulation.md "Lockstep")."""

    enabled: bool
    rate_hz: float
    command_delay_s: float
    timeout_s: float
    repeat_period_s: float


@dataclass(frozen=True)
class SimNodeSettings:
    """The node's ROS parameters, read once (defaults in config/sim_control.yaml)."""

    model: RobotModelParameters
    drive: DriveParameters
    control_period: float
    command_timeout: float
    max_relay_lag: float
    real_time_factor: float
    rates: dict
    status_rate: float
    initial_pose: str
    world: str
    frame_id: str
    base_frame: str
    start_paused: bool
    viewer: bool
    render_folder: str
    render_period: float
    render_size: tuple[int, int]
    render_view: CameraView
    video_file: str
    lockstep: LockstepSettings
    bench: "BenchSimSettings"
    laser: LaserSettings
    laser_frame: str
    #: In lockstep, the nodes that take every scan (the SLAM, a recorder): the physics waits at its
    #: start until they listen, so that each holds every scan from the first, the same on every run.
    scan_listeners_expected: tuple[str, ...] = ()


@dataclass(frozen=True)
class BenchSimSettings:
    """The test bench in simulation (docs/test-bench.md): motion capture and the belt's motor."""

    mocap: bool
    mocap_settings: MocapSettings
    robot_tracker: str
    bench_tracker: str
    capture_frame: str
    treadmill: TreadmillSettings
    belt_state_rate_hz: float
    #: In lockstep with bench_control awaited, the physics also waits at its start for bench_log
    #: to listen: its log then holds the whole run, the same on every run.
    log_expected: bool = False


def declare_parameters(node: Node) -> SimNodeSettings:
    """Declare every parameter with its descriptor and range; return the values as the core's dataclasses."""
    declare = parameter_declarer(node)

    return SimNodeSettings(
        model=RobotModelParameters(
            leg_shape=declare("leg_shape", "c160", f"C-leg variant: {', '.join(sorted(LEG_SHAPES))}"),
            timestep=declare("timestep", 0.001, "Physics step [s]", 1e-4, 0.01),
            leg_stiffness_n_per_m=declare("leg_stiffness", 8166.0, "Leg compliance stiffness [N/m]", 1.0, 1e7),
            leg_damping_ns_per_m=declare("leg_damping", 100.0, "Leg compliance damping [N s/m]", 0.0, 1e5),
            floor_friction=declare("floor_friction", 0.9, "Floor friction coefficient", 0.0, 5.0),
            leg_contact_rows=declare("leg_contact_rows", 1, "Collision capsule rows per leg (1 or 2)", 1, 2)),
        drive=DriveParameters(
            position_gain=declare("position_gain", 100.0, "Drive position gain [N m/rad]", 0.0, 10000.0),
            velocity_gain=declare("velocity_gain", 2.0, "Drive velocity gain [N m s/rad]", 0.0, 1000.0),
            hold_integral_gain=declare("hold_integral_gain", 200.0, "Integral gain while holding [N m/(rad s)]",
                                       0.0, 100000.0),
            hold_integral_limit=declare("hold_integral_limit", 4.0, "Integral torque limit [N m]", 0.0, 100.0),
            max_following_error=declare("max_following_error", 0.5, "Largest reference lead [rad]", 0.01, 10.0),
            default_acceleration=declare("default_acceleration", 1200.0,
                                         "Profile acceleration when a command gives none [rad/s^2]", 1.0, 1e5)),
        control_period=declare("control_period", 0.005,
                               "Period of the drives' profile/torque law [s] (a multiple of the step)",
                               1e-4, 0.02),
        command_timeout=declare_command_timeout(node, "s of sim time"),
        max_relay_lag=declare("max_relay_lag_s", 0.05,
                              "The simulation waits when the newest legs_state_com is older than this [s of sim "
                              "time] (the stack is not keeping up); 0 = never wait", 0.0, 10.0),
        real_time_factor=declare("real_time_factor", 1.0, "Simulation speed vs wall time; 0 = as fast as possible",
                                 0.0, 1000.0, live=LiveParameter(lambda value: node.set_real_time_factor(value))),
        rates={name: declare(f"{name}_rate_hz", default, f"Rate of {name} [Hz of sim time]; 0 = off", 0.0, 2000.0)
               for name, default in (("legs_state", 200.0), ("joint_state", 50.0), ("ground_truth", 50.0),
                                     ("imu", 50.0), ("clock", 50.0),
                                     ("scan", 1.0 / LaserSettings.scan_period_s))},
        status_rate=declare("status_rate_hz", 10.0, "Rate of ~/status [Hz of wall time]", 0.1, 100.0),
        initial_pose=declare("initial_pose", "lying", f"Pose at start and reset: {', '.join(INITIAL_POSES)}"),
        world=declare("world", "flat", "Terrain: flat, slope, step, stairs, uneven or obstacles, with parameters "
                      "as kind:name=value,... (clhero_sim_control/terrain.py)"),
        frame_id=declare("ground_truth_frame", "world", "Frame of the ground-truth pose"),
        base_frame=declare("base_frame", "base_link", "Frame of the chassis"),
        start_paused=declare("start_paused", False, "Start with the simulation paused"),
        viewer=declare("viewer", False, "Open MuJoCo's live viewer (needs a display)"),
        render_folder=declare("render_folder", "", "Write PNG frames here ('' = off)"),
        render_period=declare("render_period_s", 0.5, "Sim time between rendered frames [s]", 0.01, 60.0),
        render_view=CameraView(
            declare("render_camera_distance", CAMERA_DISTANCE_M, "Tracking camera distance [m]", 0.1, 50.0),
            declare("render_camera_elevation_deg", CAMERA_ELEVATION_DEG, "Tracking camera elevation [deg]", -90.0,
                    90.0),
            declare("render_camera_azimuth_deg", CAMERA_AZIMUTH_DEG,
                    "Tracking camera azimuth [deg] (90: looking along +y, at the right side)", -360.0, 360.0)),
        render_size=(declare("render_width", 640, "Frame width [px]", 16, 4096),
                     declare("render_height", 360, "Frame height [px]", 16, 4096)),
        video_file=declare("render_video_file", "", "Animated GIF of the frames, written at shutdown"),
        lockstep=LockstepSettings(
            enabled=declare("lockstep", False, "Lockstep: the physics waits at each tick until the command interface "
                            "answers it (every participant has acted on it)"),
            rate_hz=declare("lockstep_rate_hz", 100.0, "Ticks per second of sim time: the patterns' decision rate "
                            "(the command interface's state_relay_rate_hz must be the same)", 1.0, 1000.0),
            command_delay_s=declare("command_delay_s", 0.005, "Lockstep: a tick's answer acts this much sim time "
                                    "after the tick [s] (rounded to control periods; the hardware path's wait for "
                                    "the drives' next cycle)", 0.0, 0.1),
            timeout_s=declare("lockstep_timeout_s", 5.0, "Lockstep: a tick unanswered this long [s of wall time], "
                              "with no word from the command interface that it holds it for a participant, "
                              "halts the legs and runs the simulation free until the answers come back",
                              LOCKSTEP_TIMEOUT_MIN_S, 600.0),
            repeat_period_s=declare("lockstep_repeat_period_s", 0.5, "Lockstep: until the first answer, the "
                                    "waiting tick's outputs are published again this often [s of wall time] (for "
                                    "nodes that matched after it)", 0.05, 10.0)),
        bench=_declare_bench(declare),
        laser=LaserSettings(
            noise=declare("laser_noise", True, "The laser's readings carry the URG-04LX's documented accuracy as "
                          "noise (clhero_sim_control/laser.py)"),
            seed=declare("laser_noise_seed", LaserSettings.seed, "Seed of the laser's noise (the same run, the "
                         "same scans)", 0, 2 ** 31 - 1)),
        laser_frame=declare("laser_frame", "laser", "Frame of the laser's scans (the robot description's laser link)"),
        scan_listeners_expected=tuple(declare(
            "scan_listeners_expected", [""], "Lockstep: the nodes that take every scan (the SLAM; a recorder of "
            "scan and legs_odom); the physics waits at its start until each subscribes to scan and to the leg "
            "odometry, so each holds every scan from the first (clhero_bringup --slam adds slam)") or ()),
    )


def _declare_bench(declare) -> BenchSimSettings:
    defaults = MocapSettings()
    return BenchSimSettings(
        mocap=declare("mocap", False, "Publish motion capture's trackables (/vrpn_mocap/<tracker>/pose) as an "
                                      "OptiTrack system over VRPN would (docs/test-bench.md)"),
        mocap_settings=MocapSettings(
            rate_hz=declare("mocap_rate_hz", defaults.rate_hz, "Captures per second [Hz of sim time]", 1.0, 1000.0),
            latency_s=declare("mocap_latency_s", defaults.latency_s, "A capture is published this long after it "
                              "[s of sim time]", 0.0, 0.1),
            position_noise_m=declare("mocap_position_noise_m", defaults.position_noise_m,
                                     "Position noise per axis, one standard deviation [m]", 0.0, 0.1),
            angle_noise_rad=declare("mocap_angle_noise_rad", defaults.angle_noise_rad,
                                    "Orientation noise, one standard deviation [rad]", 0.0, 0.5),
            seed=declare("mocap_seed", defaults.seed, "Seed of the capture noise (the same run, the same noise)",
                         0, 2 ** 31 - 1)),
        robot_tracker=declare("robot_tracker", "clhero", "The robot's trackable (vrpn_mocap's tracker name)"),
        bench_tracker=declare("bench_tracker", "test_bench", "The bench's trackable (treadmill world)"),
        capture_frame=declare("capture_frame", "world", "The frame the captured poses are given in"),
        treadmill=TreadmillSettings(
            set_point_timeout_s=declare("belt_set_point_timeout_s", 0.5, "Treadmill: a belt set-point older than "
                                        "this stops the belt [s of sim time]", 0.01, 10.0),
            set_point_delay_s=declare("belt_set_point_delay_s", 0.02, "Treadmill: a set-point acts this long after "
                                      "the capture it was computed from [s of sim time] (more than mocap_latency_s)",
                                      0.0, 1.0),
            lockstep=False,  # the node's own lockstep decides (SimControlInterfaceNode)
            expected=declare("belt_set_points_expected", False, "Treadmill in lockstep: bench_control is part of "
                             "the stack, its set-points are awaited from the first capture on (clhero_bringup "
                             "--bench sets it)")),
        belt_state_rate_hz=declare("belt_state_rate_hz", 50.0, "Treadmill: rate of belt/state [Hz of sim time]",
                                   0.1, 1000.0),
        log_expected=declare("bench_log_expected", False, "Treadmill in lockstep: bench_log is part of the stack, "
                             "the physics waits at its start for it to listen (clhero_bringup --bench sets it)"))
