"""Build the MuJoCo world with ``mujoco.MjSpec``: the robot from ``models/robot.xml``, then floor,
map walls (merged boxes), static obstacles, moving obstacles (mocap bodies) and the lidar's
rangefinder sensors, then ``compile()``.

``build_world(world, seed) -> (MjModel, WorldInfo)`` is pure: the same inputs give the same model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ddm_mujoco.world import constants as C
from ddm_mujoco.world.maps import OccupancyMap
from ddm_mujoco.world.obstacles import ObstacleSpec

OBSTACLE_RGBA = (0.55, 0.2, 0.75, 1.0)  # purple, as in the paper's figures
WALL_RGBA = (0.55, 0.55, 0.58, 1.0)


@dataclass(frozen=True)
class LidarConfig:
    """The rangefinder ring: number of beams, field of view and range."""

    beams: int = 360  # number of rangefinders in the ring
    fov: float = 360.0  # degrees covered, centred on the robot's heading
    range: float = 10.0  # m, rangefinder cutoff (the paper's perception range)

    def __post_init__(self):
        if not (isinstance(self.beams, int) and self.beams >= 3):
            raise ValueError(f"lidar.beams must be an integer >= 3, got {self.beams!r}")
        if not 0 < self.fov <= 360:
            raise ValueError(f"lidar.fov must be in (0, 360] degrees, got {self.fov!r}")
        if not self.range > 0:
            raise ValueError(f"lidar.range must be > 0 m, got {self.range!r}")

    def angles(self) -> np.ndarray:
        """Beam directions relative to the robot's heading, rad."""
        if self.fov >= 360:
            return np.deg2rad(np.arange(self.beams) * 360.0 / self.beams)
        return np.deg2rad(np.linspace(-self.fov / 2, self.fov / 2, self.beams))


@dataclass(frozen=True)
class WorldSpec:
    """What the world is made of (a scenario's physical part)."""

    map: OccupancyMap | None = None  # walls; None: an open floor
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x m, y m, yaw rad
    obstacles: tuple[ObstacleSpec, ...] = ()
    timestep: float = 0.005  # s, physics step
    lidar: LidarConfig = field(default_factory=LidarConfig)
    floor_size: tuple[float, float] | None = None  # m, half sizes; None: fit the map (or 50 m)
    robot: str = "diffbot"  # robot preset (constants.ROBOT_PRESETS)

    def __post_init__(self):
        if not 0 < self.timestep <= 0.05:
            raise ValueError(f"timestep must be in (0, 0.05] s, got {self.timestep!r}")
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise ValueError(f"obstacle names must be unique, got {names}")
        if self.robot not in C.ROBOT_PRESETS:
            raise ValueError(f"unknown robot {self.robot!r}; valid: {', '.join(C.ROBOT_PRESETS)}")


@dataclass(frozen=True)
class WorldInfo:
    """Ids and dimensions of the compiled model that the simulation needs."""

    robot_body: int
    robot_geoms: np.ndarray  # geom ids of the robot
    floor_geom: int
    wall_geoms: np.ndarray
    static_geoms: np.ndarray
    mover_geoms: np.ndarray
    mover_bodies: np.ndarray
    mover_mocap: np.ndarray  # mocap index of each moving obstacle (spec order)
    moving: tuple[ObstacleSpec, ...]
    static: tuple[ObstacleSpec, ...]
    geom_label: dict[int, str]  # geom id -> "wall" | "static:<name>" | "mover:<name>"
    lidar_sensor_adr: np.ndarray  # sensordata addresses of the rangefinders, beam order
    lidar_angles: np.ndarray  # rad, relative to heading
    lidar_range: float
    lidar_site: int
    wheel_radius: float  # m
    track_width: float  # m, distance between the wheel contact points
    robot_radius: float  # m, footprint radius: the chassis cylinder's, or a box chassis's half
    # diagonal (the circle its corners sweep when it turns in place)
    # m, a box chassis's half length and half width; None: a cylinder
    robot_box: tuple[float, float] | None
    left_motor: int
    right_motor: int
    max_wheel_speed: float  # rad/s, from the actuators' ctrlrange
    wall_boxes: np.ndarray  # (B, 4) cx, cy, hx, hy
    bounds: tuple[float, float, float, float]
    static_discs: np.ndarray  # (S, 3) x, y, r

    @property
    def robot_inscribed(self) -> float:
        """m: the chassis cylinder's radius, or a box chassis's half width."""
        return min(self.robot_box) if self.robot_box else self.robot_radius

    @property
    def planning_radius(self) -> float:
        """m: the circle the local planners keep free: the cylinder's radius, or a box's larger
        half extent (it covers the box driving along its axis; only its corners reach farther, when
        it turns). On BARN the half diagonal closed gaps the Jackal fits through (README, BARN)."""
        return max(self.robot_box) if self.robot_box else self.robot_radius


