"""An episode as an MCAP file that Foxglove opens without configuration.

Every message uses one of Foxglove's well-known protobuf schemas (``foxglove_schemas_protobuf``),
written with the ``mcap`` library (``mcap_protobuf`` registers the schemas); the planner's status is
a JSON message with a JSON schema. Times are simulation time (0 at the start). Everything is in the
``world`` frame except what the transform ``world -> base_link`` places on the robot.

==================  ==============================  ================================================
topic               schema                          what
==================  ==============================  ================================================
``/world``          ``foxglove.SceneUpdate``        walls and static obstacles, once
``/tf``             ``foxglove.FrameTransform``     ``world -> base_link``, every trajectory sample
``/robot/pose``     ``foxglove.PoseInFrame``        the pose of ``trajectory.csv``, every sample
``/scan``           ``foxglove.LaserScan``          the scan the planner was given, every cycle
``/planner/route``  ``foxglove.SceneUpdate``        the global route (again when replanned)
``/planner/plan``   ``foxglove.SceneUpdate``        the local path (red) and local goal (green)
``/planner/grid``   ``foxglove.PointCloud``         the local grid's points
``/tracks``         ``foxglove.SceneUpdate``        tracked obstacles: disc, velocity, predictions
``/planner/status`` JSON                            time, plan_ms, command, grid points, mode, note
``/truth/movers``   ``foxglove.SceneUpdate``        the moving obstacles' true discs (an oracle:
                                                    ground truth for inspection, never perceived)
==================  ==============================  ================================================

The file is closed (index and footer written) when the episode ends, is stopped or crashes; a
killed process leaves the chunks written so far, which ``mcap recover`` reads back.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np

from ddm_mujoco.output.overlays import CYAN, GREEN, MAGENTA, ORANGE, PREDICTION_STEPS, RED
from ddm_mujoco.output.watcher import Watcher, WatcherError

WORLD, BASE = "world", "base_link"
GREY = (0.55, 0.55, 0.6, 1.0)
MOVER = (0.85, 0.3, 0.2, 0.8)
STATUS_SCHEMA = {
    "type": "object",
    "title": "ddm_mujoco.PlannerStatus",
    "properties": {
        "time": {"type": "number", "description": "s, simulation time of the cycle"},
        "plan_ms": {"type": "number", "description": "ms the planner took"},
        "v": {"type": "number", "description": "m/s commanded"},
        "omega": {"type": "number", "description": "rad/s commanded"},
        "grid_points": {"type": "integer"},
        "tracks": {"type": "integer", "description": "tracked obstacles"},
        "moving_tracks": {"type": "integer"},
        "failed": {"type": "boolean"},
        "mode": {"type": "string"},
        "note": {"type": "string"},
    },
}
CHUNK = 256 * 1024  # bytes: a killed run loses at most this much of the log


def _ns(t: float) -> int:
    return round(t * 1e9)


class McapLog(Watcher):
    """Write the episode to ``path`` (``.mcap``) as it runs."""

    def __init__(self, path):
        self.path = Path(path)
        self._writer = None
        self._channels: dict[str, int] = {}
        self._route = None
        self._pb = None
        self._tf = self._pose = self._movers = None
        self.messages = 0

    # -- file ---------------------------------------------------------------------------------
    def start(self, sim) -> None:
        """Open the file, register the schemas and write the world (walls, static obstacles)
        once."""
        from mcap.writer import CompressionType
        from mcap.writer import Writer as McapWriter

        from ddm_mujoco.output import _foxglove as pb

        self._pb = pb
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")  # closed in close()
        except OSError as e:
            raise WatcherError(f"--log {self.path}: cannot write it: {e}") from e
        w = self._writer = McapWriter(
            self._file, chunk_size=CHUNK, compression=CompressionType.ZSTD
        )
        w.start(profile="", library="ddm-mujoco")
        sc = sim.scenario
        w.add_metadata(
            "episode",
            {
                "scenario": sc.name,
                "planner": sim.planner_name,
                "seed": str(sim.seed),
                "source": str(sc.source or ""),
            },
        )
        self._put("/world", self._world(sim), 0.0)
        self._maybe_route(sim, 0.0)
        self._tf = pb.frame_transform(WORLD, BASE, 0.0, 0.0, 0.0, 0.0)
        self._pose = pb.pose_in_frame(0.0, 0.0, 0.0, 0.0, WORLD)
        info = sim.info
        if len(info.mover_geoms):  # the true movers' discs, moved at every sample
            self._movers = pb.scene_update()
            ent = pb.entity(self._movers, "movers", 0.0, WORLD)
            for r in sim.model.geom_size[info.mover_geoms, 0]:
                pb.cylinder(ent, (0.0, 0.0, 0.75), (2 * r, 2 * r, 1.5), MOVER)

    def close(self) -> None:
        """Write the index and footer and close the file (safe to call twice)."""
        if self._writer is not None:
            try:
                self._writer.finish()
            finally:
                self._file.close()
                self._writer = None

    def _channel(self, topic: str, message) -> int:
        ch = self._channels.get(topic)
        if ch is None:
            w = self._writer
            if isinstance(message, dict):
                schema = w.register_schema(
                    "ddm_mujoco.PlannerStatus", "jsonschema", json.dumps(STATUS_SCHEMA).encode()
                )
                ch = w.register_channel(topic, "json", schema)
            else:
                from mcap_protobuf.schema import register_schema

                ch = w.register_channel(topic, "protobuf", register_schema(w, type(message)))
            self._channels[topic] = ch
        return ch

    def _put(self, topic: str, message, t: float) -> None:
        data = (
            json.dumps(message).encode()
            if isinstance(message, dict)
            else message.SerializeToString()
        )
        ns = _ns(t)
        self._writer.add_message(
            self._channel(topic, message), log_time=ns, data=data, publish_time=ns
        )
        self.messages += 1

    # -- hooks ----------------------------------------------------------------------------------
    def cycle(self, sim, obs, plan, command, plan_ms) -> None:
        """Write the cycle's scan, route, plan, grid, tracks and the planner's status."""
        pb, t = self._pb, obs.time
        self._put("/scan", pb.laser_scan(obs.scan, t, WORLD), t)
        self._maybe_route(sim, t)
        self._put("/planner/plan", self._plan(plan, t), t)
        grid = np.asarray(plan.grid, dtype=float).reshape(-1, 2)
        self._put("/planner/grid", pb.point_cloud(grid, 0.05, t, WORLD), t)
        self._put("/tracks", self._tracks(obs.tracks, t), t)
        self._put(
            "/planner/status",
            {
                "time": t,
                "plan_ms": float(plan_ms),
                "v": command[0],
                "omega": command[1],
                "grid_points": len(grid),
                "tracks": len(obs.tracks),
                "moving_tracks": sum(1 for tr in obs.tracks if tr.moving),
                "failed": bool(plan.failed),
                "mode": plan.mode.value,
                "note": plan.note,
            },
            t,
        )

    def sample(self, sim, time, pose) -> None:
        """Write the robot's transform and pose and the movers' true discs at this sample."""
        # The messages of a sample are built in start() and refilled here (one every 0.05 s).
        x, y, yaw = pose
        ns = _ns(time)
        qw, qz = float(np.cos(yaw / 2)), float(np.sin(yaw / 2))
        tf, p = self._tf, self._pose
        tf.timestamp.FromNanoseconds(ns)
        tf.translation.x, tf.translation.y = x, y
        tf.rotation.w, tf.rotation.z = qw, qz
        self._put("/tf", tf, time)
        p.timestamp.FromNanoseconds(ns)
        p.pose.position.x, p.pose.position.y = x, y
        p.pose.orientation.w, p.pose.orientation.z = qw, qz
        self._put("/robot/pose", p, time)
        if self._movers is not None:
            ent = self._movers.entities[0]
            ent.timestamp.FromNanoseconds(ns)
            for cyl, (mx, my) in zip(ent.cylinders, sim.physics.mover_positions(), strict=True):
                cyl.pose.position.x, cyl.pose.position.y = mx, my
            self._put("/truth/movers", self._movers, time)

    # -- messages -------------------------------------------------------------------------------
    def _maybe_route(self, sim, t: float) -> None:
        route = sim.route
        if route is self._route:
            return
        self._route = route
        pb = self._pb
        upd = pb.scene_update()
        pb.line(pb.entity(upd, "route", t, WORLD), route.points, 0.02, 0.04, ORANGE)
        self._put("/planner/route", upd, t)

    def _plan(self, plan, t: float):
        pb = self._pb
        upd = pb.scene_update()
        ent = pb.entity(upd, "plan", t, WORLD)
        path = np.asarray(plan.path, dtype=float).reshape(-1, 2)
        if len(path) > 1:
            pb.line(ent, path, 0.05, 0.04, RED)
        if plan.goal is not None:
            pb.sphere(ent, (plan.goal[0], plan.goal[1], 0.1), 0.3, GREEN)
        return upd

    def _tracks(self, tracks, t: float):
        pb = self._pb
        upd = pb.scene_update()
        ent = pb.entity(upd, "tracks", t, WORLD)
        for tr in tracks:
            x, y = tr.position
            d = 2 * tr.radius
            pb.cylinder(ent, (x, y, 0.05), (d, d, 0.1), MAGENTA if tr.moving else GREY)
            pb.text(ent, (x, y, 0.4), f"{tr.id}")
            if tr.moving:
                pb.arrow(ent, (x, y, 0.12), tr.velocity)
                for tau, alpha in PREDICTION_STEPS:
                    px, py = tr.predict(tau, turn=True)[0]
                    pb.cylinder(ent, (px, py, 0.02), (d, d, 0.04), (*MAGENTA[:3], alpha))
        return upd

    def _world(self, sim):
        """Walls and static obstacles from the compiled model (their boxes and cylinders)."""
        pb, model, info = self._pb, sim.model, sim.info
        data = sim.physics.data
        upd = pb.scene_update()
        ent = pb.entity(upd, "world", 0.0, WORLD)
        quat = np.zeros(4)
        for g in (*info.wall_geoms, *info.static_geoms):
            mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
            pos, size, typ = data.geom_xpos[g], model.geom_size[g], model.geom_type[g]
            if typ == mujoco.mjtGeom.mjGEOM_BOX:
                pb.cube(ent, pos, quat, 2 * size, GREY)
            elif typ == mujoco.mjtGeom.mjGEOM_CYLINDER:
                pb.cylinder(ent, pos, (2 * size[0], 2 * size[0], 2 * size[1]), GREY, quat)
        pb.cylinder(ent, (*sim.destination, 0.01), (0.3, 0.3, 0.02), (*CYAN[:3], 0.8))
        return upd
