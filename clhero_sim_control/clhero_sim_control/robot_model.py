"""The CLHeRo as an MJCF model, generated from the suite's geometry (models as data).

`build_spec(RobotModelParameters(...), world)` builds it (world: a terrain of terrain.py, flat
floor by default). The files in the repository's
models/ folder are this generator's output for both leg variants and, in models/worlds/, for
each terrain world (`python -m clhero_sim_control.robot_model --write models`), kept up to date
by a test, so a user can open them in MuJoCo's viewer
(`python -m mujoco.viewer --mjcf=models/clhero_c160.xml`).

Built with mujoco.MjSpec (the model as data: bodies, geoms, joints, actuators and sensors added
as objects; `build_spec` returns the spec, `load_model` compiles it, `build_mjcf` writes its MJCF).
Bodies: `base_link` (free joint `base`, the chassis box, the `imu` site, the `laser` site and
the laser's case) and per leg
`leg_N_hub` (hinge `leg_N` about +y: the leg angle, unwrapped) carrying `leg_N` (slide joint
`leg_N_compliance` along the hip-to-centre axis: the leg's compliance). Actuators
`leg_N_motor` are PD actuators (gain kp, bias -kp q - kv qd) whose input comes from
clhero_core.drive_law. Only leg-floor and
chassis-floor contacts exist (collision bits: legs 1, chassis 2, floor accepts 1|2).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional, Sequence

import mujoco

from clhero_core.atomic_files import write_text_atomically
from clhero_core.robot_geometry import (CHASSIS_HEIGHT_M, CHASSIS_LENGTH_M, CHASSIS_WIDTH_M, DEFAULT_LEG_SHAPE,
    HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, HIP_POSITIONS_M, LASER_CASE_SIZE_M, LASER_MOUNT_POSITION_M, LEG_IDS, LEG_SHAPES,
    PEAK_LEG_TORQUE_NM, CLegShape)

from .laser import LASER_SITE
from .terrain import BELT_TOP_M, FIELD_BASE_M, WORLD_KINDS, FlatWorld, TerrainBox, TreadmillWorld, World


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
    #: The drives' PD gains (clhero_core.drive_law computes the input; MuJoCo applies the PD).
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


def _pitch_quaternion(angle: float) -> list[float]:
    """(w, x, y, z) of a rotation by `angle` about +y."""
    return [math.cos(0.5 * angle), 0.0, math.sin(0.5 * angle), 0.0]


def _add_leg(spec, chassis, leg: int, parameters: RobotModelParameters, classes: dict) -> None:
    """Leg N: its hub on the hip hinge, the C on its compliance slide, capsules and visual plates."""
    shape = parameters.shape
    x, y = HIP_POSITIONS_M[leg]
    radius = parameters.leg_capsule_radius_m
    row_offset = 0.5 * shape.width_m - radius
    points = leg_centreline(shape, radius, parameters.leg_segments)
    rows = parameters.leg_contact_rows
    if rows not in (1, 2):
        raise ValueError(f"leg_contact_rows must be 1 or 2, got {rows}")
    capsule_mass = shape.mass_kg / (rows * parameters.leg_segments)
    hub = chassis.add_body(name=f"leg_{leg}_hub", pos=[x, y, 0.0])
    hub.add_joint(name=f"leg_{leg}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0],
                  armature=parameters.motor_armature_kg_m2, damping=parameters.hip_damping_nms_per_rad)
    hub.add_geom(classes["visual"], name=f"leg_{leg}_hub", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                 size=[0.02, 0.012, 0.0], quat=[math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0],
                 mass=parameters.hub_mass_kg, material="hub")
    body = hub.add_body(name=f"leg_{leg}")
    body.add_joint(name=f"leg_{leg}_compliance", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0],
                   stiffness=[parameters.leg_stiffness_n_per_m, 0.0, 0.0], damping=parameters.leg_damping_ns_per_m,
                   range=list(parameters.leg_compliance_range_m))
    step = (shape.arc_end_rad - shape.arc_start_rad) / parameters.leg_segments
    first_colliding = math.radians(parameters.contact_arc_start_deg)
    for row, offset in ((("c", 0.0),) if rows == 1 else (("a", row_offset), ("b", -row_offset))):
        for index, (start, end) in enumerate(zip(points, points[1:])):
            collides = shape.arc_start_rad + (index + 1) * step > first_colliding
            geom = body.add_geom(classes["leg"], name=f"leg_{leg}_{row}{index}",
                                 fromto=[start[0], offset, start[1], end[0], offset, end[1]],
                                 size=[radius, 0.0, 0.0], mass=capsule_mass)
            if not collides:
                geom.contype = geom.conaffinity = 0
    plate_points = points[::parameters.segments_per_plate]
    for index, (start, end) in enumerate(zip(plate_points, plate_points[1:])):
        length = math.hypot(end[0] - start[0], end[1] - start[1])
        body.add_geom(classes["visual"], name=f"leg_{leg}_plate{index}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[0.5 * length, row_offset, 0.6 * radius],
                      pos=[0.5 * (start[0] + end[0]), 0.0, 0.5 * (start[1] + end[1])],
                      quat=_pitch_quaternion(math.atan2(-(end[1] - start[1]), end[0] - start[0])), material="leg")


def _add_laser(chassis, chassis_top_z: float, classes: dict) -> None:
    """The Hokuyo URG-04LX (thesis Fig. 10.1): its case on the chassis' top (looks only) and the
    `laser` site at its scan plane's centre, whose x axis looks forward (laser.py casts from it)."""
    width, depth, height = LASER_CASE_SIZE_M
    x, y, z = LASER_MOUNT_POSITION_M
    chassis.add_geom(classes["visual"], name="laser_case", type=mujoco.mjtGeom.mjGEOM_BOX,
                     size=[0.5 * depth, 0.5 * width, 0.5 * height], pos=[x, y, chassis_top_z + 0.5 * height],
                     rgba=[0.1, 0.1, 0.12, 1.0])
    chassis.add_site(name=LASER_SITE, pos=[x, y, z], size=[0.01, 0.0, 0.0])


