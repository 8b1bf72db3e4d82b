"""clhero_bringup: start the whole stack from a YAML profile, forward Ctrl-C, report dying children.

One concept: a bring-up profile, from its YAML (validated) through what the command line adds to
it (overrides, a world, the discovery server, the recorder) to its running processes.

    clhero_bringup                 # the `sim` profile: MuJoCo, manager, command interface, patterns
    clhero_bringup hardware        # the `hardware` profile: the EPOS/CAN interface instead of MuJoCo
    clhero_bringup sim --set sim_control_interface.real_time_factor=0 --log-dir log/bringup
    clhero_bringup --profile my_robot.yaml
    clhero_bringup hardware --discovery-server   # with Fast DDS's discovery server (operators over Wi-Fi)
    clhero_bringup hardware --record             # and a recording of the run in recordings/ (MCAP)

A profile (config/bringup_<name>.yaml of this package) lists the processes to start::

    use_sim_time: true                       # default for every process
    processes:
      - name: sim_control_interface          # label (log file name, reports)
        package: clhero_sim_control
        executable: sim_control_interface
        parameter_files: [clhero_sim_control/config/sim_control.yaml]   # <package>/<path in its share>
        parameters: {real_time_factor: 1.0}  # -p name:=value (override the files)
        arguments: []                        # before --ros-args
        required: true                       # its death stops the bring-up (default true)
        cpus: [0]                            # pin it to these CPUs; `rest` = the CPUs no one claims
      - name: command_interface
        ...
        shares_process_with: sim_control_interface   # run in that entry's process (node_host.py)

Every process runs in a session of its own: Ctrl-C (or SIGTERM) reaches the bring-up, which sends
each child one SIGINT, waits for them, then kills what is left. A required child that dies stops
the others and the bring-up exits with status 1, saying which one died, how, and where its log is.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import yaml

from clhero_core.ros.topics import LEGS_ODOM, SCAN

from .discovery_server import DEFAULT_PORT as DEFAULT_DISCOVERY_PORT, client_address, port_problem
from .node_host import Member, not_shareable
from .processes import NodeProcess, executable_path

#: How long the bring-up waits for the children to end after SIGINT before killing them [s].
SHUTDOWN_TIMEOUT_S = 8.0
#: How long a child gets to write its stacks to its log after SIGUSR1 [s].
STACK_DUMP_WAIT_S = 0.5
#: How often it checks that its children are alive [s].
POLL_PERIOD_S = 0.2
#: A required child stopped (not scheduled) this long stops the robot [s]: long enough for a
#: debugger's breakpoint to be a choice, short against every watchdog of the robot's own.
STOPPED_TIMEOUT_S = 2.0
#: A required child alive and scheduled whose executor has not run for this long (a callback that
#: does not return, a deadlock: clhero_core.executor_heartbeat) stops the robot [s]. Its silence
#: has halted the legs long before (the freshness timeouts); this names it, and is long against
#: the second or so a loaded machine can delay a timer, so that load is not called a hang.
UNANSWERING_TIMEOUT_S = 5.0
PROFILE_KEYS = {"description", "use_sim_time", "environment", "processes"}
PROCESS_KEYS = {"name", "package", "executable", "parameter_files", "parameters", "arguments", "required",
                "use_sim_time", "cpus", "shares_process_with"}
#: `cpus: rest` = every CPU this machine lets us use that no other process of the profile claims.
REST_OF_THE_CPUS = "rest"
#: Where --record puts recordings when no folder is given (relative to the working folder).
DEFAULT_RECORDING_FOLDER = "recordings"
#: The simulation's process in the profiles that have one (the target of --world).
SIMULATION_PROCESS = "sim_control_interface"
#: The command interface's process (its lockstep barrier names the participants waited for).
COMMAND_INTERFACE_PROCESS = "command_interface"
#: The executable that runs several gait patterns in one process (clhero_gait_controller.pattern_host).
PATTERN_PROCESS_EXECUTABLE = "gait_patterns"


#: What `--slam` may run: the suite's SLAM (clhero_mapping) or slam_toolbox where it is installed.
SLAM_ENGINES = ("embedded", "slam_toolbox")


def scan_listeners(process: "ProcessSpec") -> list[str]:
    """The nodes a simulation entry awaits at its start as listeners of its scans (its
    scan_listeners_expected, empty names left out)."""
    return [name for name in (process.parameters.get("scan_listeners_expected") or []) if name]


def lockstep_participants(profile: "Profile") -> list[str]:
    """The participants a profile's command interface waits for from the first tick (its
    lockstep_participants, empty names left out)."""
    return [name for name in process_parameter(profile, COMMAND_INTERFACE_PROCESS, "lockstep_participants", [])
            if name]


class ProfileError(ValueError):
    """A profile that cannot be used (message says where)."""


@dataclass(frozen=True)
class ProcessSpec:
    name: str
    package: str
    executable: str
    parameter_files: tuple[str, ...] = ()
    parameters: Mapping[str, Any] = field(default_factory=dict)
    arguments: tuple[str, ...] = ()
    required: bool = True
    use_sim_time: Optional[bool] = None
    cpus: Optional[tuple[int, ...] | str] = None  # CPU ids, REST_OF_THE_CPUS, or None (no pinning)
    shares_process_with: Optional[str] = None  # the entry whose process (a node_host) it runs in


def _sharing_problem(entry: Mapping[str, Any], host: Any, earlier: Sequence[ProcessSpec]) -> str:
    """Why an entry cannot share the process of `host` ('' when it can): the host must be an
    earlier entry with a process of its own, both executables shareable (node_host.py), and the
    CPUs are the host's."""
    hosts = {process.name: process for process in earlier if process.shares_process_with is None}
    if not isinstance(host, str) or host not in hosts:
        return (f"shares_process_with {host!r} must name an earlier entry with a process of its own "
                f"(earlier: {', '.join(hosts) or 'none'})")
    if entry.get("cpus") is not None:
        return f"cpus: an entry sharing {host}'s process runs on its CPUs"
    return not_shareable(entry["package"], entry["executable"]) or not_shareable(hosts[host].package,
                                                                                 hosts[host].executable)


