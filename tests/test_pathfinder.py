"""Path Finder (Table I): reaches goals around obstacles, fails clearly when it cannot."""

import numpy as np
import pytest
from helpers import disc_with_obstacle, index_of, lattice, u_shape

from ddm_mujoco.diffusion import diffusion_coordinates
from ddm_mujoco.pathfinder import PathNotFoundError, find_path, greedy_path


def _steps_ok(pts, path, radius):
    seg = np.hypot(*np.diff(pts[path], axis=0).T)
    return np.all(seg <= radius + 1e-9) and len(set(path)) == len(path)


def test_path_goes_around_a_disc_obstacle():
    pts = disc_with_obstacle(radius=10.0, obstacle=((3.0, 0.0), 2.5))
    s, g = index_of(pts, (0, 0)), index_of(pts, (7, 0))
    H = diffusion_coordinates(pts, sigma=1.0)
    path = greedy_path(pts, H, s, g, radius=2.0)
    assert path[0] == s and path[-1] == g
    assert _steps_ok(pts, path, 2.0)
    assert np.all(np.hypot(pts[path, 0] - 3.0, pts[path, 1]) > 2.5)


def test_path_leaves_and_enters_a_u():
    pts = u_shape()
    s = index_of(pts, (18, 9.5))  # outside, behind the closed side of the U
    g = index_of(pts, (8, 9.5))  # inside the U
    H = diffusion_coordinates(pts, sigma=1.0)
    path = greedy_path(pts, H, s, g, radius=2.0)
    assert path[-1] == g and _steps_ok(pts, path, 2.0)
    xy = pts[path]
    # It must go round the U through its open (left) side, never through the wall.
    assert xy[:, 0].min() < 5.0


def test_disconnected_start_and_goal_fail_clearly_without_hanging():
    pts = np.vstack([lattice(0, 5, 0, 5), lattice(12, 17, 0, 5)])
    s, g = index_of(pts, (0, 0)), index_of(pts, (17, 5))
    H = diffusion_coordinates(pts, sigma=1.0)
    res = find_path(pts, H, s, g, radius=2.0)
    assert not res.success and "dead end" in res.reason
    assert len(res.path) <= 36 and res.path[0] == s
    with pytest.raises(PathNotFoundError) as err:
        greedy_path(pts, H, s, g, radius=2.0)
    assert err.value.path == res.path


def test_start_equals_goal():
    pts = lattice(0, 3, 0, 3)
    H = diffusion_coordinates(pts, sigma=1.0)
    assert greedy_path(pts, H, 5, 5) == [5]


@pytest.mark.parametrize("start,goal", [(-1, 0), (0, 99), (2.0, 1)])
def test_index_out_of_range(start, goal):
    pts = lattice(0, 3, 0, 3)
    H = diffusion_coordinates(pts, sigma=1.0)
    with pytest.raises(ValueError, match="index"):
        greedy_path(pts, H, start, goal)


def test_h_shape_mismatch():
    pts = lattice(0, 3, 0, 3)
    with pytest.raises(ValueError, match="one row per point"):
        greedy_path(pts, np.zeros((3, 2)), 0, 1)
