"""Small grids for the planner-core tests."""

import numpy as np


def lattice(xmin, xmax, ymin, ymax, res=1.0):
    xs = np.arange(xmin, xmax + 1e-9, res)
    ys = np.arange(ymin, ymax + 1e-9, res)
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def disc_with_obstacle(radius=6.0, res=1.0, obstacle=((2.5, 0.0), 1.6)):
    pts = lattice(-radius, radius, -radius, radius, res)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= radius]
    (ox, oy), orad = obstacle
    return pts[np.hypot(pts[:, 0] - ox, pts[:, 1] - oy) > orad]


def u_shape(res=1.0):
    """A 20 x 20 m square with a 3 m-thick U-shaped wall opening to the left (thicker than the
    2 m neighbour radius, so no step can hop over it); the goal sits inside the U."""
    pts = lattice(0, 19, 0, 19, res)
    x, y = pts[:, 0], pts[:, 1]
    arms = (x >= 5) & (x <= 14) & ((np.abs(y - 4) < 1.6) | (np.abs(y - 15) < 1.6))
    base = (np.abs(x - 13) < 1.6) & (y >= 4) & (y <= 15)
    wall = arms | base
    return pts[~wall]


def index_of(pts, xy):
    return int(np.argmin(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])))