def resolve_cpus(processes: Sequence[ProcessSpec], available: frozenset[int]) -> dict[str, Optional[frozenset[int]]]:
    """The CPU set of each process: its own ids (those this machine has), or for `rest` the CPUs
    no one claimed. Pinning is dropped where it would leave a process without a CPU (one CPU)."""
    claimed = frozenset(cpu for spec in processes if isinstance(spec.cpus, tuple) for cpu in spec.cpus) & available
    rest = available - claimed
    resolved: dict[str, Optional[frozenset[int]]] = {}
    for spec in processes:
        if spec.cpus is None or not rest:
            resolved[spec.name] = None
        elif spec.cpus == REST_OF_THE_CPUS:
            resolved[spec.name] = rest
        else:
            resolved[spec.name] = (frozenset(spec.cpus) & available) or None
    return resolved


@dataclass(frozen=True)
class Profile:
    name: str
    processes: tuple[ProcessSpec, ...]
    use_sim_time: bool = False
    environment: Mapping[str, str] = field(default_factory=dict)
    description: str = ""

    @classmethod
    def from_mapping(cls, name: str, data: Any) -> "Profile":
        """Validate a loaded YAML document; raises ProfileError naming the bad entry."""
        if not isinstance(data, dict):
            raise ProfileError(f"profile {name}: the document must be a mapping")
        unknown = set(data) - PROFILE_KEYS
        if unknown:
            raise ProfileError(f"profile {name}: unknown keys {sorted(unknown)} (known: {sorted(PROFILE_KEYS)})")
        entries = data.get("processes")
        if not isinstance(entries, list) or not entries:
            raise ProfileError(f"profile {name}: 'processes' must be a non-empty list")
        processes, names = [], set()
        for index, entry in enumerate(entries):
            where = f"profile {name}, processes[{index}]"
            if not isinstance(entry, dict):
                raise ProfileError(f"{where}: must be a mapping")
            unknown = set(entry) - PROCESS_KEYS
            if unknown:
                raise ProfileError(f"{where}: unknown keys {sorted(unknown)} (known: {sorted(PROCESS_KEYS)})")
            missing = [key for key in ("name", "package", "executable") if not isinstance(entry.get(key), str)]
            if missing:
                raise ProfileError(f"{where}: {', '.join(missing)} must be given as text")
            if entry["name"] in names:
                raise ProfileError(f"{where}: name {entry['name']!r} used twice")
            names.add(entry["name"])
            parameters = entry.get("parameters") or {}
            if not isinstance(parameters, dict):
                raise ProfileError(f"{where}: parameters must be a mapping")
            cpus = entry.get("cpus")
            if cpus is not None and cpus != REST_OF_THE_CPUS and not (
                    isinstance(cpus, list) and cpus and all(isinstance(c, int) and not isinstance(c, bool) and c >= 0
                                                           for c in cpus)):
                raise ProfileError(f"{where}: cpus must be a list of CPU ids (>= 0) or '{REST_OF_THE_CPUS}'")
            host = entry.get("shares_process_with")
            if host is not None:
                problem = _sharing_problem(entry, host, processes)
                if problem:
                    raise ProfileError(f"{where}: {problem}")
            processes.append(ProcessSpec(
                entry["name"], entry["package"], entry["executable"],
                tuple(str(path) for path in entry.get("parameter_files") or ()), dict(parameters),
                tuple(str(argument) for argument in entry.get("arguments") or ()), bool(entry.get("required", True)),
                entry.get("use_sim_time"), tuple(cpus) if isinstance(cpus, list) else cpus, host))
        environment = {str(key): str(value) for key, value in (data.get("environment") or {}).items()}
        return cls(name, tuple(processes), bool(data.get("use_sim_time", False)), environment,
                   str(data.get("description", "")))

    def hosts(self) -> tuple[ProcessSpec, ...]:
        """The entries that have a process of their own (each with those that share it)."""
        return tuple(process for process in self.processes if process.shares_process_with is None)

    def members(self, host: ProcessSpec) -> tuple[ProcessSpec, ...]:
        """The entries running in host's process, host first, in profile order."""
        return (host, *(process for process in self.processes if process.shares_process_with == host.name))

    def host_of(self, name: str) -> str:
        """The name of the entry whose process runs entry `name` (its own name when it has one)."""
        spec = next((process for process in self.processes if process.name == name), None)
        return name if spec is None or spec.shares_process_with is None else spec.shares_process_with

    def with_separate_processes(self) -> "Profile":
        """Every entry in a process of its own (a test that stops or kills one node's process); an
        entry that shared a pinned process runs on the CPUs no one claims (`rest`)."""
        pinned = {process.name for process in self.hosts() if process.cpus is not None}
        return replace(self, processes=tuple(
            replace(process, shares_process_with=None,
                    cpus=REST_OF_THE_CPUS if process.shares_process_with in pinned else process.cpus)
            for process in self.processes))

    def with_discovery_server(self, port: int) -> "Profile":
        """The profile with Fast DDS's discovery server (discovery_server.py) started first and
        every process pointed at it on 127.0.0.1; operators use ROS_DISCOVERY_SERVER=<robot>:<port>."""
        if port_problem(port):
            raise ProfileError(f"--discovery-server {port_problem(port)}")
        server = ProcessSpec("discovery_server", "clhero_bringup", "discovery_server", arguments=("--port", str(port)),
                             use_sim_time=False)
        environment = {**self.environment, "ROS_DISCOVERY_SERVER": client_address(port)}
        return Profile(self.name, (server, *self.processes), self.use_sim_time, environment, self.description)

    def with_recording(self, path: Path, topics: Sequence[str] = ()) -> "Profile":
        """The profile with the recorder (recorder.py) writing `path`, started before the stack
        (after a discovery server) so that it hears the stack from its start; its death does not
        stop the robot. topics: the recorder's default set when empty."""
        parameters: dict[str, Any] = {"output": str(path), "profile": self.name}
        if topics:
            parameters["topics"] = list(topics)
        recorder = ProcessSpec("recorder", "clhero_bringup", "record", ("clhero_bringup/config/recorder.yaml",),
                               parameters, required=False, use_sim_time=False)
        # A simulation in step that waits at its start for the scans' listeners (--slam) waits for
        # a recorder of the scans too: the recording then holds every scan the SLAM mapped, and
        # slam_replay maps it again to the same map.
        chosen = {topic.lstrip("/") for topic in topics}
        records_scans = not topics or {SCAN, LEGS_ODOM} <= chosen
        processes = []
        for process in self.processes:
            listeners = scan_listeners(process)
            if process.name == SIMULATION_PROCESS and listeners and records_scans:
                process = replace(process, parameters={**process.parameters,
                                                       "scan_listeners_expected": [*listeners, "recorder"]})
            processes.append(process)
        servers = tuple(process for process in processes if process.name == "discovery_server")
        rest = tuple(process for process in processes if process.name != "discovery_server")
        return Profile(self.name, (*servers, recorder, *rest), self.use_sim_time, self.environment, self.description)

    def with_bench(self, log_folder: Optional[Path] = None) -> "Profile":
        """The profile with the test bench (docs/test-bench.md): bench_control and bench_log, and
        where the profile simulates, motion capture from the simulation (its treadmill world turns
        the belt); on the robot, belt_drive for the belt's Firmata board (motion capture comes from
        the lab's vrpn_mocap driver). log_folder: where the bench's log goes (the recording's)."""
        names = {process.name for process in self.processes}
        taken = names & {"bench_control", "bench_log", "belt_drive"}
        if taken:
            raise ProfileError(f"--bench: the profile already has {', '.join(sorted(taken))}")
        files = ("clhero_test_bench/config/test_bench.yaml",)
        bench_in_the_simulation = {"mocap": True, "belt_set_points_expected": True, "bench_log_expected": True}
        processes = tuple(replace(process, parameters={**process.parameters, **bench_in_the_simulation})
                          if process.name == SIMULATION_PROCESS else process for process in self.processes)
        log = {"log_folder": str(log_folder)} if log_folder is not None else {}
        simulation = next((process for process in self.processes if process.name == SIMULATION_PROCESS), None)
        if simulation is not None and simulation.parameters.get("lockstep", False):
            log["lockstep"] = True  # a participant a lease ahead: no capture frame lost at any speed
        added = [ProcessSpec("bench_control", "clhero_test_bench", "bench_control", files, cpus=REST_OF_THE_CPUS),
                 ProcessSpec("bench_log", "clhero_test_bench", "bench_log", files, log, required=False,
                             cpus=REST_OF_THE_CPUS)]
        if SIMULATION_PROCESS not in names:
            added.insert(0, ProcessSpec("belt_drive", "clhero_test_bench", "belt_drive", files))
        return replace(self, processes=(*processes, *added))

    def with_slam(self, engine: str = "embedded") -> "Profile":
        """The profile with the SLAM (docs/mapping.md): the map of the laser's scans on the leg
        odometry, map -> odom on /tf. engine: "embedded" (clhero_mapping's slam) or
        "slam_toolbox" (its async node with clhero_mapping/config/slam_toolbox.yaml, where it is
        installed; not a lockstep participant)."""
        if any(process.name in ("slam", "slam_toolbox") for process in self.processes):
            raise ProfileError("--slam: the profile already has a SLAM")
        if engine not in SLAM_ENGINES:
            raise ProfileError(f"--slam {engine!r}: one of {', '.join(SLAM_ENGINES)}")
        if engine == "slam_toolbox":
            toolbox = ProcessSpec("slam_toolbox", "slam_toolbox", "async_slam_toolbox_node",
                                  ("clhero_mapping/config/slam_toolbox.yaml",), cpus=REST_OF_THE_CPUS)
            return replace(self, processes=(*self.processes, toolbox))
        simulation = next((process for process in self.processes if process.name == SIMULATION_PROCESS), None)
        in_step = simulation is not None and bool(simulation.parameters.get("lockstep", False))
        # In lockstep the SLAM is a participant a lease ahead, waited for from the first tick, and
        # the physics waits at its start for it to listen: every scan mapped, the same map on every
        # run (docs/mapping.md).
        listeners = scan_listeners(simulation) if simulation is not None else []
        added = {SIMULATION_PROCESS: {"scan_listeners_expected": [*listeners, "slam"]},
                 COMMAND_INTERFACE_PROCESS: {"lockstep_participants": [*lockstep_participants(self), "slam"]}}
        processes = tuple(replace(process, parameters={**process.parameters, **added[process.name]})
                          if in_step and process.name in added else process for process in self.processes)
        slam = ProcessSpec("slam", "clhero_mapping", "slam", ("clhero_mapping/config/slam.yaml",),
                           {"lockstep": True} if in_step else {}, cpus=REST_OF_THE_CPUS)
        return replace(self, processes=(*processes, slam))

    def with_gait_params(self, path: Path) -> "Profile":
        """The profile whose pattern processes are given a gait file (gait_search's best.yaml,
        clhero_core.gait_params): the pattern it names starts from its args (gait_params_file)."""
        from clhero_core.gait_params import load_gait_params

        params = load_gait_params(path)  # a bad file is refused here, before anything starts
        hosts = [process.name for process in self.processes if process.package == "clhero_gait_controller"
                 and process.executable in (PATTERN_PROCESS_EXECUTABLE, params.pattern)]
        if not hosts:
            raise ProfileError(f"--gait-params: profile {self.name} runs no {params.pattern} pattern")
        return self.with_overrides([f"{name}.gait_params_file={Path(path).resolve()}" for name in hosts])

    def without_lockstep(self) -> "Profile":
        """The same stack free running (docs/simulation.md "Lockstep"): every process' lockstep off."""
        return replace(self, processes=tuple(
            replace(process, parameters={**process.parameters, "lockstep": False})
            if "lockstep" in process.parameters else process for process in self.processes))

    def without_pinning(self) -> "Profile":
        """The profile with no process pinned to CPUs (for several stacks side by side, whose
        pinned simulations would otherwise share one CPU)."""
        return Profile(self.name, tuple(replace(process, cpus=None) for process in self.processes),
                       self.use_sim_time, self.environment, self.description)

    def with_overrides(self, overrides: Sequence[str]) -> "Profile":
        """Apply `process.parameter=value` overrides (values in YAML syntax)."""
        by_name = {process.name: process for process in self.processes}
        for override in overrides:
            target, separator, value_text = override.partition("=")
            process_name, dot, parameter = target.partition(".")
            if not separator or not dot or not parameter:
                raise ProfileError(f"override {override!r} is not process.parameter=value")
            if process_name not in by_name:
                raise ProfileError(f"override {override!r}: no process {process_name!r} in profile {self.name} "
                                   f"(processes: {', '.join(by_name)})")
            process = by_name[process_name]
            by_name[process_name] = ProcessSpec(**{**process.__dict__, "parameters": {
                **process.parameters, parameter: yaml.safe_load(value_text)}})
        return Profile(self.name, tuple(by_name[p.name] for p in self.processes), self.use_sim_time,
                       self.environment, self.description)