def preset_planning_radius(robot: str) -> float:
    """m: a robot preset's planning radius (``WorldInfo.planning_radius``) read from its MJCF."""
    g = mujoco.MjSpec.from_file(str(C.robot_xml_path(robot))).geom(C.CHASSIS_GEOM)
    if g.type == mujoco.mjtGeom.mjGEOM_BOX:
        return float(max(g.size[0], g.size[1]))
    return float(g.size[0])


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _configure_lidar(spec: mujoco.MjSpec, lidar: LidarConfig) -> list[str]:
    """Rangefinder sites in beam order: the XML's replicated ring when it matches, else a new
    ring."""
    robot = spec.body(C.ROBOT_BODY)
    ring = sorted(
        (s for s in spec.sites if s.name.startswith(C.LIDAR_SITE_PREFIX) and s.name[6:].isdigit()),
        key=lambda s: int(s.name[6:]),
    )
    if lidar.beams == len(ring) and lidar.fov >= 360:
        return [s.name for s in ring]
    z = float(spec.site(C.LIDAR_ORIGIN_SITE).pos[2])
    for s in ring:
        spec.delete(s)
    names = []
    for k, a in enumerate(lidar.angles()):
        name = f"{C.LIDAR_SITE_PREFIX}{k:03d}"
        robot.add_site(
            name=name,
            pos=[0, 0, z],
            zaxis=[math.cos(a), math.sin(a), 0.0],
            size=[0.005, 0, 0],
            group=5,
        )
        names.append(name)
    return names


def build_world(world: WorldSpec, seed: int = 0) -> tuple[mujoco.MjModel, WorldInfo]:
    """Compile the world. ``seed`` is accepted for symmetry with the simulation and reserved for
    randomised world features; the model itself depends only on ``world``."""
    del seed
    spec = mujoco.MjSpec.from_file(str(C.robot_xml_path(world.robot)))
    spec.option.timestep = world.timestep
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    spec.visual.quality.shadowsize = 2048

    robot = spec.body(C.ROBOT_BODY)
    x, y, yaw = world.start
    robot.pos = [x, y, float(robot.pos[2])]
    robot.quat = _yaw_quat(yaw)

    tex = spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.93, 0.93, 0.93],
        rgb2=[0.85, 0.85, 0.85],
        width=64,
        height=64,
    )
    mat = spec.add_material(name="floor_mat", texrepeat=[1, 1], texuniform=True)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name

    if world.map is not None:
        xmin, ymin, xmax, ymax = world.map.bounds
    else:
        hx, hy = world.floor_size or (50.0, 50.0)
        xmin, ymin, xmax, ymax = x - hx, y - hy, x + hx, y + hy
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    fx, fy = (xmax - xmin) / 2 + 5, (ymax - ymin) / 2 + 5
    spec.worldbody.add_geom(
        name=C.FLOOR_GEOM,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[cx, cy, 0],
        size=[fx, fy, 0.1],
        material="floor_mat",
    )
    spec.worldbody.add_light(
        name="sun",
        pos=[cx, cy, 60],
        dir=[0, 0, -1],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.7, 0.7, 0.7],
        castshadow=False,
    )

    wall_boxes = np.zeros((0, 4))
    if world.map is not None:
        wall_boxes = world.map.box_array()
        h = world.map.wall_height
        for i, (bx, by, bhx, bhy) in enumerate(wall_boxes):
            spec.worldbody.add_geom(
                name=f"{C.WALL_PREFIX}{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[bx, by, h / 2],
                size=[bhx, bhy, h / 2],
                rgba=WALL_RGBA,
            )

    static = tuple(o for o in world.obstacles if not o.moving)
    moving = tuple(o for o in world.obstacles if o.moving)
    for o in static:
        spec.worldbody.add_geom(
            name=f"{C.STATIC_OBSTACLE_PREFIX}{o.name}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[o.position[0], o.position[1], o.height / 2],
            size=[o.radius, o.height / 2, 0],
            rgba=OBSTACLE_RGBA,
        )
    for o in moving:
        b = spec.worldbody.add_body(
            name=f"{C.MOVING_OBSTACLE_PREFIX}{o.name}",
            mocap=True,
            pos=[o.position[0], o.position[1], o.height / 2],
        )
        b.add_geom(
            name=f"{C.MOVING_OBSTACLE_PREFIX}{o.name}_geom",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[o.radius, o.height / 2, 0],
            rgba=OBSTACLE_RGBA,
        )

    sites = _configure_lidar(spec, world.lidar)
    for k, sname in enumerate(sites):
        sen = spec.add_sensor(
            name=f"{C.LIDAR_SENSOR_PREFIX}{k:03d}",
            type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=sname,
            cutoff=world.lidar.range,
        )
        sen.intprm = [1, 0, 0]  # output: distance only

    spec.worldbody.add_camera(
        name=C.TOP_CAMERA, pos=[cx, cy, 1.2 * max(fx, fy) + 10], quat=[1, 0, 0, 0], fovy=60
    )
    robot.add_camera(
        name=C.CHASE_CAMERA,
        pos=[-4.0, 0, 3.0],
        xyaxes=[0, -1, 0, 0.55, 0, 0.83],
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
    )

    model = spec.compile()
    return model, _world_info(model, world, static, moving, wall_boxes, (xmin, ymin, xmax, ymax))