def _add_terrain(spec, world: World, friction: Sequence[float]) -> None:
    """The world's pieces (terrain.py) as geoms beside the floor: they collide with the legs (bit 1)
    and the chassis (bit 2) as the floor does."""
    for piece in world.pieces():
        common = dict(name=piece.name, contype=0, conaffinity=3, condim=3, material="terrain")
        if isinstance(piece, TerrainBox):
            geom = spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(piece.half_size),
                                           pos=list(piece.centre), quat=list(piece.quaternion()), **common)
            if piece.friction is not None:
                geom.friction = [piece.friction, friction[1], friction[2]]
        else:
            rows, columns = piece.heights.shape
            spec.add_hfield(name=piece.name, nrow=rows, ncol=columns,
                            size=[piece.half_length_m, piece.half_width_m, piece.amplitude_m, FIELD_BASE_M],
                            userdata=[float(value) for value in piece.heights.ravel()])
            spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=piece.name,
                                    pos=[piece.centre_x_m, 0.0, 0.0], **common)


#: The treadmill's belt: its mass [kg] and its motor's velocity gain [N per m/s] (stiff: the belt
#: runs at the speed it is set to, the robot's pull is a disturbance it rejects).
BELT_MASS_KG = 20.0
BELT_VELOCITY_GAIN = 5000.0
#: The bench's frame beside the belt (visual): the side barriers' height and their gap to the belt [m].
BARRIER_HEIGHT_M, BARRIER_GAP_M = 0.12, 0.05


