"""A Gymnasium environment over :class:`~ddm_mujoco.simulation.Simulation` (extra ``gym``).

    import gymnasium as gym
    import ddm_mujoco.gym_env  # registers the ids
    env = gym.make("ddm_mujoco/PaperDynamic-v0")
    obs, info = env.reset(seed=0)

Observation (``Box``, float32): the lidar ranges (m, ``lidar.range`` where a beam sees nothing or
is invalid), then the destination in the robot frame (dx, dy m), then the measured forward speed
(m/s) and yaw rate (rad/s). Action (``Box``): ``(v, omega)``, |v| <= the robot's speed V, |omega|
<= 2 rad/s, held for one planning period (0.25 s).

Reward per step: the route progress made (m: how much shorter the route still to go has become, so
a ``mapping`` route replanned from the robot counts too), minus ``COLLISION_PENALTY`` per new
collision, minus ``TIME_PENALTY``, plus ``SUCCESS_BONUS`` on arrival. ``terminated`` on arrival or
the first collision; ``truncated`` on the time limit or when stuck (no 0.5 m of progress for the
scenario's ``stuck_time``). ``reset(seed=s)`` is deterministic: the same seed gives the same episode
(for a family, ``s`` also draws the case). ``render_mode="rgb_array"`` renders a top-down view that
follows the robot (MuJoCo's offscreen renderer; set ``MUJOCO_GL``, e.g. ``egl``, before importing).
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ddm_mujoco.nav.kinematics import MAX_OMEGA
from ddm_mujoco.scenario import Scenario, builtin_names, builtin_path, load_scenario
from ddm_mujoco.simulation import Simulation

COLLISION_PENALTY = 10.0  # per new collision event
TIME_PENALTY = 0.01  # per step
SUCCESS_BONUS = 10.0
RENDER_SIZE = (480, 640)  # height, width of rgb_array frames
FOLLOW_DISTANCE = 20.0  # m, camera height above the robot


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.replace("_", "-").split("-"))


class NavigationEnv(gym.Env):
    """Reach a scenario's destination with (v, omega) commands from lidar, goal and odometry."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        scenario: str | Scenario = "paper-dynamic",
        family: str | None = None,
        render_mode: str | None = None,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.family = family
        if family is None:
            self._scenario = (
                load_scenario(builtin_path(scenario)) if isinstance(scenario, str) else scenario
            )
        else:
            from ddm_mujoco.bench.families import generate

            self._scenario = generate(family, 0)
        scenario = self._scenario
        beams = scenario.lidar_beams
        big = np.float32(1e3)
        low = np.concatenate([np.zeros(beams), [-big, -big, -10.0, -10.0]]).astype(np.float32)
        high = np.concatenate(
            [np.full(beams, scenario.lidar_range), [big, big, 10.0, 10.0]]
        ).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(
            np.array([-scenario.speed, -MAX_OMEGA], dtype=np.float32),
            np.array([scenario.speed, MAX_OMEGA], dtype=np.float32),
            dtype=np.float32,
        )
        self.sim: Simulation | None = None
        self._renderer = None
        self._last = None

    def _vector(self, obs) -> np.ndarray:
        scan = obs.scan
        ranges = np.where(scan.valid & scan.hit, scan.ranges, scan.max_range)
        x, y, yaw = obs.pose
        dx, dy = obs.destination[0] - x, obs.destination[1] - y
        c, s = np.cos(yaw), np.sin(yaw)
        goal = [c * dx + s * dy, -s * dx + c * dy]
        vec = np.concatenate([ranges, goal, obs.velocity]).astype(np.float32)
        return np.clip(vec, self.observation_space.low, self.observation_space.high)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (``seed`` makes it reproducible; for a family it also draws the
        case)."""
        super().reset(seed=seed)
        if seed is None:  # draw one from the environment's generator (seeded by an earlier reset)
            seed = int(self.np_random.integers(0, 2**31 - 1))
        if self.family is not None:
            from ddm_mujoco.bench.families import generate

            self._scenario = generate(self.family, seed)
        if self.sim is not None:
            self.sim.close()
        self.sim = Simulation(self._scenario, seed=seed)
        obs = self.sim.reset()
        self._left = obs.route.length - obs.s_robot
        self._collisions = 0
        self._last = self._vector(obs)
        return self._last, {"time": obs.time, "seed": seed}

    def step(self, action):
        """Drive ``action`` = (v, omega) for one planning period; Gymnasium's five-tuple."""
        if self.sim is None:
            raise RuntimeError("step() before reset()")
        v, w = np.clip(
            np.asarray(action, dtype=float), self.action_space.low, self.action_space.high
        )
        obs, info = self.sim.step((float(v), float(w)))
        reward = -TIME_PENALTY
        if obs is not None:  # progress: how much less route is left (a replanned route counts too)
            left = obs.route.length - obs.s_robot
            reward += self._left - left
            self._left = left
            self._last = self._vector(obs)
        new = info.collisions - self._collisions
        self._collisions = info.collisions
        reward -= COLLISION_PENALTY * new
        terminated = info.outcome == "success" or info.collisions > 0
        truncated = not terminated and info.outcome in ("timeout", "stuck")
        if info.outcome == "success":
            reward += SUCCESS_BONUS
        return (
            self._last,
            float(reward),
            terminated,
            truncated,
            {"time": info.time, "collisions": info.collisions, "outcome": info.outcome},
        )

    def render(self):
        """An RGB frame from above the robot (``render_mode='rgb_array'``), else None."""
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        import mujoco

        sim = self.sim
        if self._renderer is None:
            h, w = RENDER_SIZE
            sim.model.vis.global_.offwidth = max(sim.model.vis.global_.offwidth, w)
            sim.model.vis.global_.offheight = max(sim.model.vis.global_.offheight, h)
            self._renderer = mujoco.Renderer(sim.model, height=h, width=w)
            self._cam = mujoco.MjvCamera()
            self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            self._cam.elevation, self._cam.azimuth = -90.0, 90.0
            self._cam.distance = FOLLOW_DISTANCE
        x, y, _ = sim.physics.pose()
        self._cam.lookat[:] = [x, y, 0.0]
        self._renderer.update_scene(sim.physics.data, camera=self._cam)
        return self._renderer.render()

    def close(self):
        """Release the renderer and the simulation."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self.sim is not None:
            self.sim.close()


def env_ids() -> dict[str, dict]:
    """Registered id -> keyword arguments: every built-in scenario and every family."""
    from ddm_mujoco.bench.families import FAMILIES

    ids = {f"ddm_mujoco/{_camel(n)}-v0": {"scenario": n} for n in builtin_names()}
    ids.update({f"ddm_mujoco/{_camel(f)}-v0": {"family": f} for f in FAMILIES})
    return ids


def register_envs() -> None:
    """Register :func:`env_ids` with Gymnasium (idempotent)."""
    for env_id, kwargs in env_ids().items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=NavigationEnv, kwargs=kwargs)


register_envs()
