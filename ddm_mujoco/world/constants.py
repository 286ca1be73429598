"""Names of MJCF elements and paths of model files: the one place they are spelled out."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

# Bodies, joints, geoms, sites, actuators of models/robot.xml
ROBOT_BODY = "robot"
ROBOT_ROOT_JOINT = "robot_root"
CHASSIS_GEOM = "chassis"
WHEEL_LEFT_BODY = "wheel_left"
WHEEL_RIGHT_BODY = "wheel_right"
WHEEL_LEFT_JOINT = "wheel_left_joint"
WHEEL_RIGHT_JOINT = "wheel_right_joint"
WHEEL_LEFT_GEOM = "wheel_left_geom"
WHEEL_LEFT_MOTOR = "wheel_left_motor"
WHEEL_RIGHT_MOTOR = "wheel_right_motor"
LIDAR_ORIGIN_SITE = "lidar_origin"
LIDAR_SITE_PREFIX = "lidar_"  # replicated ring sites: lidar_000 ... lidar_359
LIDAR_SENSOR_PREFIX = "rf_"  # rangefinder sensors added by the world builder: rf_000 ...

# Elements added by the world builder
FLOOR_GEOM = "floor"
WALL_PREFIX = "wall_"  # wall_0, wall_1, ... (merged occupied cells of the map)
STATIC_OBSTACLE_PREFIX = "static_"  # static_<name>
MOVING_OBSTACLE_PREFIX = "mover_"  # mocap bodies mover_<name>, geom mover_<name>_geom
TOP_CAMERA = "top"
CHASE_CAMERA = "chase"

# What to tell a user whose machine cannot start an offscreen OpenGL context.
GL_HELP = (
    "could not start an OpenGL context for offscreen rendering (MUJOCO_GL={gl}): {err}\n"
    "Install Mesa's EGL (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri libgles2), or try "
    "MUJOCO_GL=osmesa (apt-get install libosmesa6); or run without video (--no-video)."
)

# Files
ROBOT_PRESETS = {"diffbot": "robot.xml", "jackal": "jackal.xml"}  # robot name -> MJCF file
MAPS_DIR = "maps"


def models_dir() -> Path:
    """The folder of MJCF files and maps, installed as the package ``ddm_mujoco.models``."""
    return Path(str(resources.files("ddm_mujoco.models")))


def robot_xml_path(robot: str = "diffbot") -> Path:
    """The MJCF file of robot preset ``robot``."""
    if robot not in ROBOT_PRESETS:
        raise ValueError(f"unknown robot {robot!r}; valid: {', '.join(ROBOT_PRESETS)}")
    return models_dir() / ROBOT_PRESETS[robot]


def map_path(name: str) -> Path:
    """Path of a built-in map by name (``hall`` -> models/maps/hall.txt)."""
    return models_dir() / MAPS_DIR / f"{name}.txt"
