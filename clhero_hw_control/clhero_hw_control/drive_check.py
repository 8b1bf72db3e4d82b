"""What a drive must report before the robot may move: one check for hw_check and the start-up (no I/O).

`read_drive_report` reads, by SDO only (never a write, never an enable), who a drive is and the
settings the robot depends on; `check_report` compares them with the robot's configuration
(robot_geometry: a 1000-line encoder, velocities in rpm, the motor's 2.6 A continuous and 9 A
peak current) and names each mismatch the way an engineer fixes it:
"node 3: encoder pulses 500, the robot has 1000".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

from clhero_core.robot_geometry import CONTINUOUS_MOTOR_CURRENT_A, ENCODER_COUNTS_PER_MOTOR_TURN, PEAK_MOTOR_CURRENT_A

from . import cia402
from . import epos_objects as obj
from .drive_profiles import DriveProfile, choose_profile


def is_sdo_abort(error: Exception) -> bool:
    """An SDO abort carries its code: the drive answered (something else is wrong)."""
    return isinstance(getattr(error, "code", None), int)


def describe_sdo_failure(error: Exception) -> str:
    """A drive that aborted did answer; one that timed out did not."""
    if is_sdo_abort(error):
        return f"answered with SDO abort 0x{error.code:08X} ({error})"
    return f"did not answer ({error})"


#: Velocity dimension index 0x608C of rpm (CiA 402 units table); notation index 0x608B = 0.
RPM_DIMENSION_INDEX = 0xA4


@dataclass(frozen=True)
class ExpectedSetting:
    """One object whose value the robot depends on."""

    index: int
    subindex: int
    name: str
    expected: int
    unit: str = ""

    def describe(self, value: int) -> str:
        return f"{value}{self.unit}"


#: The robot's configuration of every drive (the drive must already hold these: they are checked, not written).
ROBOT_SETTINGS: tuple[ExpectedSetting, ...] = (
    ExpectedSetting(obj.ENCODER_PULSE_NUMBER, 1, "encoder pulses", ENCODER_COUNTS_PER_MOTOR_TURN // 4),
    ExpectedSetting(obj.VELOCITY_NOTATION_INDEX, 0, "velocity notation index", 0),
    ExpectedSetting(obj.VELOCITY_DIMENSION_INDEX, 0, "velocity dimension index (0xA4 = rpm)", RPM_DIMENSION_INDEX),
    ExpectedSetting(obj.MOTOR_DATA, 1, "continuous current limit", int(round(CONTINUOUS_MOTOR_CURRENT_A * 1e3)),
                    " mA"),
    ExpectedSetting(obj.MOTOR_DATA, 2, "output current limit", int(round(PEAK_MOTOR_CURRENT_A * 1e3)), " mA"),
)


@dataclass
class DriveReport:
    """What one drive said about itself (SDO reads)."""

    node_id: int
    vendor_id: int = 0
    product_code: int = 0
    revision: int = 0
    serial_number: int = 0
    device_name: str = ""
    software_version: Optional[int] = None
    profile: Optional[DriveProfile] = None
    profile_problem: str = ""
    statusword: Optional[int] = None
    error_register: Optional[int] = None
    errors: list[int] = field(default_factory=list)
    settings: dict[str, int] = field(default_factory=dict)
    heartbeat_period_ms: Optional[int] = None
    problem: str = ""  # the drive did not answer (or aborted) where it had to answer
    answered: bool = True  # False: no answer at all to its identity (not there, or not yet)

    @property
    def state(self) -> Optional[cia402.DriveState]:
        return None if self.statusword is None else cia402.decode_state(self.statusword)

    def describe_identity(self) -> str:
        firmware = "" if self.software_version is None else f" firmware 0x{self.software_version:04X}"
        return (f"{self.device_name or 'drive'} vendor 0x{self.vendor_id:08X} product 0x{self.product_code:08X} "
                f"revision 0x{self.revision:08X}{firmware} serial 0x{self.serial_number:08X}")


#: Reads one object of a node: (index, subindex) -> raw bytes; raises on no answer or an abort.
SdoReader = Callable[[int, int], bytes]


def read_error_state(read: Callable[[int, int], int]) -> tuple[int, list[int]]:
    """(error register 0x1001, error history 0x1003 newest first: EMCY codes) through `read`
    ((index, subindex) -> decoded value)."""
    register = read(obj.ERROR_REGISTER, 0)
    count = read(obj.ERROR_HISTORY, 0)
    return register, [read(obj.ERROR_HISTORY, sub) & 0xFFFF for sub in range(1, min(count, 5) + 1)]


def read_drive_report(node_id: int, upload: SdoReader, drive_type: str = "auto",
                      settings: tuple[ExpectedSetting, ...] = ROBOT_SETTINGS) -> DriveReport:
    """Who the drive is and what it holds; `upload` raises (any exception) when it cannot read."""
    report = DriveReport(node_id)
    try:
        report.vendor_id, report.product_code, report.revision, report.serial_number = (
            int.from_bytes(upload(obj.IDENTITY, sub)[:4], "little") for sub in (1, 2, 3, 4))
    except Exception as error:  # noqa: BLE001 - any failure to answer is reported, whatever its type
        report.problem = f"identity (0x1018): {describe_sdo_failure(error)}"
        report.answered = is_sdo_abort(error)
        return report
    try:
        report.device_name = upload(obj.DEVICE_NAME, 0).decode("ascii", "replace").strip("\0 ")
    except Exception as error:  # noqa: BLE001
        report.device_name = f"(0x1008 unreadable: {describe_sdo_failure(error)})"
    report.profile, report.profile_problem = choose_profile(drive_type, report.vendor_id, report.product_code)
    if report.profile is None:
        return report
    dictionary = report.profile.dictionary

    def read(index: int, subindex: int) -> int:
        return dictionary.decode(index, subindex, upload(index, subindex))

    try:
        report.software_version = read(obj.VERSION, 1)
        report.statusword = read(obj.STATUSWORD, 0)
        report.error_register, report.errors = read_error_state(read)
        report.heartbeat_period_ms = read(obj.PRODUCER_HEARTBEAT_TIME, 0)
        for setting in settings:
            report.settings[setting.name] = read(setting.index, setting.subindex)
    except Exception as error:  # noqa: BLE001
        report.problem = f"reading its settings: {describe_sdo_failure(error)}"
    return report


def check_report(report: DriveReport, settings: tuple[ExpectedSetting, ...] = ROBOT_SETTINGS,
                 fault_is_a_mismatch: bool = True) -> list[str]:
    """Every way the drive differs from the robot's configuration, as sentences naming the node."""
    where = f"node {report.node_id}"
    if report.problem:
        return [f"{where}: {report.problem}"]
    if report.profile is None:
        return [f"{where}: {report.profile_problem}"]
    problems = [f"{where}: {setting.name} {setting.describe(report.settings[setting.name])}, the robot has "
                f"{setting.describe(setting.expected)}"
                for setting in settings if setting.name in report.settings
                and report.settings[setting.name] != setting.expected]
    if fault_is_a_mismatch and report.state in (cia402.DriveState.FAULT, cia402.DriveState.FAULT_REACTION_ACTIVE):
        cause = f" (last error 0x{report.errors[0]:04X} {obj.describe_emcy(report.errors[0])})" if report.errors else ""
        problems.append(f"{where}: in fault{cause}; clear it (hw_control_interface ~/reset_faults) once its cause "
                        "is found")
    return problems


def format_version(value: Optional[int]) -> str:
    return "?" if value is None else f"0x{value:04X}"


def describe_heartbeat(period_ms: Optional[int]) -> str:
    if period_ms is None:
        return "?"
    return "off (0x1017 = 0)" if period_ms == 0 else f"{period_ms} ms"
