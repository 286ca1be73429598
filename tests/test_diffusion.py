"""Identities of the diffusion maps and agreement of the fast path with the plain dense method."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from helpers import disc_with_obstacle, lattice, u_shape
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import cdist

from ddm_mujoco.core import banded, diffusion, lanczos
from ddm_mujoco.core.diffusion import diffusion_coordinates, diffusion_map
from ddm_mujoco.core.kernel import dense_kernel, kernel_pairs, pairs_within, sparse_kernel


def matrix_power_distances(points, sigma, t):
    """sum_k (P^t_ik - P^t_jk)^2 / d_k straight from matrix powers (no eigenvectors)."""
    K = dense_kernel(points, sigma)
    d = K.sum(axis=1)
    P = K / d[:, None]
    Pt = np.linalg.matrix_power(P, t)
    return cdist(Pt / np.sqrt(d)[None, :], Pt / np.sqrt(d)[None, :], "sqeuclidean")


@pytest.mark.parametrize("t", [1, 2, 7, 30])
def test_row_distances_equal_diffusion_distance_with_full_rank(t):
    pts = disc_with_obstacle(radius=4.0)
    H = diffusion_coordinates(pts, sigma=1.0, t=t, r=len(pts), method="dense")
    assert H.shape == (len(pts), len(pts))
    got = cdist(H, H, "sqeuclidean")
    want = matrix_power_distances(pts, 1.0, t)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * want.max())


def test_identity_on_a_u_shaped_grid_with_odd_power():
    pts = u_shape()[::2]
    t = 9  # odd: negative eigenvalues must keep their sign
    H = diffusion_coordinates(pts, sigma=2.0, t=t, r=len(pts), method="dense")
    got = cdist(H, H, "sqeuclidean")
    want = matrix_power_distances(pts, 2.0, t)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * want.max())


def test_right_eigenvectors_of_p():
    pts = disc_with_obstacle(radius=4.0)
    m = diffusion_map(pts, sigma=1.0, t=1, method="dense")
    K = dense_kernel(pts, 1.0)
    P = K / K.sum(axis=1)[:, None]
    V = m.H / m.eigenvalues[None, :]
    np.testing.assert_allclose(P @ V, V * m.eigenvalues[None, :], atol=1e-12)
    assert m.eigenvalues[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(m.eigenvalues) <= 1e-15)


def test_defaults_follow_the_paper():
    pts = disc_with_obstacle(radius=6.0)
    n = len(pts)
    m = diffusion_map(pts, sigma=1.0, method="dense")
    assert m.t == n // 2
    assert m.r == int(0.1 * n)
    assert m.H.shape == (n, int(0.1 * n))


@pytest.mark.parametrize(
    "points,sigma",
    [
        (disc_with_obstacle(radius=10.0, res=1.0), 1.0),  # the paper's setting, n ~ 300
        (disc_with_obstacle(radius=6.0, res=0.5), 0.25),  # band wide for n, banded all the same
        (disc_with_obstacle(radius=9.0, res=0.5), 0.25),  # sparse LU path (n > DENSE_LIMIT)
        (u_shape(0.5), 0.25),
        (lattice(0, 30, 0, 2, 1.0), 1.0),  # a thin corridor
    ],
)
def test_fast_matches_dense_to_1e_9(points, sigma):
    fast = diffusion_map(points, sigma=sigma)
    dense = diffusion_map(points, sigma=sigma, method="dense")
    assert fast.H.shape[1] <= dense.H.shape[1]
    Df = cdist(fast.H, fast.H, "sqeuclidean")
    Dd = cdist(dense.H, dense.H, "sqeuclidean")
    assert np.abs(Df - Dd).max() <= 1e-9 * Dd.max()


def test_every_fast_solver_is_exercised_and_matches_dense(monkeypatch):
    """The grids reach the shifted solver banded row by row (a large disc), banded column by column
    (a strip 100 m long and 4 points high: row by row its band would be all of n, column by
    column it is a few columns) and as a sparse LU (a square of 0.4 m spacing under a kernel that
    reaches 5.5 m: wide either way, n > DENSE_LIMIT); each gives the dense method's distances."""
    seen = []
    real = diffusion._ShiftedSolver.from_points

    def spy(pts, *args):
        solver, d = real(pts, *args)
        if solver._band is None:
            seen.append("lu")
        else:
            by_x = np.array_equal(solver.order, np.lexsort((pts[:, 1], pts[:, 0])))
            seen.append(f"banded by {'x' if by_x else 'y'}, band {solver._band.shape[0] - 1}")
        return solver, d

    monkeypatch.setattr(diffusion._ShiftedSolver, "from_points", spy)
    grids = [
        (disc_with_obstacle(radius=9.0, res=0.5), 0.25),
        (lattice(0, 99.5, 0, 1.5, 0.5), 0.25),
        (lattice(0, 9.6, 0, 9.6, 0.4), 1.0),
    ]
    for pts, sigma in grids:
        fast = diffusion_coordinates(pts, sigma=sigma)
        dense = diffusion_coordinates(pts, sigma=sigma, method="dense")
        Df, Dd = cdist(fast, fast, "sqeuclidean"), cdist(dense, dense, "sqeuclidean")
        assert np.abs(Df - Dd).max() <= 1e-9 * Dd.max()
    assert seen[0].startswith("banded by y") and seen[2] == "lu"
    # 4 points a column, the kernel reaching 5.5 columns: at most 6 columns of 4 points ahead.
    assert seen[1].startswith("banded by x") and int(seen[1].split()[-1]) <= 24


