"""Foxglove's well-known messages (``foxglove_schemas_protobuf``) built from the simulator's data:
planar poses become 3-D poses with a yaw quaternion, colours RGBA in 0..1. Imported only when a
run is logged."""

from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

LIDAR_Z = 0.3  # m, the height the scan is drawn at


def _stamp(msg, t: float) -> None:
    msg.timestamp.FromNanoseconds(round(t * 1e9))


def _pose(pose, x: float, y: float, z: float, quat=None, yaw: float = 0.0) -> None:
    """Fill a ``foxglove.Pose``; ``quat`` is MuJoCo's (w, x, y, z), else a rotation by ``yaw``."""
    pose.position.x, pose.position.y, pose.position.z = float(x), float(y), float(z)
    if quat is None:
        quat = _yaw_quat(yaw)
    o = pose.orientation
    o.w, o.x, o.y, o.z = (float(q) for q in quat)


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation by ``yaw`` about z."""
    return float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))


def _color(c, rgba) -> None:
    c.r, c.g, c.b, c.a = (float(v) for v in rgba)


def laser_scan(scan, t: float, frame: str) -> LaserScan:
    """The scan in ``frame`` (the world), placed at the lidar's pose; invalid readings are NaN."""
    msg = LaserScan(frame_id=frame)
    _stamp(msg, t)
    ox, oy, yaw = scan.origin
    _pose(msg.pose, ox, oy, LIDAR_Z, yaw=yaw)
    a = scan.angles
    msg.start_angle, msg.end_angle = (float(a[0]), float(a[-1])) if len(a) else (0.0, 0.0)
    msg.ranges.extend(np.where(scan.valid, scan.ranges, np.nan).astype(float).tolist())
    return msg


def frame_transform(parent: str, child: str, x: float, y: float, yaw: float, t: float):
    msg = FrameTransform(parent_frame_id=parent, child_frame_id=child)
    _stamp(msg, t)
    msg.translation.x, msg.translation.y = float(x), float(y)
    o = msg.rotation
    o.w, o.x, o.y, o.z = _yaw_quat(yaw)
    return msg


def pose_in_frame(x: float, y: float, yaw: float, t: float, frame: str) -> PoseInFrame:
    msg = PoseInFrame(frame_id=frame)
    _stamp(msg, t)
    _pose(msg.pose, x, y, 0.0, yaw=yaw)
    return msg


def point_cloud(xy: np.ndarray, z: float, t: float, frame: str) -> PointCloud:
    """Points (n, 2) at height ``z`` as float32 x, y, z."""
    msg = PointCloud(frame_id=frame, point_stride=12)
    _stamp(msg, t)
    _pose(msg.pose, 0.0, 0.0, 0.0)
    for i, name in enumerate("xyz"):
        msg.fields.add(name=name, offset=4 * i, type=PackedElementField.FLOAT32)
    pts = (
        np.column_stack([xy, np.full(len(xy), z)]).astype("<f4")
        if len(xy)
        else np.zeros((0, 3), "<f4")
    )
    msg.data = pts.tobytes()
    return msg


def scene_update() -> SceneUpdate:
    return SceneUpdate()


def entity(update: SceneUpdate, name: str, t: float, frame: str) -> SceneEntity:
    """An entity that replaces the one of the same ``name`` (what a topic shows is its latest)."""
    ent = update.entities.add(id=name, frame_id=frame)
    _stamp(ent, t)
    return ent


def line(ent: SceneEntity, xy, z: float, thickness: float, rgba) -> None:
    ln = ent.lines.add(type=0, thickness=thickness, scale_invariant=False)  # LINE_STRIP
    _pose(ln.pose, 0.0, 0.0, 0.0)
    for x, y in np.asarray(xy, dtype=float).reshape(-1, 2):
        ln.points.add(x=float(x), y=float(y), z=z)
    _color(ln.color, rgba)


def cylinder(ent: SceneEntity, centre, size, rgba, quat=None) -> None:
    cy = ent.cylinders.add(bottom_scale=1.0, top_scale=1.0)
    _pose(cy.pose, *centre, quat=quat)
    cy.size.x, cy.size.y, cy.size.z = (float(s) for s in size)
    _color(cy.color, rgba)


def cube(ent: SceneEntity, centre, quat, size, rgba) -> None:
    cu = ent.cubes.add()
    _pose(cu.pose, *centre, quat=quat)
    cu.size.x, cu.size.y, cu.size.z = (float(s) for s in size)
    _color(cu.color, rgba)


def sphere(ent: SceneEntity, centre, diameter: float, rgba) -> None:
    sp = ent.spheres.add()
    _pose(sp.pose, *centre)
    sp.size.x = sp.size.y = sp.size.z = float(diameter)
    _color(sp.color, rgba)


def arrow(ent: SceneEntity, start, velocity, seconds: float = 1.0) -> None:
    """The distance covered in ``seconds`` at ``velocity`` (m/s), from ``start``."""
    vx, vy = (float(v) for v in velocity)
    length = seconds * float(np.hypot(vx, vy))
    if length <= 1e-6:
        return
    ar = ent.arrows.add(
        shaft_length=0.8 * length, shaft_diameter=0.04, head_length=0.2 * length, head_diameter=0.12
    )
    _pose(ar.pose, *start, yaw=float(np.arctan2(vy, vx)))
    _color(ar.color, (0.95, 0.1, 0.75, 1.0))


def text(ent: SceneEntity, at, label: str) -> None:
    tx = ent.texts.add(billboard=True, font_size=14.0, scale_invariant=True, text=label)
    _pose(tx.pose, *at)
    _color(tx.color, (1.0, 1.0, 1.0, 1.0))


__all__ = [
    "arrow",
    "cube",
    "cylinder",
    "entity",
    "frame_transform",
    "laser_scan",
    "line",
    "point_cloud",
    "pose_in_frame",
    "scene_update",
    "sphere",
    "text",
]
