"""Bring-up profiles: validation, the command lines they produce, overrides, refusals."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import yaml

from clhero_bringup.node_host import Member
from clhero_bringup.profiles import (Bringup, Profile, ProfileError, command_line_overrides, load_profile, main,
    lockstep_participants, process_command, process_parameter, profile_names, resolve_cpus,
    ros_arguments)


def test_the_sim_profile_starts_the_whole_chain_on_sim_time():
    profile = load_profile("sim")
    names = [process.name for process in profile.processes]
    assert names == ["sim_control_interface", "gait_pattern_interface", "command_interface", "gait_patterns",
                     "legs_odometry", "robot_frames", "clhero_vel_interface"]
    arguments = {spec.name: ros_arguments(spec, profile) for spec in profile.processes}
    assert "use_sim_time:=false" in arguments["sim_control_interface"]  # it is the clock
    assert "use_sim_time:=true" in arguments["command_interface"]
    assert any(part.endswith("sim_control.yaml") for part in arguments["sim_control_interface"])
    patterns = next(spec for spec in profile.processes if spec.name == "gait_patterns")
    assert patterns.arguments == ("--patterns", "stand_up,lay_down,alternating_tripod,turn,step_climb,check_mode")
    assert "use_sim_time:=false" in arguments["legs_odometry"]  # its stamps are the leg states'
    assert any(part.endswith("clhero_odom.yaml") for part in arguments["legs_odometry"])
    odometry = process_command(next(spec for spec in profile.processes if spec.name == "legs_odometry"), profile)
    assert odometry[0].endswith("legs_odometry") and odometry[1:3] == ["--ros-args", "--params-file"]


def test_the_loop_shares_one_process_and_each_entry_keeps_its_own_parameters():
    profile = load_profile("sim")
    assert [spec.name for spec in profile.hosts()] == ["sim_control_interface", "gait_pattern_interface",
                                                       "legs_odometry", "robot_frames", "clhero_vel_interface"]
    loop = profile.hosts()[0]
    assert [spec.name for spec in profile.members(loop)] == ["sim_control_interface", "command_interface",
                                                             "gait_patterns"]
    assert profile.host_of("gait_patterns") == "sim_control_interface" == profile.host_of("sim_control_interface")
    assert profile.host_of("legs_odometry") == "legs_odometry"
    command = process_command(loop, profile)
    assert command[0].endswith("node_host") and command[1::2] == ["--member"] * 3
    members = [Member.from_argument(text) for text in command[2::2]]
    assert [(m.package, m.executable) for m in members] == [
        ("clhero_sim_control", "sim_control_interface"), ("clhero_gait_controller", "command_interface"),
        ("clhero_gait_controller", "gait_patterns")]
    for member, spec in zip(members, profile.members(loop)):  # each its own, no one else's
        assert list(member.ros_args) == ros_arguments(spec, profile)
        assert member.arguments == spec.arguments
    assert "use_sim_time:=false" in members[0].ros_args and "use_sim_time:=true" in members[1].ros_args
    assert "state_relay_rate_hz:=100.0" in members[1].ros_args and "state_relay_rate_hz:=100.0" not in members[0].ros_args
    # an override reaches its entry inside the shared process
    overridden = profile.with_overrides(["command_interface.pattern_timeout_s=0.7"])
    members = [Member.from_argument(text) for text in process_command(overridden.hosts()[0], overridden)[2::2]]
    assert "pattern_timeout_s:=0.7" in members[1].ros_args and "pattern_timeout_s:=0.7" not in members[0].ros_args
    separate = profile.with_separate_processes()
    assert separate.hosts() == separate.processes and len(separate.processes) == 7
    assert process_command(separate.processes[0], separate)[0].endswith("sim_control_interface")


SIMULATION = {"name": "a", "package": "clhero_sim_control", "executable": "sim_control_interface"}
COMMANDS = {"name": "b", "package": "clhero_gait_controller", "executable": "command_interface"}


@pytest.mark.parametrize("processes, message", [
    ([{**COMMANDS, "shares_process_with": "a"}, SIMULATION], "earlier entry"),  # the host listed later
    ([SIMULATION, {**COMMANDS, "shares_process_with": "nobody"}], "earlier entry"),
    ([SIMULATION, {**COMMANDS, "shares_process_with": "a"},  # no chains
      {"name": "c", "package": "clhero_odom", "executable": "legs_odometry", "shares_process_with": "b"}],
     "earlier entry"),
    ([SIMULATION, {**COMMANDS, "shares_process_with": "a", "cpus": [1]}], "runs on its CPUs"),
    ([SIMULATION, {"name": "b", "package": "clhero_teleop", "executable": "clhero_vel_interface",
                   "shares_process_with": "a"}], "clhero_teleop clhero_vel_interface cannot share a process"),
])
def test_a_bad_shared_process_is_refused_with_why(processes, message):
    with pytest.raises(ProfileError, match=message):
        Profile.from_mapping("bad", {"processes": processes})
    allowed = Profile.from_mapping("good", {"processes": [SIMULATION, {**COMMANDS, "shares_process_with": "a"}]})
    assert allowed.host_of("b") == "a"


def test_an_entry_that_cannot_host_others_is_refused():
    document = {"processes": [{"name": "a", "package": "clhero_teleop", "executable": "clhero_vel_interface"},
                              {"name": "b", "package": "clhero_odom", "executable": "legs_odometry",
                               "shares_process_with": "a"}]}
    with pytest.raises(ProfileError, match="clhero_teleop clhero_vel_interface cannot share a process"):
        Profile.from_mapping("bad", document)
    with pytest.raises(ProfileError, match="clhero_gait_controller gait_pattern_interface cannot share a process"):
        Profile.from_mapping("bad", {**document, "processes": [  # it waits inside a callback for the others
            {**document["processes"][0], "package": "clhero_gait_controller", "executable": "gait_pattern_interface"},
            document["processes"][1]]})
    good = Profile.from_mapping("good", {**document, "processes": [
        {**document["processes"][0], "package": "clhero_gait_controller", "executable": "command_interface"},
        document["processes"][1]]})
    assert good.host_of("b") == "a"


@pytest.mark.parametrize("text, message", [
    ("not json", "not JSON"),
    ('{"package": "clhero_odom"}', "needs text"),
    ('{"package": "clhero_odom", "executable": "legs_odometry", "ros_args": "-p x:=1"}', "lists of text"),
    ('{"package": "clhero_teleop", "executable": "teleop"}', "cannot share a process"),
])
def test_node_host_refuses_a_bad_member(text, message):
    with pytest.raises(ValueError, match=message):
        Member.from_argument(text)


def test_every_robot_profile_runs_the_leg_odometry_the_cmd_vel_interface_and_the_robots_frames():
    for name in ("sim", "hil", "hardware"):
        executables = [process.executable for process in load_profile(name).processes]
        assert {"legs_odometry", "clhero_vel_interface", "robot_frames"} <= set(executables), name


def test_a_stalled_childs_stacks_can_be_read_from_its_log(tmp_path):
    one = tmp_path / "one.yaml"
    one.write_text("processes:\n  - {name: odometry, package: clhero_odom, executable: legs_odometry}\n")
    bringup = Bringup(load_profile(str(one)), tmp_path / "logs")
    bringup.start()
    log = tmp_path / "logs" / "odometry.log"
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (log.exists() and "leg odometry:" in log.read_text()):
            time.sleep(0.1)
        text = bringup.dump_stacks("odometry")
        assert "most recent call first" in text and "spin" in text  # the main thread, in the executor
    finally:
        bringup.stop()
    assert bringup.dump_stacks("odometry") == "odometry is not running"


def test_overrides_apply_to_one_process_with_yaml_values():
    profile = load_profile("sim").with_overrides(["sim_control_interface.real_time_factor=0",
                                                  "sim_control_interface.render_folder=/tmp/x"])
    spec = profile.processes[0]
    assert spec.parameters == {"lockstep": True, "lockstep_rate_hz": 100.0, "real_time_factor": 0,
                               "render_folder": "/tmp/x"}
    command = ros_arguments(spec, profile)
    assert "real_time_factor:=0" in command and "render_folder:=/tmp/x" in command
    with pytest.raises(ProfileError, match="no process"):
        profile.with_overrides(["nobody.x=1"])
    with pytest.raises(ProfileError, match="process.parameter=value"):
        profile.with_overrides(["real_time_factor=1"])


@pytest.mark.parametrize("document, message", [
    ([], "must be a mapping"),
    ({"processes": []}, "non-empty list"),
    ({"processes": [{"name": "a", "package": "p"}]}, "executable"),
    ({"processes": [{"name": "a", "package": "p", "executable": "e", "colour": 1}]}, "unknown keys"),
    ({"processes": [{"name": "a", "package": "p", "executable": "e"}] * 2}, "used twice"),
    ({"processes": [{"name": "a", "package": "p", "executable": "e", "parameters": [1]}]}, "mapping"),
    ({"nodes": []}, "unknown keys"),
    ({"processes": [{"name": "a", "package": "p", "executable": "e", "cpus": [-1]}]}, "cpus"),
    ({"processes": [{"name": "a", "package": "p", "executable": "e", "cpus": "all"}]}, "cpus"),
])
def test_bad_profiles_are_refused_with_where(document, message):
    with pytest.raises(ProfileError, match=message):
        Profile.from_mapping("bad", document)


def test_a_profile_naming_a_missing_executable_starts_nothing(tmp_path, capsys):
    missing = tmp_path / "missing_executable.yaml"
    missing.write_text("processes:\n  - {name: a, package: clhero_hw_control, executable: no_such_interface}\n")
    with pytest.raises(ProfileError, match="clhero_hw_control has no executable no_such_interface"):
        Bringup(load_profile(str(missing)))
    assert main([str(missing)]) == 2
    assert "no_such_interface" in capsys.readouterr().err
    bad = tmp_path / "mine.yaml"
    bad.write_text("processes:\n  - {name: a, package: clhero_gait_controller, executable: command_interface,"
                   " parameter_files: [clhero_gait_controller/config/missing.yaml]}\n")
    with pytest.raises(ProfileError, match="missing.yaml"):
        Bringup(load_profile(str(bad)))
    assert main([str(tmp_path / "absent.yaml")]) == 2


def test_an_unknown_profile_name_lists_the_profiles_there_are(capsys):
    assert profile_names() == ["hardware", "hil", "sim", "teleop"]
    with pytest.raises(ProfileError, match=r"there is no profile named 'nosuch'; profiles: hardware, hil, sim, teleop"):
        load_profile("nosuch")
    assert main(["nosuch"]) == 2
    error = capsys.readouterr().err
    assert "no profile named 'nosuch'" in error and "hardware, hil, sim, teleop" in error
    assert ".yaml does not exist" not in error


def test_the_loop_gets_a_cpu_of_its_own_where_there_are_two():
    profile = load_profile("sim")
    assert resolve_cpus(profile.hosts(), frozenset({0, 1})) == {
        "sim_control_interface": frozenset({0}), "gait_pattern_interface": frozenset({1}),
        "legs_odometry": frozenset({1}), "robot_frames": frozenset({1}), "clhero_vel_interface": frozenset({1})}
    eight = resolve_cpus(profile.hosts(), frozenset(range(8)))
    assert eight["sim_control_interface"] == {0} and eight["legs_odometry"] == frozenset(range(1, 8))
    # one CPU, or a CPU set without CPU 0: nothing is pinned where pinning would starve a process
    assert set(resolve_cpus(profile.hosts(), frozenset({0})).values()) == {None}
    shifted = resolve_cpus(profile.hosts(), frozenset({2, 3}))
    assert shifted["sim_control_interface"] is None and shifted["legs_odometry"] == {2, 3}
    separate = profile.with_separate_processes()  # as before: the patterns beside the others
    assert resolve_cpus(separate.processes, frozenset({0, 1}))["gait_patterns"] == frozenset({1})


def test_world_puts_the_terrain_on_the_simulation_and_a_bad_one_starts_nothing(capsys):
    overrides = command_line_overrides(["command_interface.pattern_timeout_s=1.0"], "step:height_m=0.1")
    assert overrides == ["command_interface.pattern_timeout_s=1.0", "sim_control_interface.world=step:height_m=0.1"]
    assert command_line_overrides(["a.b=1"], None) == ["a.b=1"]
    profile = load_profile("sim").with_overrides(overrides)
    command = ros_arguments(profile.processes[0], profile)
    assert "world:=step:height_m=0.1" in command
    assert main(["sim", "--world", "slope:steepness=3"]) == 2
    error = capsys.readouterr().err
    assert "--world: world 'slope' has no parameter 'steepness'" in error
    assert main(["hardware", "--world", "slope"]) == 2  # no simulation to put it on
    assert "no process 'sim_control_interface' in profile hardware" in capsys.readouterr().err


def test_the_discovery_server_starts_first_and_every_process_is_pointed_at_it(capsys):
    profile = load_profile("hardware").with_discovery_server(11900)
    assert profile.processes[0].name == "discovery_server"
    assert process_command(profile.processes[0], profile)[1:3] == ["--port", "11900"]
    assert profile.environment["ROS_DISCOVERY_SERVER"] == "127.0.0.1:11900"
    assert [spec.name for spec in profile.processes[1:]] == [spec.name for spec in load_profile("hardware").processes]
    for port in (0, 65536):  # just outside the UDP ports, either side
        with pytest.raises(ProfileError, match="no UDP port"):
            load_profile("sim").with_discovery_server(port)
        assert main(["sim", "--discovery-server", str(port)]) == 2
        assert "no UDP port" in capsys.readouterr().err
    assert load_profile("sim").with_discovery_server(65535).environment["ROS_DISCOVERY_SERVER"].endswith(":65535")


def test_the_bench_joins_a_simulation_with_motion_capture_and_the_robot_with_its_belt_drive(tmp_path):
    sim = load_profile("sim").with_bench(tmp_path)
    names = [process.name for process in sim.processes]
    assert names[-2:] == ["bench_control", "bench_log"] and "belt_drive" not in names
    simulation = next(process for process in sim.processes if process.name == "sim_control_interface")
    assert simulation.parameters["mocap"] is True and simulation.parameters["belt_set_points_expected"] is True
    log = next(process for process in sim.processes if process.name == "bench_log")
    assert log.parameters == {"log_folder": str(tmp_path), "lockstep": True} and not log.required  # a lease ahead
    free = next(process for process in load_profile("sim").without_lockstep().with_bench(tmp_path).processes
                if process.name == "bench_log")
    assert free.parameters == {"log_folder": str(tmp_path)}  # no barrier to take part in
    hardware = load_profile("hardware").with_bench()
    names = [process.name for process in hardware.processes]
    assert names[-3:] == ["belt_drive", "bench_control", "bench_log"]
    assert "mocap" not in str([process.parameters for process in hardware.processes])
    assert "lockstep" not in next(process for process in hardware.processes if process.name == "bench_log").parameters
    with pytest.raises(ProfileError, match="already has bench_control"):
        sim.with_bench()


def test_slam_adds_the_slam_node_once_with_its_parameters():
    profile = load_profile("sim").with_slam()
    slam = next(spec for spec in profile.processes if spec.name == "slam")
    assert (slam.package, slam.executable) == ("clhero_mapping", "slam")
    assert any(part.endswith("slam.yaml") for part in ros_arguments(slam, profile))
    assert [spec.name for spec in load_profile("sim").processes] == [spec.name for spec in profile.processes][:-1]
    with pytest.raises(ProfileError, match="already has a SLAM"):
        profile.with_slam()


@pytest.mark.parametrize("name, free_running, in_step", [("sim", False, True), ("sim", True, False),
                                                         ("hil", False, False), ("hardware", False, False)])
def test_slam_is_a_lockstep_participant_awaited_at_the_start_exactly_where_the_simulation_is_in_step(
        name, free_running, in_step):
    profile = load_profile(name)
    profile = (profile.without_lockstep() if free_running else profile).with_slam()
    slam = next(spec for spec in profile.processes if spec.name == "slam")
    assert slam.parameters.get("lockstep", False) is in_step
    simulation = [spec for spec in profile.processes if spec.name == "sim_control_interface"]
    expected = [spec.parameters.get("scan_listeners_expected", [""]) for spec in simulation]
    assert expected == ([["slam"]] if in_step else [[""]] * len(simulation))
    named, barrier = lockstep_participants(load_profile(name)), lockstep_participants(profile)
    assert named == (["legs_odometry"] if name == "sim" else [])  # it integrates every leg state from the first
    assert barrier == ([*named, "slam"] if in_step else named)  # in step: waited for from the first tick
    kept = load_profile(name).with_overrides(["command_interface.lockstep_participants=[script]"])
    kept = (kept.without_lockstep() if free_running else kept).with_slam()
    assert process_parameter(kept, "command_interface", "lockstep_participants") == (
        ["script", "slam"] if in_step else ["script"])  # beside those named before

@pytest.mark.parametrize("topics, waits", [((), True), (("scan", "legs_odom", "legs_state"), True),
                                           (("legs_state", "legs_odom"), False), (("/scan",), False)])
def test_a_recorder_of_the_scans_is_awaited_beside_the_slam_in_step(tmp_path, topics, waits):
    profile = load_profile("sim").with_slam().with_recording(tmp_path / "run.mcap", topics)
    simulation = next(spec for spec in profile.processes if spec.name == "sim_control_interface")
    assert simulation.parameters["scan_listeners_expected"] == (["slam", "recorder"] if waits else ["slam"])
    plain = load_profile("sim").with_recording(tmp_path / "run.mcap")  # no SLAM: nothing awaited
    assert next(spec for spec in plain.processes
                if spec.name == "sim_control_interface").parameters.get("scan_listeners_expected", [""]) == [""]



def test_slam_toolbox_runs_its_async_node_with_the_suite_s_configuration_or_is_refused_where_it_is_missing():
    profile = load_profile("sim").with_slam("slam_toolbox")
    toolbox = next(spec for spec in profile.processes if spec.name == "slam_toolbox")
    assert (toolbox.package, toolbox.executable) == ("slam_toolbox", "async_slam_toolbox_node")
    files = ros_arguments(toolbox, profile)
    configuration = yaml.safe_load(Path(files[files.index("--params-file") + 1]).read_text())
    values = configuration["slam_toolbox"]["ros__parameters"]
    assert (values["odom_frame"], values["map_frame"], values["base_frame"]) == ("odom", "map", "base_link")
    assert values["max_laser_range"] == 5.5 and values["resolution"] == 0.05
    assert "use_sim_time:=true" in " ".join(files)
    assert not any(spec.name == "slam" for spec in profile.processes)
    simulation = next(spec for spec in profile.processes if spec.name == "sim_control_interface")
    assert simulation.parameters.get("scan_listeners_expected", [""]) == [""]  # not a lockstep participant
    with pytest.raises(ProfileError, match="already has a SLAM"):
        profile.with_slam()
    with pytest.raises(ProfileError, match="one of embedded, slam_toolbox"):
        load_profile("sim").with_slam("gmapping")
    try:
        process_command(toolbox, profile)
    except ProfileError as error:  # no slam_toolbox here (the wheels): a clear refusal naming it
        assert "slam_toolbox" in str(error)