@pytest.mark.parametrize("alpha", [0.0, 0.5])
def test_the_band_assembled_from_pairs_is_the_truncated_kernels_shifted_matrix(alpha):
    """Solves with the banded factor assembled from the kernel's pairs are solves with
    ``shift I - P'`` of the truncated sparse kernel (density-normalised with ``alpha``)."""
    pts = disc_with_obstacle(radius=6.0, res=0.5)
    n, sigma, shift = len(pts), 0.25, 1.0 + 2.0 / len(pts)
    solver, d = diffusion._ShiftedSolver.from_points(pts, sigma, shift, alpha)
    assert solver._band is not None
    K = sparse_kernel(pts, sigma)
    q = sp.diags(np.asarray(K.sum(axis=1)).ravel() ** -alpha)
    K = q @ K @ q
    d_want = np.asarray(K.sum(axis=1)).ravel()
    np.testing.assert_allclose(d, d_want, rtol=1e-13)
    isd = sp.diags(1.0 / np.sqrt(d_want))
    Pp = (isd @ K @ isd).toarray()
    B = np.random.default_rng(0).standard_normal((n, 4))
    X = solver(B)
    np.testing.assert_allclose(shift * X - Pp @ X, B, atol=1e-11 * np.abs(B).max())


def test_kept_eigenpairs_have_the_residuals_the_iteration_promised():
    """Every kept pair of the fast method is an eigenpair of P' (of the truncated kernel it
    factors) to ``RESIDUAL_TOL`` weighted by ``lambda^t / lambda_2^t``: the residual the Lanczos
    relation bounds without a product with P' is the true one or larger."""
    pts = disc_with_obstacle(radius=10.0, res=1.0)
    n = len(pts)
    t = n // 2
    lam, S, d = diffusion._krylov_eigenpairs(pts, 1.0, t, n // 10)
    K = sparse_kernel(pts, 1.0).toarray()
    Pp = K / np.sqrt(np.outer(d, d))
    res = np.linalg.norm(Pp @ S - S * lam[None, :], axis=0)
    weight = np.minimum(np.abs(lam) ** t / lam[1] ** t, 1.0)
    assert lam.size >= 10
    assert np.all(res * weight <= diffusion.RESIDUAL_TOL)
    np.testing.assert_allclose(S.T @ S, np.eye(lam.size), atol=1e-12)


def test_a_grid_with_a_tiny_island_exhausts_its_krylov_space_and_stays_exact():
    """Three points far from a disc: their part of the Krylov space is used up within a block and
    the next block loses directions (so does the first: the start block holds P''s top
    eigenvector); the residual bound counts what was dropped and the distances are still the
    dense method's, the island far from the disc."""
    island = [[40.0, 0.0], [41.0, 0.0], [40.0, 1.0]]
    pts = np.vstack([disc_with_obstacle(radius=8.0), island])
    assert len(pts) > diffusion.SMALL_LIMIT
    fast = diffusion_coordinates(pts, sigma=1.0)
    dense = diffusion_coordinates(pts, sigma=1.0, method="dense")
    Df, Dd = cdist(fast, fast, "sqeuclidean"), cdist(dense, dense, "sqeuclidean")
    assert np.abs(Df - Dd).max() <= 1e-9 * Dd.max()
    assert Df[-3:, :-3].min() > 10 * Df[:-3, :-3].max()


def test_the_compiled_steps_and_the_python_step_find_the_same_eigenpairs(monkeypatch):
    """The Lanczos steps compiled in one call (``lanczos.grow``, the four-column band solve, the
    start block's invariant direction continued inside it) and the step written out in Python
    (``_step``, as the sparse LU takes it, solves by ``dpbtrs``) find the same eigenpairs: the
    eigenvalues to rounding, the eigenvectors to the tolerance by their weight ``lambda^t /
    lambda_2^t``, also on a grid with an island that exhausts its part of the Krylov space."""
    island = [[40.0, 0.0], [41.0, 0.0], [40.0, 1.0]]
    for pts in (disc_with_obstacle(radius=9.0), np.vstack([disc_with_obstacle(8.0), island])):
        n = len(pts)
        lam, S, d = diffusion._krylov_eigenpairs(pts, 1.0, n // 2, n // 10)
        monkeypatch.setattr(diffusion._ShiftedSolver, "band", property(lambda self: None))
        lam2, S2, d2 = diffusion._krylov_eigenpairs(pts, 1.0, n // 2, n // 10)
        monkeypatch.undo()
        np.testing.assert_array_equal(d, d2)
        np.testing.assert_allclose(lam2, lam, rtol=0, atol=1e-13)
        weight = np.minimum(np.abs(lam) ** (n // 2) / lam[1] ** (n // 2), 1.0)
        signs = np.sign(np.sum(S * S2, axis=0))
        np.testing.assert_allclose(S2 * signs * weight, S * weight, rtol=0, atol=1e-9)


def test_fresh_directions_are_fixed_and_spread_evenly():
    """The directions that continue an invariant one are the same on every call for a column,
    differ between columns and fill [-1, 1) evenly (mean ~0, variance ~1/3)."""
    a, b = lanczos.fresh(20_000, 3), lanczos.fresh(20_000, 4)
    np.testing.assert_array_equal(a, lanczos.fresh(20_000, 3))
    assert a.min() >= -1.0 and a.max() < 1.0
    assert abs(a.mean()) < 0.02 and abs(a.var() - 1.0 / 3.0) < 0.01
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.03
    assert np.histogram(a, bins=10, range=(-1, 1))[0].min() > 1800


def test_the_next_check_goes_where_the_residuals_meet_the_tolerance():
    """Residuals that fall geometrically with the basis size: the next Rayleigh-Ritz check is
    placed (in whole blocks) where the rate between the last two checks, after the first check
    the rate guessed, brings the largest residual to the tolerance."""
    tol, b = diffusion.RESIDUAL_TOL, 4
    # after the first check at 32 columns: 1e-5 falls by RATE_GUESS per column
    need = np.log(tol / 1e-5) / diffusion.RATE_GUESS
    assert diffusion._next_check(32, 1e-5, None, b) == 32 + b * int(np.ceil(need / b))
    # a decade per 4 columns measured between 32 and 36: from 1e-6 at 36, four more decades
    assert diffusion._next_check(36, 1e-6, (32, 1e-5), b) == 36 + 16
    # residuals that did not fall, or already below the tolerance: one block on
    assert diffusion._next_check(36, 1e-5, (32, 1e-5), b) == 40
    assert diffusion._next_check(36, tol / 2, (32, 1e-5), b) == 40


def test_disconnected_grid_keeps_components_apart():
    a = lattice(0, 4, 0, 4)
    b = lattice(20, 24, 0, 4)
    pts = np.vstack([a, b])
    for method in ("fast", "dense"):
        H = diffusion_coordinates(pts, sigma=1.0, method=method)
        D = cdist(H, H, "sqeuclidean")
        within = D[: len(a), : len(a)].max()
        across = D[: len(a), len(a) :].min()
        assert across > 10 * within


def test_sparse_kernel_matches_dense_where_kept():
    pts = disc_with_obstacle(radius=5.0)
    Kd = dense_kernel(pts, 1.0)
    Ks = sparse_kernel(pts, 1.0).toarray()
    kept = Ks > 0
    np.testing.assert_allclose(Ks[kept], Kd[kept], rtol=1e-14)
    assert Kd[~kept].max() < 1e-13


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"points": np.zeros((1, 2)), "sigma": 1.0}, "at least 2"),
        ({"points": np.array([[0, 0], [np.nan, 1.0]]), "sigma": 1.0}, "non-finite"),
        ({"points": np.array([[0, 0], [np.inf, 1.0]]), "sigma": 1.0}, "non-finite"),
        ({"points": np.zeros((3, 3)), "sigma": 1.0}, "shape"),
        ({"points": lattice(0, 2, 0, 2), "sigma": 0.0}, "sigma"),
        ({"points": lattice(0, 2, 0, 2), "sigma": -1.0}, "sigma"),
        ({"points": lattice(0, 2, 0, 2), "sigma": 1.0, "t": 0}, "t must be"),
        ({"points": lattice(0, 2, 0, 2), "sigma": 1.0, "t": 2.5}, "integer"),
        ({"points": lattice(0, 2, 0, 2), "sigma": 1.0, "r": 0}, "r must be"),
        ({"points": lattice(0, 2, 0, 2), "sigma": 1.0, "method": "magic"}, "unknown method"),
        ({"points": lattice(0, 9, 0, 9), "sigma": 1.0, "max_points": 50}, "max_points"),
    ],
)
def test_bad_input_is_a_clear_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        diffusion_coordinates(**kwargs)


def test_two_points_and_duplicates():
    H = diffusion_coordinates(np.array([[0.0, 0.0], [1.0, 0.0]]), sigma=1.0)
    assert H.shape[0] == 2 and np.all(np.isfinite(H))
    dup = np.vstack([lattice(0, 3, 0, 3), lattice(0, 3, 0, 3)])
    H = diffusion_coordinates(dup, sigma=1.0)
    assert np.all(np.isfinite(H))
    n = len(dup) // 2
    np.testing.assert_allclose(H[:n], H[n:], atol=1e-9 * np.abs(H).max())


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=2, max_size=80),
    st.floats(0.05, 50.0),
)
def test_random_point_sets_give_finite_coordinates(raw, sigma):
    pts = np.array(raw, dtype=float)
    H = diffusion_coordinates(pts, sigma=sigma)
    assert H.shape[0] == len(pts)
    assert 1 <= H.shape[1] <= max(2, int(0.1 * len(pts)))
    assert np.all(np.isfinite(H))


