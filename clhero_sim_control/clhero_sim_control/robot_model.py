"""The CLHeRo as an MJCF model, generated from the suite's geometry (models as data).

`build_mjcf(RobotModelParameters(...), world)` returns the XML text (world: a terrain of
terrain.py, flat floor by default); `load_model` compiles it. The files in the repository's
models/ folder are this generator's output for both leg variants and, in models/worlds/, for
each terrain world (`python -m clhero_sim_control.robot_model --write models`), kept up to date
by a test, so a user can open them in MuJoCo's viewer
(`python -m mujoco.viewer --mjcf=models/clhero_c160.xml`).

Bodies: `base_link` (free joint `base`, the chassis box, the `imu` site) and per leg
`leg_N_hub` (hinge `leg_N` about +y: the leg angle, unwrapped) carrying `leg_N` (slide joint
`leg_N_compliance` along the hip-to-centre axis: the leg's compliance). Actuators
`leg_N_motor` are PD actuators (gain kp, bias -kp q - kv qd) whose input comes from
actuator_control.py. Only leg-floor and
chassis-floor contacts exist (collision bits: legs 1, chassis 2, floor accepts 1|2).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional, Sequence

from clhero_core.atomic_files import write_text_atomically
from clhero_core.robot_geometry import (CHASSIS_HEIGHT_M, CHASSIS_LENGTH_M, CHASSIS_WIDTH_M, DEFAULT_LEG_SHAPE,
    HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, HIP_POSITIONS_M, LEG_IDS, LEG_SHAPES, PEAK_LEG_TORQUE_NM, CLegShape)

from .terrain import WORLD_KINDS, FlatWorld, World


@dataclass(frozen=True)
class RobotModelParameters:
    """Physical parameters of the model (SI units); defaults are the original robot's."""

    leg_shape: str = DEFAULT_LEG_SHAPE
    timestep: float = 0.001
    #: Chassis (original base_link): 5.771 kg; thesis inertia (table A.1, Inventor axes x fwd, z up).
    chassis_mass_kg: float = 5.771
    chassis_inertia: tuple[float, float, float] = (0.179573933, 0.345391033, 0.504941769)
    #: Hub and motor flange turning with the leg (a small mass so that the hinge body has one).
    hub_mass_kg: float = 0.005
    #: Leg compliance along its axis: the thesis' fiberglass leg stiffness; the damping of
    #: docs/design-notes.md §3 (zeta about 0.4 with about 2 kg per stance leg).
    leg_stiffness_n_per_m: float = 8166.0
    leg_damping_ns_per_m: float = 100.0
    leg_compliance_range_m: tuple[float, float] = (-0.02, 0.04)
    #: Collision capsules: thicker than the 2.4-3 mm wall, so that the 1 ms step never lets the
    #: floor through the leg (docs/design-notes.md §3); the outer surface stays at the leg radius.
    leg_capsule_radius_m: float = 0.003
    leg_segments: int = 12
    #: Visual plates showing the leg's width (no collision, no mass): one per this many segments.
    segments_per_plate: int = 2
    #: Only the chords from this arc angle to the tip collide: on a flat floor the leg touches at
    #: arc angles 180 deg - (leg angle) for leg angles up to the take-off limit, i.e. from 76 deg
    #: on; the part near the hip never reaches the floor (set the arc start, -20 deg, for terrain).
    contact_arc_start_deg: float = 60.0
    #: Rows of collision capsules across the leg width: 1 (centre line) halves the contacts and
    #: the step cost; 2 (at the leg's edges) resolves roll on a single leg.
    leg_contact_rows: int = 1
    #: Reflected rotor inertia (about 1e-6 kg m^2 times the gear ratio squared) and bearing damping.
    motor_armature_kg_m2: float = 0.001
    hip_damping_nms_per_rad: float = 0.01
    motor_peak_torque_nm: float = PEAK_LEG_TORQUE_NM
    #: The drives' PD gains (actuator_control.py computes the input; MuJoCo applies the PD).
    motor_position_gain: float = 100.0
    motor_velocity_gain: float = 2.0
    floor_friction: float = 0.9
    contact_solref: tuple[float, float] = (0.02, 1.0)

    @property
    def shape(self) -> CLegShape:
        try:
            return LEG_SHAPES[self.leg_shape]
        except KeyError:
            raise ValueError(f"unknown leg shape {self.leg_shape!r}; known: {sorted(LEG_SHAPES)}") from None


def _vector(values: Sequence[float]) -> str:
    return " ".join(f"{value:.6g}" for value in values)