def _add_treadmill(spec, world: TreadmillWorld, friction: Sequence[float], classes: dict) -> None:
    """The test bench (terrain.TreadmillWorld): the belt's strip, a body on a slide joint along x
    whose top is the surface the legs walk on, driven by a velocity actuator (belt_motor: its
    control is the strip's velocity along x, the negated belt speed); the bench's side barriers
    and a site at its centre (the bench trackable). Added after the robot, so that the robot's
    joints keep the first places in qpos."""
    thickness = BELT_TOP_M
    belt = spec.worldbody.add_body(name="belt", pos=[0.0, 0.0, 0.5 * thickness], mass=BELT_MASS_KG,
                                   ipos=[0.0, 0.0, 0.0], inertia=[1.0, 1.0, 1.0], explicitinertial=True)
    belt.add_joint(name="belt", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    belt.add_geom(name="belt", type=mujoco.mjtGeom.mjGEOM_BOX,
                  size=[0.5 * world.strip_length_m, 0.5 * world.width_m, 0.5 * thickness], contype=0, conaffinity=3,
                  condim=3, friction=[world.friction, friction[1], friction[2]], rgba=[0.12, 0.12, 0.12, 1.0])
    spec.add_actuator(name="belt_motor", target="belt", trntype=mujoco.mjtTrn.mjTRN_JOINT,
                      gainprm=[BELT_VELOCITY_GAIN] + [0.0] * 9, biasprm=[0.0, 0.0, -BELT_VELOCITY_GAIN] + [0.0] * 7,
                      biastype=mujoco.mjtBias.mjBIAS_AFFINE, ctrlrange=[-world.max_speed_mps, world.max_speed_mps])
    for side in (-1.0, 1.0):
        spec.worldbody.add_geom(classes["visual"], name=f"bench_barrier_{'left' if side > 0 else 'right'}",
                                type=mujoco.mjtGeom.mjGEOM_BOX,
                                size=[0.5 * world.walking_length_m, 0.015, 0.5 * BARRIER_HEIGHT_M],
                                pos=[0.0, side * (0.5 * world.width_m + BARRIER_GAP_M), 0.5 * BARRIER_HEIGHT_M],
                                rgba=[0.7, 0.7, 0.72, 1.0])
    spec.worldbody.add_site(name="bench_centre", pos=[0.0, 0.0, thickness], size=[0.01, 0.0, 0.0])


def _add_looks(spec) -> None:
    """Sky, floor grid, colours, the sun and the offscreen buffer (what rendering.py shows)."""
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 720
    spec.visual.quality.shadowsize = 2048
    textures = (("sky", mujoco.mjtTexture.mjTEXTURE_SKYBOX, mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                 [0.55, 0.7, 0.85], [0.1, 0.15, 0.2], 256),
                ("grid", mujoco.mjtTexture.mjTEXTURE_2D, mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                 [0.30, 0.32, 0.34], [0.24, 0.26, 0.28], 512),
                ("terrain", mujoco.mjtTexture.mjTEXTURE_2D, mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                 [0.66, 0.53, 0.38], [0.54, 0.42, 0.30], 256))
    for name, kind, builtin, rgb1, rgb2, size in textures:
        texture = spec.add_texture(name=name, type=kind, builtin=builtin, rgb1=rgb1, rgb2=rgb2, width=size,
                                   height=size)
        if name == "grid":
            texture.mark, texture.markrgb = mujoco.mjtMark.mjMARK_EDGE, [0.5, 0.5, 0.5]
    floor = spec.add_material(name="floor", texrepeat=[8.0, 8.0], reflectance=0.1)
    floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    for name, rgba in (("chassis", [0.2, 0.55, 0.3, 1.0]), ("leg", [0.85, 0.75, 0.35, 1.0]),
                       ("hub", [0.15, 0.15, 0.15, 1.0])):
        spec.add_material(name=name, rgba=rgba)
    terrain = spec.add_material(name="terrain", texrepeat=[8.0, 8.0], texuniform=True)
    terrain.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "terrain"
    spec.worldbody.add_light(name="sun", pos=[0.0, 0.0, 4.0], dir=[0.0, 0.3, -1.0], castshadow=True,
                             type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)


def build_spec(parameters: RobotModelParameters = RobotModelParameters(), world: World = FlatWorld()):
    """The whole robot on the floor, with a world's terrain (terrain.py) on it, as a mujoco.MjSpec."""
    if world.kind not in (FlatWorld.kind, TreadmillWorld.kind):  # an edge can meet any part of the C
        parameters = replace(parameters, contact_arc_start_deg=math.degrees(parameters.shape.arc_start_rad))
    spec = mujoco.MjSpec()
    spec.modelname = f"clhero_{parameters.shape.name}"
    spec.comment = " Generated by clhero_sim_control.robot_model; edit the generator, not this file. "
    spec.compiler.autolimits = True
    spec.option.timestep = parameters.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.iterations = 50
    _add_looks(spec)
    friction = [parameters.floor_friction, 0.005, 0.0001]
    spec.default.geom.contype = spec.default.geom.conaffinity = 0
    spec.default.geom.solref = list(parameters.contact_solref)
    spec.default.geom.friction = friction
    leg_class = spec.add_default("leg", spec.default)
    leg_class.geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    leg_class.geom.contype, leg_class.geom.conaffinity, leg_class.geom.condim = 1, 0, 3
    leg_class.geom.material = "leg"
    visual_class = spec.add_default("visual", spec.default)
    visual_class.geom.contype = visual_class.geom.conaffinity = 0
    visual_class.geom.mass = 0.0
    classes = {"leg": leg_class, "visual": visual_class}

    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05], contype=0,
                            conaffinity=3, condim=3, material="floor")
    _add_terrain(spec, world, friction)
    chassis_half = [0.5 * CHASSIS_LENGTH_M, 0.5 * CHASSIS_WIDTH_M, 0.5 * CHASSIS_HEIGHT_M]
    chassis_centre_z = 0.5 * CHASSIS_HEIGHT_M - HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M
    chassis = spec.worldbody.add_body(name="base_link", pos=[0.0, 0.0, HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M],
                                      mass=parameters.chassis_mass_kg, ipos=[0.0, 0.0, 0.0],
                                      inertia=list(parameters.chassis_inertia), explicitinertial=True)
    chassis.add_freejoint(name="base")
    chassis.add_geom(name="chassis", type=mujoco.mjtGeom.mjGEOM_BOX, size=chassis_half,
                     pos=[0.0, 0.0, chassis_centre_z], contype=2, conaffinity=0, condim=3, material="chassis")
    chassis.add_geom(classes["visual"], name="front_marker", type=mujoco.mjtGeom.mjGEOM_BOX,
                     size=[0.02, 0.12, 0.004], pos=[0.5 * CHASSIS_LENGTH_M - 0.04, 0.0,
                                                    chassis_centre_z + chassis_half[2]], rgba=[0.9, 0.9, 0.9, 1.0])
    chassis.add_site(name="imu", pos=[0.0, 0.0, 0.0], size=[0.01, 0.0, 0.0])
    _add_laser(chassis, chassis_centre_z + chassis_half[2], classes)
    for leg in LEG_IDS:
        _add_leg(spec, chassis, leg, parameters, classes)
    kp, kv, torque = parameters.motor_position_gain, parameters.motor_velocity_gain, parameters.motor_peak_torque_nm
    for leg in LEG_IDS:
        spec.add_actuator(name=f"leg_{leg}_motor", target=f"leg_{leg}", trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gainprm=[kp] + [0.0] * 9, biasprm=[0.0, -kp, -kv] + [0.0] * 7,
                          biastype=mujoco.mjtBias.mjBIAS_AFFINE, forcerange=[-torque, torque])
    if isinstance(world, TreadmillWorld):
        _add_treadmill(spec, world, friction, classes)
    for name, kind in (("imu_accelerometer", mujoco.mjtSensor.mjSENS_ACCELEROMETER),
                       ("imu_gyro", mujoco.mjtSensor.mjSENS_GYRO), ("imu_orientation", mujoco.mjtSensor.mjSENS_FRAMEQUAT)):
        spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")
    return spec


def build_mjcf(parameters: RobotModelParameters = RobotModelParameters(), world: World = FlatWorld()) -> str:
    """The MJCF text of build_spec (what models/ holds)."""
    return build_spec(parameters, world).to_xml()


def load_model(parameters: RobotModelParameters = RobotModelParameters(), world: World = FlatWorld()):
    """The compiled model (mujoco.MjModel) of build_spec."""
    return build_spec(parameters, world).compile()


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