def test_an_unconverged_krylov_space_never_costs_accuracy(monkeypatch):
    """A basis that reaches its cap unconverged (here: a tolerance no residual meets) does not
    hand back its Ritz vectors: the call falls back to the dense method and gives its distances."""
    pts = disc_with_obstacle(radius=9.0, res=0.5)
    sigma = 0.25
    fallback = []
    real = diffusion._dense_eigenpairs

    def spy(*args):
        fallback.append(len(args[0]))
        return real(*args)

    monkeypatch.setattr(diffusion, "RESIDUAL_TOL", 1e-30)
    monkeypatch.setattr(diffusion, "_dense_eigenpairs", spy)
    fast = diffusion_map(pts, sigma=sigma)
    assert fallback == [len(pts)]
    dense = diffusion_map(pts, sigma=sigma, method="dense")
    Df = cdist(fast.H, fast.H, "sqeuclidean")
    Dd = cdist(dense.H, dense.H, "sqeuclidean")
    assert np.abs(Df - Dd).max() <= 1e-9 * Dd.max()


@pytest.mark.parametrize("n, kd", [(2, 1), (7, 1), (8, 2), (9, 5), (30, 40), (301, 23), (400, 97)])
def test_the_compiled_four_column_band_solve_solves_the_factored_system(n, kd):
    """``banded.solve4`` with ``dpbtrf``'s upper band factor of an SPD band matrix A gives X with
    ``A X = B`` (odd and even n, a band wider than n), agrees with ``dpbtrs`` to rounding and
    leaves B (here a slice of a wider basis) as it was."""
    rng = np.random.default_rng(n + kd)
    A = np.zeros((n, n))
    for k in range(1, min(kd, n - 1) + 1):
        v = rng.uniform(-1.0, 1.0, n - k) / kd
        A += np.diag(v, k) + np.diag(v, -k)
    A += np.diag(2.0 + rng.uniform(0.0, 1.0, n))  # diagonally dominant: SPD
    band = min(kd, n - 1) if n > 1 else 1
    ab = np.zeros((band + 1, n), order="F")
    for k in range(band + 1):
        ab[band - k, k:] = np.diag(A, k)
    U, info = sla.lapack.dpbtrf(ab, lower=0)
    assert info == 0
    W = np.asfortranarray(rng.standard_normal((n, 12)))
    B = W[:, 4:8]
    kept = B.copy()
    X = banded.solve4(U, B)
    np.testing.assert_array_equal(B, kept)
    np.testing.assert_allclose(A @ X, B, atol=1e-12 * np.abs(B).max())
    np.testing.assert_allclose(X, sla.lapack.dpbtrs(U, B, lower=0)[0], rtol=0, atol=1e-13)