def _parameter_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def share_file(reference: str) -> Path:
    """`<package>/<path>` -> the file in that package's share folder."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    package, _, relative = reference.partition("/")
    try:
        path = Path(get_package_share_directory(package)) / relative
    except PackageNotFoundError:
        raise ProfileError(f"parameter file {reference}: package {package} is not installed") from None
    if not path.is_file():
        raise ProfileError(f"parameter file {reference}: {path} does not exist")
    return path


def process_parameter(profile: Profile, process_name: str, parameter: str, default: Any = None,
                      node_name: Optional[str] = None) -> Any:
    """A parameter's value as a profile's process gets it: its `parameters`, else its parameter
    files (the node's section, node_name defaulting to the process name, then `/**`), else default."""
    spec = next((entry for entry in profile.processes if entry.name == process_name), None)
    if spec is None:
        return default
    if parameter in spec.parameters:
        return spec.parameters[parameter]
    value = default
    for reference in spec.parameter_files:
        content = yaml.safe_load(share_file(reference).read_text()) or {}
        for section in ("/**", node_name or process_name):
            parameters = (content.get(section) or {}).get("ros__parameters") or {}
            if parameter in parameters:
                value = parameters[parameter]
    return value


def ros_arguments(spec: ProcessSpec, profile: Profile) -> list[str]:
    """What follows --ros-args for one profile entry: its parameter files, then its values."""
    arguments = []
    for reference in spec.parameter_files:
        arguments += ["--params-file", str(share_file(reference))]
    use_sim_time = profile.use_sim_time if spec.use_sim_time is None else spec.use_sim_time
    parameters = {"use_sim_time": use_sim_time, **spec.parameters}
    for name, value in parameters.items():
        arguments += ["-p", f"{name}:={_parameter_text(value)}"]
    return arguments


def process_command(spec: ProcessSpec, profile: Profile) -> list[str]:
    """The command line of the process of one profile entry: what `ros2 run` would use, or for
    an entry others share their process with, a node_host running them all (node_host.py)."""
    members = profile.members(spec)
    if len(members) > 1:
        try:
            host = executable_path("clhero_bringup", "node_host")
        except (FileNotFoundError, LookupError) as error:
            raise ProfileError(f"{spec.name}: {error}") from None
        command = [str(host)]
        for member in members:
            problem = not_shareable(member.package, member.executable)
            if problem:
                raise ProfileError(f"{member.name}: {problem}")
            command += ["--member", Member(member.package, member.executable, member.arguments,
                                           tuple(ros_arguments(member, profile))).to_argument()]
        return command
    try:
        command = [str(executable_path(spec.package, spec.executable)), *spec.arguments]
    except (FileNotFoundError, LookupError) as error:
        raise ProfileError(f"{spec.name}: {error}") from None
    return command + ["--ros-args", *ros_arguments(spec, profile)]


def profile_names() -> list[str]:
    """The profiles this package ships (config/bringup_<name>.yaml in its share folder)."""
    config = share_file("clhero_bringup/package.xml").parent / "config"
    return sorted(path.stem.removeprefix("bringup_") for path in config.glob("bringup_*.yaml"))


def load_profile(name_or_path: str) -> Profile:
    """A profile by name (this package's config/bringup_<name>.yaml) or by file path."""
    path = Path(name_or_path)
    if not path.suffix:
        names = profile_names()
        if name_or_path not in names:
            raise ProfileError(f"there is no profile named {name_or_path!r}; profiles: {', '.join(names) or 'none'}"
                               " (or give the path of a YAML file)")
        path = share_file(f"clhero_bringup/config/bringup_{name_or_path}.yaml")
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ProfileError(f"cannot read profile {path}: {error}") from None
    return Profile.from_mapping(path.stem.removeprefix("bringup_"), data)


class Bringup:
    """The running stack of one profile: a process per host entry (Profile.hosts)."""

    def __init__(self, profile: Profile, log_dir: Optional[Path] = None) -> None:
        self.profile = profile
        self.log_dir = log_dir
        #: The running processes by the name of the entry that hosts each (Profile.host_of).
        self.processes: dict[str, NodeProcess] = {}
        self.started_monotonic = 0.0
        # Commands are resolved before anything starts: a missing package or file starts nothing.
        self._commands = {spec.name: process_command(spec, profile) for spec in profile.hosts()}
        self.cpus = resolve_cpus(profile.hosts(), frozenset(os.sched_getaffinity(0)))

    def start(self) -> None:
        self.started_monotonic = time.monotonic()
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.profile.hosts():
            log_path = self.log_dir / f"{spec.name}.log" if self.log_dir is not None else None
            self.processes[spec.name] = NodeProcess(spec.name, self._commands[spec.name], log_path,
                                                    inherit_output=log_path is None,
                                                    environment=self.profile.environment, new_session=True,
                                                    cpus=self.cpus[spec.name], heartbeat=True)

    def process_of(self, name: str) -> Optional[NodeProcess]:
        """The process that runs entry `name` (its own, or the one it shares); None if not started."""
        return self.processes.get(self.profile.host_of(name))

    def label(self, host_name: str) -> str:
        """A process' name for reports: its host entry and the entries sharing it."""
        spec = next(process for process in self.profile.hosts() if process.name == host_name)
        return " + ".join(member.name for member in self.profile.members(spec))

    def dead(self) -> list[tuple[ProcessSpec, int]]:
        """Children that have exited, with their exit status: the host entry of a shared process,
        required when any entry in it is."""
        return [(replace(spec, required=any(member.required for member in self.profile.members(spec))),
                 self.processes[spec.name].returncode) for spec in self.profile.hosts()
                if spec.name in self.processes and not self.processes[spec.name].alive()]

    def stop(self, timeout: float = SHUTDOWN_TIMEOUT_S) -> None:
        """One SIGINT to every child, in reverse start order; kill whatever outlives the timeout."""
        for process in reversed(list(self.processes.values())):
            process.interrupt()
        deadline = time.monotonic() + timeout
        for process in reversed(list(self.processes.values())):
            process.stop(timeout=max(0.1, deadline - time.monotonic()))

    def dump_stacks(self, name: str, lines: int = 60) -> str:
        """Have a child write every thread's stack to its log (SIGUSR1, clhero_core.ros.spinning.init_for_executable)
        and return the log's last lines: what a stalled node was doing."""
        process = self.process_of(name)
        if process is None or not process.alive():
            return f"{name} is not running"
        os.kill(process.pid, signal.SIGUSR1)
        time.sleep(STACK_DUMP_WAIT_S)
        if process.log_path is None or not process.log_path.exists():
            return f"{name}'s stacks went to its terminal"
        tail = process.log_path.read_text(errors="replace").splitlines()[-lines:]
        return f"{name}'s log ({process.log_path}) ends:\n" + "\n".join(tail)

    def describe_death(self, spec: ProcessSpec, returncode: int) -> str:
        how = f"signal {signal.Signals(-returncode).name}" if returncode < 0 else f"exit status {returncode}"
        log = self.processes[spec.name].log_path
        members = self.profile.members(spec)
        what = (f"{spec.name} ({spec.package} {spec.executable})" if len(members) == 1 else
                f"the process of {self.label(spec.name)} (node_host)")
        return f"{what} ended with {how}" + self._last_words(log) + (f"; log: {log}" if log else "")

    def stopped(self) -> list[ProcessSpec]:
        """Children that are stopped (NodeProcess.stopped): they answer nothing."""
        return [replace(spec, required=any(member.required for member in self.profile.members(spec)))
                for spec in self.profile.hosts()
                if spec.name in self.processes and self.processes[spec.name].alive()
                and self.processes[spec.name].stopped()]

    def unanswering(self, now: Optional[float] = None) -> list[tuple[ProcessSpec, float]]:
        """Children alive and not stopped whose executor has not beaten for UNANSWERING_TIMEOUT_S,
        with how long (a child that never beat yet is still starting: not listed)."""
        found = []
        for spec in self.profile.hosts():
            process = self.processes.get(spec.name)
            if process is None or not process.alive() or process.stopped():
                continue
            silent = process.silent_for(now)
            if silent is not None and silent > UNANSWERING_TIMEOUT_S:
                found.append((replace(spec, required=any(member.required for member in self.profile.members(spec))),
                              silent))
        return found

    @staticmethod
    def _last_words(log: Optional[Path]) -> str:
        """Why a child ended, as its log says (a dead worker thread's line: process_failure)."""
        if log is None or not log.exists():
            return ""
        lines = [line for line in log.read_text(errors="replace").splitlines() if " died: " in line]
        return f" ({lines[-1].strip()[-300:]})" if lines else ""


def launch_description(profile_name: str):
    """A ros2 launch description with the same processes as a profile (for full ROS installs).

    The launch files (launch/sim.launch.py, launch/hardware.launch.py) call this, so they start
    exactly what `clhero_bringup <profile>` starts. Needs the launch packages (apt installs).
    """
    from launch import LaunchDescription
    from launch_ros.actions import Node

    profile = load_profile(profile_name)
    nodes = []
    for spec in profile.hosts():
        if len(profile.members(spec)) > 1:  # node_host: each entry's parameters are in its --member
            command = process_command(spec, profile)
            nodes.append(Node(package="clhero_bringup", executable="node_host", arguments=command[1:],
                              output="screen", additional_env=dict(profile.environment)))
            continue
        use_sim_time = profile.use_sim_time if spec.use_sim_time is None else spec.use_sim_time
        parameters = [str(share_file(reference)) for reference in spec.parameter_files]
        parameters.append({"use_sim_time": use_sim_time, **spec.parameters})
        nodes.append(Node(package=spec.package, executable=spec.executable, arguments=list(spec.arguments),
                          parameters=parameters, output="screen", name=None if spec.arguments else spec.name,
                          additional_env=dict(profile.environment)))
    return LaunchDescription(nodes)


def recording_path(folder: Path, profile_name: str) -> Path:
    """A new recording's file in a folder (made): <profile>_<date>_<time>.mcap, never an existing one."""
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{profile_name}_{time.strftime('%Y%m%d_%H%M%S')}"
    path, number = folder / f"{stem}.mcap", 1
    while path.exists():
        number += 1
        path = folder / f"{stem}_{number}.mcap"
    return path.resolve()


def world_problem(spec: str) -> str:
    """What is wrong with a terrain spec ('' when nothing, or when the simulation package, which
    checks it again at start, is not installed)."""
    try:
        from clhero_sim_control.terrain import parse_world
    except ImportError:
        return ""
    try:
        parse_world(spec)
    except ValueError as error:
        return str(error)
    return ""


def command_line_overrides(overrides: Sequence[str], world: Optional[str]) -> list[str]:
    """The --set overrides, with --world as the simulation's world parameter (checked first)."""
    if world is None:
        return list(overrides)
    problem = world_problem(world)
    if problem:
        raise ProfileError(f"--world: {problem}")
    return [*overrides, f"{SIMULATION_PROCESS}.world={world}"]


class ChildWatch:
    """What the bring-up says of its children, poll after poll: a child that ended (with why, from
    its log), one stopped for STOPPED_TIMEOUT_S, one whose executor has not run for
    UNANSWERING_TIMEOUT_S (with its threads' stacks); each said once. A required one among them
    stops the robot (the whole profile)."""

    def __init__(self, bringup: Bringup) -> None:
        self.bringup = bringup
        self._reported: set[str] = set()
        self._stopped_since: dict[str, float] = {}

    def poll(self, now: Optional[float] = None) -> tuple[list[str], bool]:
        """(the new reports, whether to stop the robot)."""
        now = time.monotonic() if now is None else now
        bringup, reports, stop_the_robot = self.bringup, [], False
        for spec, returncode in bringup.dead():
            if spec.name not in self._reported:
                self._reported.add(spec.name)
                reports.append(bringup.describe_death(spec, returncode))
                stop_the_robot |= spec.required
        stopped = {spec.name: spec for spec in bringup.stopped()}
        self._stopped_since = {name: self._stopped_since.get(name, now) for name in stopped}
        for name, since in self._stopped_since.items():
            if now - since > STOPPED_TIMEOUT_S and name not in self._reported and stopped[name].required:
                self._reported.add(name)
                reports.append(f"{bringup.label(name)} is stopped (SIGSTOP or a debugger) and has answered nothing "
                               f"for {now - since:.1f} s: stopping the robot")
                stop_the_robot = True
        for spec, silent in bringup.unanswering(now):
            if spec.name not in self._reported and spec.required:
                self._reported.add(spec.name)
                reports.append(f"{bringup.label(spec.name)} is running but its executor has run nothing for "
                               f"{silent:.1f} s (a callback that does not return, or a deadlock): stopping the robot; "
                               f"{bringup.dump_stacks(spec.name)}")
                stop_the_robot = True
        return reports, stop_the_robot


def main(args: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="clhero_bringup", description=__doc__.split("\n")[0])
    parser.add_argument("profile", nargs="?", default="sim", help="profile name (sim, hardware) or YAML file")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="PROCESS.PARAM=VALUE",
                        help="override a parameter of one process (repeatable)")
    parser.add_argument("--log-dir", type=Path, help="write each process' output to <dir>/<name>.log")
    parser.add_argument("--discovery-server", nargs="?", type=int, const=DEFAULT_DISCOVERY_PORT, metavar="PORT",
                        help="start Fast DDS's discovery server on this robot (UDP PORT, default "
                             f"{DEFAULT_DISCOVERY_PORT}) and use it; operators set ROS_DISCOVERY_SERVER=<robot>:PORT")
    parser.add_argument("--record", nargs="?", type=Path, const=Path(DEFAULT_RECORDING_FOLDER), metavar="DIR",
                        help="record the run (MCAP, the recorder's default topics) into DIR/<profile>_<date>_<time>.mcap "
                             f"(default DIR: {DEFAULT_RECORDING_FOLDER})")
    parser.add_argument("--topics", metavar="A,B,...", help="with --record: these topics instead of the default set")
    parser.add_argument("--world", metavar="SPEC",
                        help="the simulation's terrain (sim_control_interface.world): flat, slope, step, stairs, "
                             "uneven, obstacles, treadmill, indoor or corridor, with parameters as kind:name=value,...")
    parser.add_argument("--free-running", action="store_true",
                        help="a simulation on its own pace instead of in lockstep with its controllers (a person "
                             "driving at 1x; docs/simulation.md \"Lockstep\")")
    parser.add_argument("--bench", action="store_true",
                        help="the test bench beside the robot: bench_control and bench_log, motion capture from "
                             "the simulation or the lab's vrpn_mocap, belt_drive on the robot "
                             "(docs/test-bench.md); with --world treadmill in simulation")
    parser.add_argument("--slam", nargs="?", const="embedded", choices=SLAM_ENGINES,
                        help="map with the laser on the leg odometry (the map on `map`, map -> odom on /tf; "
                             "docs/mapping.md); in simulation with --world indoor or corridor; `--slam slam_toolbox` "
                             "runs slam_toolbox where it is installed instead of the embedded SLAM")
    parser.add_argument("--gait-params", type=Path, metavar="FILE",
                        help="a gait file (gait_search's best.yaml, docs/gait-search.md): its pattern's defaults "
                             "(a start without args walks it; the pad and cmd_vel still set their own sweep and "
                             "ground velocity)")
    parser.add_argument("--separate-processes", action="store_true",
                        help="every entry of the profile in a process of its own, none sharing one "
                             "(docs/simulation.md \"One process for the loop\")")
    options = parser.parse_args(sys.argv[1:] if args is None else args)
    try:
        overrides = command_line_overrides(options.overrides, options.world)
        profile = load_profile(options.profile)
        if options.free_running:
            profile = profile.without_lockstep()
        if options.separate_processes:
            profile = profile.with_separate_processes()
        if options.bench:
            profile = profile.with_bench(options.record)
        if options.slam:
            profile = profile.with_slam(options.slam)
        profile = profile.with_overrides(overrides)
        if options.gait_params is not None:
            profile = profile.with_gait_params(options.gait_params)
        if options.discovery_server is not None:
            profile = profile.with_discovery_server(options.discovery_server)
        if options.topics and options.record is None:
            raise ProfileError("--topics chooses what --record records: give --record too")
        if options.record is not None:
            recording = recording_path(options.record, profile.name)
            profile = profile.with_recording(recording, [name.strip() for name in (options.topics or "").split(",")
                                                         if name.strip()])
        bringup = Bringup(profile, options.log_dir)
    except (ProfileError, OSError, ValueError) as error:  # ValueError: a gait file that is not one
        print(f"clhero_bringup: {error}", file=sys.stderr)
        return 2
    stop_requested = threading.Event()
    for signal_number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signal_number, lambda *_: stop_requested.set())
    bringup.start()
    names = ", ".join(bringup.label(name) for name in bringup.processes)
    print(f"clhero_bringup: profile {bringup.profile.name} started: {names} (Ctrl-C stops)", flush=True)
    if options.record is not None:
        print(f"clhero_bringup: recording to {recording}", flush=True)
    watch = ChildWatch(bringup)
    status = 0
    while not stop_requested.wait(POLL_PERIOD_S):
        reports, stop_the_robot = watch.poll()
        for report in reports:
            print(f"clhero_bringup: {report}", file=sys.stderr, flush=True)
        if stop_the_robot:
            status = 1
            stop_requested.set()
    print("clhero_bringup: stopping", flush=True)
    bringup.stop()
    return status


def console_main() -> None:
    sys.exit(main())


if __name__ == "__main__":
    console_main()
