"""The drive types the master knows, as data: identity, dictionary, and how each one stops (no I/O).

The CLHeRo's legs are driven by Maxon **MCD EPOS 60 W** (first-generation EPOS, thesis §7
"Specification of the actuators of the legs"); the suite also knows the **EPOS2**. The master
reads each drive's identity (0x1018) and picks the profile whose vendor and product code match,
or refuses a drive it does not know. A profile names the drive's object table (`data/`, see
drive_dictionary) and the means it has to stop:

* **quick stop** (CiA 402 controlword "quick stop", ramp 0x6085): the EPOS2 takes the quick stop
  option code 0x605A = 6 (stop on the ramp, then hold, powered); the MCD EPOS has no 0x605A and
  reacts in its fixed way, modelled as CiA 402 option 2: stop on the ramp, then switch on
  disabled: the motor is unpowered and a standing robot sits down on its chassis.
* **hold**: profile velocity mode, target velocity 0, powered (both drives): the legs keep the
  robot standing.

`emergency_stop_by_quick_stop` says which of the two the command interface's emergency stop
uses on that drive: the quick stop where it holds (EPOS2), the hold on the quick-stop ramp where
the quick stop would drop the robot (MCD EPOS). docs/design-notes.md §8 has the table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from .drive_dictionary import DriveDictionary, load_dictionary

MAXON_VENDOR_ID = 0x000000FB
#: The high 16 bits of 0x1018:2 name the hardware; the low ones a variant.
PRODUCT_FAMILY_MASK = 0xFFFF0000


@dataclass(frozen=True)
class DriveProfile:
    """One drive type: who it is (0x1018, 0x1008, 0x2003), its table, and how it stops."""

    key: str  # parameter value: drive_type
    product_name: str  # 0x1008
    vendor_id: int
    product_code: int  # 0x1018:2
    revision: int  # 0x1018:3
    software_version: int  # 0x2003:1
    hardware_version: int  # 0x2003:2
    supported_drive_modes: int  # 0x6502
    table: str  # file in data/
    #: What the master writes to 0x605A (None: the drive has no such object).
    quick_stop_option_code: Optional[int]
    #: The CiA 402 quick stop ends holding, powered (else: unpowered, in switch on disabled).
    quick_stop_holds: bool
    device_type: int = 0x00020192  # 0x1000: a CiA 402 servo drive

    @property
    def dictionary(self) -> DriveDictionary:
        return load_dictionary(self.table)

    @property
    def emergency_stop_by_quick_stop(self) -> bool:
        """The emergency stop is the drive's quick stop where that holds; else a hold on its ramp."""
        return self.quick_stop_holds

    def matches(self, vendor_id: int, product_code: int) -> bool:
        return vendor_id == self.vendor_id and \
            product_code & PRODUCT_FAMILY_MASK == self.product_code & PRODUCT_FAMILY_MASK

    def identity_values(self, serial_number: int) -> dict[tuple[int, int], object]:
        """The values a drive of this type reports about itself (for an emulated one)."""
        return {(0x1000, 0): self.device_type, (0x1008, 0): self.product_name,
                (0x1018, 1): self.vendor_id, (0x1018, 2): self.product_code, (0x1018, 3): self.revision,
                (0x1018, 4): serial_number, (0x2003, 1): self.software_version,
                (0x2003, 2): self.hardware_version, (0x6502, 0): self.supported_drive_modes}

    def describe_stops(self) -> str:
        quick = ("stops on the quick-stop ramp and holds, powered (0x605A = 6)" if self.quick_stop_holds
                 else "stops on the quick-stop ramp, then unpowers (its fixed reaction: the chassis sits down)")
        emergency = "the quick stop" if self.emergency_stop_by_quick_stop else \
            "a hold on the quick-stop ramp (profile velocity, target 0, powered)"
        return f"{self.product_name}: quick stop {quick}; emergency stop = {emergency}"


#: The robot's drives (node 1's identity read back from the robot: software 0x2033, hardware 0x6610).
MCD_EPOS_60W = DriveProfile(
    key="mcd_epos_60w", product_name="MCD EPOS 60W", vendor_id=MAXON_VENDOR_ID, product_code=0x66100000,
    revision=0x20330000, software_version=0x2033, hardware_version=0x6610, supported_drive_modes=0x003F0025,
    table="mcd_epos_60w_objects.csv", quick_stop_option_code=None, quick_stop_holds=False)
#: The EPOS2 (70/10 identity); its table differs in 0x605A (present), 0x2210:1 and 0x6410:4 (32 bit).
EPOS2 = DriveProfile(
    key="epos2", product_name="EPOS2", vendor_id=MAXON_VENDOR_ID, product_code=0x63500000, revision=0x21210000,
    software_version=0x2121, hardware_version=0x6350, supported_drive_modes=0x00FF0065,
    table="epos2_objects.csv", quick_stop_option_code=6, quick_stop_holds=True)

PROFILES: tuple[DriveProfile, ...] = (MCD_EPOS_60W, EPOS2)
#: drive_type parameter values: 'auto' picks by 0x1018, a profile key insists on that type.
DRIVE_TYPES = ("auto",) + tuple(profile.key for profile in PROFILES)


def profile_named(key: str) -> DriveProfile:
    for profile in PROFILES:
        if profile.key == key:
            return profile
    raise ValueError(f"drive type {key!r} is not one of {', '.join(DRIVE_TYPES)}")


def profile_for_identity(vendor_id: int, product_code: int) -> Optional[DriveProfile]:
    """The profile of a drive that reported this identity (None: a drive this software does not know)."""
    for profile in PROFILES:
        if profile.matches(vendor_id, product_code):
            return profile
    return None


def choose_profile(drive_type: str, vendor_id: int, product_code: int) -> tuple[Optional[DriveProfile], str]:
    """(profile, '') for a drive of a known type allowed by `drive_type`; (None, why) otherwise."""
    found = profile_for_identity(vendor_id, product_code)
    if found is None:
        known = ", ".join(f"{profile.product_name} (0x{profile.product_code:08X})" for profile in PROFILES)
        return None, (f"vendor 0x{vendor_id:08X} product 0x{product_code:08X} is not a drive this software "
                      f"knows ({known})")
    if drive_type != "auto" and found.key != drive_type:
        return None, f"an {found.product_name}, the robot is configured for {profile_named(drive_type).product_name}"
    return found, ""