def _footprint_radius(model: mujoco.MjModel, chassis: int) -> float:
    size = model.geom_size[chassis]
    if model.geom_type[chassis] == mujoco.mjtGeom.mjGEOM_BOX:
        return float(np.hypot(size[0], size[1]))
    return float(size[0])


def _ids(model: mujoco.MjModel, kind, names) -> np.ndarray:
    return np.array([mujoco.mj_name2id(model, kind, n) for n in names], dtype=int)


def _world_info(model, world, static, moving, wall_boxes, bounds) -> WorldInfo:
    G = mujoco.mjtObj.mjOBJ_GEOM
    robot_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, C.ROBOT_BODY)
    robot_bodies = {robot_body} | {
        b for b in range(model.nbody) if model.body_rootid[b] == robot_body
    }
    robot_geoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in robot_bodies])
    wall_geoms = np.array(
        [
            g
            for g in range(model.ngeom)
            if (mujoco.mj_id2name(model, G, g) or "").startswith(C.WALL_PREFIX)
        ],
        dtype=int,
    )
    static_geoms = _ids(model, G, [f"{C.STATIC_OBSTACLE_PREFIX}{o.name}" for o in static])
    mover_geoms = _ids(model, G, [f"{C.MOVING_OBSTACLE_PREFIX}{o.name}_geom" for o in moving])
    mover_bodies = _ids(
        model, mujoco.mjtObj.mjOBJ_BODY, [f"{C.MOVING_OBSTACLE_PREFIX}{o.name}" for o in moving]
    )
    label = {int(g): "wall" for g in wall_geoms}
    label.update({int(g): f"static:{o.name}" for g, o in zip(static_geoms, static, strict=True)})
    label.update({int(g): f"mover:{o.name}" for g, o in zip(mover_geoms, moving, strict=True)})
    nbeam = world.lidar.beams
    sensors = _ids(
        model, mujoco.mjtObj.mjOBJ_SENSOR, [f"{C.LIDAR_SENSOR_PREFIX}{k:03d}" for k in range(nbeam)]
    )
    wl = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, C.WHEEL_LEFT_BODY)
    wr = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, C.WHEEL_RIGHT_BODY)
    wheel_geom = mujoco.mj_name2id(model, G, C.WHEEL_LEFT_GEOM)
    chassis = mujoco.mj_name2id(model, G, C.CHASSIS_GEOM)
    lm = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, C.WHEEL_LEFT_MOTOR)
    rm = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, C.WHEEL_RIGHT_MOTOR)
    return WorldInfo(
        robot_body=robot_body,
        robot_geoms=robot_geoms,
        floor_geom=mujoco.mj_name2id(model, G, C.FLOOR_GEOM),
        wall_geoms=wall_geoms,
        static_geoms=static_geoms,
        mover_geoms=mover_geoms,
        mover_bodies=mover_bodies,
        mover_mocap=np.array([model.body_mocapid[b] for b in mover_bodies], dtype=int),
        moving=moving,
        static=static,
        geom_label=label,
        lidar_sensor_adr=np.array([model.sensor_adr[s] for s in sensors], dtype=int),
        lidar_angles=world.lidar.angles(),
        lidar_range=world.lidar.range,
        lidar_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, C.LIDAR_ORIGIN_SITE),
        wheel_radius=float(model.geom_size[wheel_geom][0]),
        track_width=float(abs(model.body_pos[wl][1] - model.body_pos[wr][1])),
        robot_radius=_footprint_radius(model, chassis),
        robot_box=(float(model.geom_size[chassis][0]), float(model.geom_size[chassis][1]))
        if model.geom_type[chassis] == mujoco.mjtGeom.mjGEOM_BOX
        else None,
        left_motor=lm,
        right_motor=rm,
        max_wheel_speed=float(
            min(abs(model.actuator_ctrlrange[lm]).min(), abs(model.actuator_ctrlrange[rm]).min())
        ),
        wall_boxes=wall_boxes,
        bounds=bounds,
        static_discs=np.array(
            [[o.position[0], o.position[1], o.radius] for o in static], dtype=float
        ).reshape(-1, 3),
    )