def leg_centreline(shape: CLegShape, capsule_radius: float, segments: int) -> list[tuple[float, float]]:
    """Polygon (x, z) in the leg frame whose capsules' outer surface follows the leg's outer circle.

    The vertices sit half a chord sagitta outside the centre-line circle, so the polygon's
    surface deviates from the true circle by at most +-sagitta/2 (0.5 mm for 12 segments).
    """
    centreline = shape.outer_radius_m - capsule_radius
    step = (shape.arc_end_rad - shape.arc_start_rad) / segments
    vertex_radius = centreline * (1.0 + 0.5 * (1.0 - math.cos(0.5 * step)))
    centre_z = -shape.outer_radius_m
    return [(vertex_radius * math.sin(shape.arc_start_rad + index * step),
             centre_z + vertex_radius * math.cos(shape.arc_start_rad + index * step))
            for index in range(segments + 1)]


def _leg_body(leg: int, parameters: RobotModelParameters) -> str:
    shape = parameters.shape
    x, y = HIP_POSITIONS_M[leg]
    radius = parameters.leg_capsule_radius_m
    row_offset = 0.5 * shape.width_m - radius
    points = leg_centreline(shape, radius, parameters.leg_segments)
    rows = parameters.leg_contact_rows
    if rows not in (1, 2):
        raise ValueError(f"leg_contact_rows must be 1 or 2, got {rows}")
    capsule_mass = shape.mass_kg / (rows * parameters.leg_segments)
    low, high = parameters.leg_compliance_range_m
    lines = [
        f'    <body name="leg_{leg}_hub" pos="{_vector((x, y, 0.0))}">',
        f'      <joint name="leg_{leg}" type="hinge" axis="0 1 0" armature="{parameters.motor_armature_kg_m2:g}" '
        f'damping="{parameters.hip_damping_nms_per_rad:g}"/>',
        f'      <geom name="leg_{leg}_hub" class="visual" type="cylinder" size="0.02 0.012" '
        f'euler="{math.pi / 2:.6g} 0 0" mass="{parameters.hub_mass_kg:g}" material="hub"/>',
        f'      <body name="leg_{leg}">',
        f'        <joint name="leg_{leg}_compliance" type="slide" axis="0 0 1" '
        f'stiffness="{parameters.leg_stiffness_n_per_m:g}" damping="{parameters.leg_damping_ns_per_m:g}" '
        f'range="{low:g} {high:g}"/>',
    ]
    step = (shape.arc_end_rad - shape.arc_start_rad) / parameters.leg_segments
    first_colliding = math.radians(parameters.contact_arc_start_deg)
    for row, offset in ((("c", 0.0),) if rows == 1 else (("a", row_offset), ("b", -row_offset))):
        for index, (start, end) in enumerate(zip(points, points[1:])):
            collides = shape.arc_start_rad + (index + 1) * step > first_colliding
            contact = "" if collides else ' contype="0" conaffinity="0"'
            lines.append(f'        <geom name="leg_{leg}_{row}{index}" class="leg" '
                         f'fromto="{_vector((start[0], offset, start[1], end[0], offset, end[1]))}" '
                         f'size="{radius:g}" mass="{capsule_mass:.6g}"{contact}/>')
    plate_points = points[::parameters.segments_per_plate]
    for index, (start, end) in enumerate(zip(plate_points, plate_points[1:])):
        centre = (0.5 * (start[0] + end[0]), 0.0, 0.5 * (start[1] + end[1]))
        length = math.hypot(end[0] - start[0], end[1] - start[1])
        angle = math.atan2(-(end[1] - start[1]), end[0] - start[0])
        lines.append(f'        <geom name="leg_{leg}_plate{index}" class="visual" type="box" '
                     f'size="{_vector((0.5 * length, row_offset, 0.6 * radius))}" pos="{_vector(centre)}" '
                     f'euler="0 {angle:.6g} 0" material="leg"/>')
    lines += ['      </body>', '    </body>']
    return "\n".join(lines)