def test_the_compiled_block_qr_is_a_qr_also_of_a_dependent_block():
    rng = np.random.default_rng(0)
    X = np.asfortranarray(rng.standard_normal((50, 4)))
    X[:, 2] = X[:, 0] - 2.0 * X[:, 1]  # a column in the span of the others
    Q, R = lanczos.qr(X)
    assert np.abs(Q.T @ Q - np.eye(4)).max() < 1e-14
    assert np.abs(Q @ R - X).max() < 1e-13
    assert np.all(np.tril(R, -1) == 0.0)
    assert abs(R[2, 2]) < 1e-13 and abs(R[3, 3]) > 0.1


@pytest.mark.parametrize("reach", [0.5, 1.0, 2.0])
def test_pairs_within_a_reach_are_every_pair_that_close_once(reach):
    rng = np.random.default_rng(1)
    pts = np.vstack([lattice(0, 5, 0, 3, 0.5), rng.uniform(-1, 6, size=(80, 2))])
    i, j = pairs_within(pts, reach)
    D = cdist(pts, pts)
    want = {(a, b) for a, b in zip(*np.nonzero(D <= reach), strict=True) if a < b}
    got = {(min(a, b), max(a, b)) for a, b in zip(i.tolist(), j.tolist(), strict=True)}
    assert got == want and len(got) == i.size  # each pair once


def test_kernel_pairs_column_by_column_give_the_same_kernel():
    pts = lattice(0, 20, 0, 2, 0.5)  # a corridor along x
    by_row, by_column = kernel_pairs(pts, 0.25), kernel_pairs(pts, 0.25, axis=0)
    assert by_column.band < by_row.band / 4

    def dense(kp):
        K = np.eye(len(pts))
        i, j = kp.order[kp.lo], kp.order[kp.hi]
        K[i, j] = K[j, i] = kp.values
        return K

    assert np.array_equal(dense(by_row), dense(by_column))
