"""One physics step of the world: obstacle scripts move the mocap bodies, ``mj_step`` integrates,
the contact monitor records. The robot moves only through its wheel actuators."""

from __future__ import annotations

import mujoco
import numpy as np

from ddm_mujoco.world.build import WorldInfo
from ddm_mujoco.world.contacts import ContactMonitor
from ddm_mujoco.world.crowd import CrowdConfig, RobotState
from ddm_mujoco.world.lidar import Scan, disable_sensors_between_scans, take_scan
from ddm_mujoco.world.obstacles import MotionScripts

CLEARANCE_TOL = 0.02  # m: the reported minimum clearance is exact to this
NEAR_MOVER = 0.3  # m: time spent closer than this to a moving obstacle is counted
DISCOMFORT = 0.2  # m, surface to surface: CrowdNav's discomfort distance
CONTACT_SLACK = 0.01  # m added to the robot's reach before the contact monitor may be skipped


class Physics:
    """The MuJoCo model and data of one episode, stepped in batches with the obstacles' motion."""

    def __init__(
        self,
        model: mujoco.MjModel,
        info: WorldInfo,
        rng: np.random.Generator,
        *,
        lidar_every_step: bool = False,
        crowd: CrowdConfig | None = None,
    ):
        """``crowd``: how the people among the moving obstacles react (default: CrowdNav's)."""
        self.model = model
        self.info = info
        self.data = mujoco.MjData(model)
        if not lidar_every_step:
            disable_sensors_between_scans(model)
        self.scripts = MotionScripts(
            list(info.moving),
            info.wall_boxes,
            info.bounds,
            rng,
            static_discs=info.static_discs,
            crowd_config=crowd or CrowdConfig(),
        )
        # A visible robot is seen by the people as a disc of its planning radius.
        self._seen = self.scripts.crowd is not None and self.scripts.crowd_config.visible
        self.monitor = ContactMonitor(model, info)
        self._mocap = info.mover_mocap
        # Views into MjData written/read every step (a slice when the movers' mocap ids are
        # consecutive, as the builder makes them: basic indexing costs a fraction of fancy
        # indexing).
        k = self._mocap.size
        m0 = int(self._mocap[0]) if k else 0
        consecutive = k and np.array_equal(self._mocap, np.arange(m0, m0 + k))
        self._mocap_xy = self.data.mocap_pos[m0 : m0 + k, :2] if consecutive else None
        self._qadr = model.jnt_qposadr[model.body_jntadr[info.robot_body]]
        self._dadr = model.jnt_dofadr[model.body_jntadr[info.robot_body]]
        # Clearance is exact but need not be recomputed while nothing can have come closer than
        # the minimum so far: robot and obstacles close in at most `_closing` m/s.
        speeds = [o.max_speed for o in info.moving]
        wheel_top = info.max_wheel_speed * info.wheel_radius
        self._closing = 1.05 * (wheel_top + (max(speeds) if speeds else 0.0))
        self._clear_last = -np.inf
        self._clear_at = -np.inf
        mujoco.mj_forward(model, self.data)
        # How far from its base centre a robot geom can touch anything (its geoms' bounding
        # spheres and contact margins, plus the obstacles' margins): while every obstacle surface
        # is farther than this, MuJoCo makes no robot-obstacle contact and the monitor is skipped.
        g = info.robot_geoms
        d = self.data
        base = d.xpos[info.robot_body, :2]
        reach = (
            float(
                np.max(
                    np.hypot(*(d.geom_xpos[g, :2] - base).T)
                    + model.geom_rbound[g]
                    + model.geom_margin[g]
                )
            )
            + float(model.geom_margin.max())
            + CONTACT_SLACK
        )
        self._contact_clearance = reach - info.robot_radius  # m of clearance below which to look
        # The same for moving obstacles alone: their least clearance and the time spent near them.
        self._mover_last = -np.inf
        self._mover_at = -np.inf
        self.min_mover_clearance = np.inf
        self.time_near_movers = 0.0  # s closer than NEAR_MOVER to a moving obstacle
        self.discomfort_time = 0.0  # s closer than DISCOMFORT to a moving obstacle

    @property
    def time(self) -> float:
        """s of simulated time."""
        return float(self.data.time)

    def pose(self) -> tuple[float, float, float]:
        """Robot base x (m), y (m), yaw (rad)."""
        q = self.data.qpos[self._qadr : self._qadr + 7]
        w, x, y, z = q[3:7]
        yaw = float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        return float(q[0]), float(q[1]), yaw

    def body_velocity(self) -> tuple[float, float, float]:
        """Forward speed (m/s), lateral speed (m/s) and yaw rate (rad/s) in the robot frame."""
        v = self.data.qvel[self._dadr : self._dadr + 6]
        _, _, yaw = self.pose()
        c, s = np.cos(yaw), np.sin(yaw)
        return float(c * v[0] + s * v[1]), float(-s * v[0] + c * v[1]), float(v[5])

    def tilt(self) -> float:
        """Angle (rad) between the robot's up axis and the world's."""
        q = self.data.qpos[self._qadr + 3 : self._qadr + 7]
        x, y = q[1], q[2]
        up_z = 1 - 2 * (x * x + y * y)
        return float(np.arccos(np.clip(up_z, -1, 1)))

    def set_wheels(self, left: float, right: float) -> None:
        """Wheel angular velocity commands, rad/s (clipped to the actuators' range)."""
        lim = self.info.max_wheel_speed
        self.data.ctrl[self.info.left_motor] = float(np.clip(left, -lim, lim))
        self.data.ctrl[self.info.right_motor] = float(np.clip(right, -lim, lim))

    def set_unicycle(self, v: float, omega: float) -> None:
        """(v m/s, omega rad/s) -> wheel speeds from the model's wheel radius and track width."""
        r, b = self.info.wheel_radius, self.info.track_width
        self.set_wheels((v - omega * b / 2) / r, (v + omega * b / 2) / r)

    def mover_positions(self) -> np.ndarray:
        """(K, 2) the moving obstacles' true centres (ground truth, for metrics)."""
        return self.scripts.pos

    def step(self, n: int = 1) -> None:
        """``n`` physics steps. The obstacle scripts' positions for all of them come first (one
        array operation where they go straight on), then ``mj_step`` runs with the mocap bodies
        set before each; the contact monitor looks at the steps where a contact is possible (the
        exact clearance now, less what robot and obstacles can close in since, is within the
        robot's reach); the clearance metrics are kept afterwards from every step's positions,
        with the same values as step by step."""
        m, d = self.model, self.data
        dt = m.opt.timestep
        movers = self._mocap.size > 0
        q = self._qadr
        # A lower bound on the clearance during these steps, less the closing: the metrics' running
        # bound where it already keeps every step clear of a contact, else the exact clearance now.
        t0, closing, reach = d.time, self._closing, self._contact_clearance
        c0 = self._clear_last - closing * (t0 - self._clear_at)
        if c0 - closing * n * dt <= reach:
            c0 = self.monitor.clearance(d.qpos[q : q + 2], self.scripts.pos if movers else ())
        robot = None
        if self._seen:
            robot = RobotState(
                d.qpos[q : q + 2].copy(),
                d.qvel[self._dadr : self._dadr + 2].copy(),
                self.info.planning_radius,
            )
        P = self.scripts.advance(dt, n, robot) if movers else None
        xy, ts = np.empty((n, 2)), np.empty(n)
        mon, mocap, view, step = self.monitor, self._mocap, self._mocap_xy, mujoco.mj_step
        robot_xy = d.qpos[q : q + 2]
        active = mon.active  # changes only inside mon.update
        for j in range(n):
            if movers:
                if view is not None:
                    view[...] = P[j]
                else:
                    d.mocap_pos[mocap, :2] = P[j]
            step(m, d)
            t = d.time
            ts[j] = t
            xy[j] = robot_xy
            if active or c0 - closing * (t - t0) <= reach:
                mon.update(d)
                active = mon.active
        self._keep_clearance(xy, ts, P, dt)

    def _keep_clearance(
        self, xy: np.ndarray, ts: np.ndarray, P: np.ndarray | None, dt: float
    ) -> None:
        """The minimum clearance and the time near movers over steps at ``ts`` (robot at ``xy``,
        movers at ``P``): each step's clearance is the exact one wherever it could be below the
        least so far (within CLEARANCE_TOL) or below NEAR_MOVER (the only values the metrics keep),
        decided step by step from the last exact value, as the robot and obstacles close in at
        most at ``_closing``; the values come from one array operation over all steps."""
        mon, closing = self.monitor, self._closing
        # The bounds only fall within the batch until a value is computed: when neither could
        # call for one at the last step, no step needs one.
        t_end = float(ts[-1]) if len(ts) else 0.0
        need = (
            self._clear_last - closing * (t_end - self._clear_at)
            < mon.min_clearance - CLEARANCE_TOL
        )
        near = movers = None
        if P is not None and (
            self._mover_last - closing * (t_end - self._mover_at)
            < max(self.min_mover_clearance, NEAR_MOVER)
        ):
            movers = mon.mover_clearances(xy, P)
            near = movers.tolist()
        if not need and near is None:
            return
        if need:  # mon.clearances(xy, P), with the movers' part computed once
            clear = mon.static_clearances(xy)
            if P is not None:
                clear = np.minimum(clear, mon.mover_clearances(xy, P) if movers is None else movers)
            clear = clear.tolist()
        else:
            clear = [np.inf] * len(ts)
        for j, (t, c) in enumerate(zip(ts.tolist(), clear, strict=True)):
            if (
                need
                and self._clear_last - closing * (t - self._clear_at)
                < mon.min_clearance - CLEARANCE_TOL
            ):
                if c < mon.min_clearance:
                    mon.min_clearance, mon.min_clearance_time = c, t
                self._clear_last, self._clear_at = c, t
            if near is not None and (
                self._mover_last - closing * (t - self._mover_at)
                < max(self.min_mover_clearance, NEAR_MOVER)
            ):
                dm = near[j]
                self._mover_last, self._mover_at = dm, t
                self.min_mover_clearance = min(self.min_mover_clearance, dm)
                if dm < NEAR_MOVER:
                    self.time_near_movers += dt
                    if dm < DISCOMFORT:
                        self.discomfort_time += dt

    def scan(self) -> Scan:
        """A lidar scan now."""
        return take_scan(self.model, self.data, self.info)