def build_mjcf(parameters: RobotModelParameters = RobotModelParameters(), world: World = FlatWorld()) -> str:
    """The MJCF text of the whole robot on the floor, with a world's terrain (terrain.py) on it."""
    if world.kind != FlatWorld.kind:  # an edge can meet any part of the C, not only what reaches flat floor
        parameters = replace(parameters, contact_arc_start_deg=math.degrees(parameters.shape.arc_start_rad))
    shape = parameters.shape
    chassis_half = (0.5 * CHASSIS_LENGTH_M, 0.5 * CHASSIS_WIDTH_M, 0.5 * CHASSIS_HEIGHT_M)
    chassis_centre_z = 0.5 * CHASSIS_HEIGHT_M - HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M
    friction = f"{parameters.floor_friction:g} 0.005 0.0001"
    solref = _vector(parameters.contact_solref)
    torque = parameters.motor_peak_torque_nm
    legs = "\n".join(_leg_body(leg, parameters) for leg in LEG_IDS)
    terrain_assets = "".join(f"\n    {asset}" for asset in world.assets())
    ground = ('<geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="3" condim="3" '
              'material="floor"/>' + "".join(f"\n    {geom}" for geom in world.geoms()))
    kp, kv = parameters.motor_position_gain, parameters.motor_velocity_gain
    motors = "\n".join(f'    <general name="leg_{leg}_motor" joint="leg_{leg}" gainprm="{kp:g}" '
                       f'biasprm="0 {-kp:g} {-kv:g}" biastype="affine" forcerange="{-torque:.6g} {torque:.6g}"/>'
                       for leg in LEG_IDS)
    return f"""<mujoco model="clhero_{shape.name}">
  <!-- Generated by clhero_sim_control.robot_model; edit the generator, not this file. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{parameters.timestep:g}" integrator="implicitfast" solver="Newton" cone="pyramidal"
          iterations="50"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.1 0.15 0.2" width="256"
             height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.30 0.32 0.34" rgb2="0.24 0.26 0.28" width="512"
             height="512" mark="edge" markrgb="0.5 0.5 0.5"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.1"/>
    <material name="chassis" rgba="0.2 0.55 0.3 1"/>
    <material name="leg" rgba="0.85 0.75 0.35 1"/>
    <material name="hub" rgba="0.15 0.15 0.15 1"/>
    <texture name="terrain" type="2d" builtin="checker" rgb1="0.66 0.53 0.38" rgb2="0.54 0.42 0.30" width="256"
             height="256"/>
    <material name="terrain" texture="terrain" texrepeat="8 8" texuniform="true"/>{terrain_assets}
  </asset>
  <default>
    <geom contype="0" conaffinity="0" solref="{solref}" friction="{friction}"/>
    <default class="leg">
      <geom type="capsule" contype="1" conaffinity="0" condim="3" material="leg"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" mass="0"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0.3 -1" directional="true" castshadow="true"/>
    {ground}
    <body name="base_link" pos="0 0 {HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M:g}">
      <freejoint name="base"/>
      <inertial pos="0 0 0" mass="{parameters.chassis_mass_kg:g}" diaginertia="{_vector(parameters.chassis_inertia)}"/>
      <geom name="chassis" type="box" size="{_vector(chassis_half)}" pos="0 0 {chassis_centre_z:.6g}" contype="2"
            conaffinity="0" condim="3" material="chassis"/>
      <geom name="front_marker" class="visual" type="box" size="0.02 0.12 0.004"
            pos="{0.5 * CHASSIS_LENGTH_M - 0.04:.6g} 0 {chassis_centre_z + chassis_half[2]:.6g}" rgba="0.9 0.9 0.9 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
{legs}
    </body>
  </worldbody>
  <actuator>
{motors}
  </actuator>
  <sensor>
    <accelerometer name="imu_accelerometer" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <framequat name="imu_orientation" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
"""


def load_model(parameters: RobotModelParameters = RobotModelParameters(), world: World = FlatWorld()):
    """Compile the model (imports mujoco lazily: the generator itself needs no MuJoCo)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(build_mjcf(parameters, world))


def model_file_name(leg_shape: str) -> str:
    return f"clhero_{leg_shape}.xml"


def world_file_name(kind: str) -> str:
    """The shipped file of a terrain world (the default leg, the world's default parameters)."""
    return f"worlds/clhero_{DEFAULT_LEG_SHAPE}_{kind}.xml"


def shipped_models(parameters: Optional[RobotModelParameters] = None) -> dict[str, str]:
    """{file name under models/: MJCF text}: one per leg variant on flat ground, one per terrain world."""
    parameters = parameters or RobotModelParameters()
    files = {model_file_name(name): build_mjcf(replace(parameters, leg_shape=name)) for name in sorted(LEG_SHAPES)}
    for kind, world_type in WORLD_KINDS.items():
        if kind != FlatWorld.kind:
            files[world_file_name(kind)] = build_mjcf(replace(parameters, leg_shape=DEFAULT_LEG_SHAPE), world_type())
    return files


def write_models(folder: Path, parameters: Optional[RobotModelParameters] = None) -> list[Path]:
    """Write the shipped model files (atomically) into folder."""
    written = []
    for name, text in shipped_models(parameters).items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomically(path, text)
        written.append(path)
    return written


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(description="Write the CLHeRo MJCF models (one per leg variant and "
                                                 "one per terrain world).")
    parser.add_argument("--write", type=Path, required=True, metavar="FOLDER", help="output folder (e.g. models)")
    for path in write_models(parser.parse_args(argv).write):
        print(path)


if __name__ == "__main__":
    main()
