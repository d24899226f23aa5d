"""Exact and multiscale DTW against a naive dynamic programme.

Tolerances are rounding bounds derived from the problem (float64 eps, the
feature dimension, the sequence lengths), not constants: they hold for any
BLAS kernel, thread count and summation order.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from motion_tensor.errors import MotionTensorError
from motion_tensor.warping import antidiagonal, row_band
from motion_tensor.warping import dtw as dtw_module
from motion_tensor.warping.band import Band
from motion_tensor.warping import cost_matrix, dtw_path, multiscale_dtw_path

EPS = np.finfo(float).eps


def cost_tolerance(d: int) -> float:
    """Bound on the difference of two computations of one cosine cost of ``d``-dim features.

    Each is within ``(1.5 d + 4) eps`` of the exact cost: the norm carries
    ``(d/2 + 1) u`` of relative rounding (``u = eps / 2``), the unit rows
    ``(d/2 + 3) u`` per component, and a (d+1)-term dot product of unit rows
    (terms summing to at most 2 in magnitude) ``2 (d + 1) u`` more.
    """
    return (3 * d + 8) * EPS


def path_sum_tolerance(length: int, d: int, total: float) -> float:
    """Bound on two computations of a path's cost: ``length`` costs and their sum ``total``."""
    return length * cost_tolerance(d) + 2 * length * EPS * total


def accumulated_tolerance(n: int, m: int, d: int) -> float:
    """Bound on two computations of one accumulated cost of an ``n x m`` problem.

    An accumulated cost sums at most ``K = n + m - 1`` costs in [0, 2]: their
    own rounding (:func:`cost_tolerance`) and ``K`` additions of values up to
    ``2K``.  The row recurrence also takes each row's costs as differences of
    prefix sums over up to ``m`` costs (up to ``2m``, each off by at most
    ``m u 2m``), a path visiting at most ``n`` rows.
    """
    K = n + m - 1
    return K * cost_tolerance(d) + 2 * K * K * EPS + 4 * n * m * m * EPS


def optimum_tolerance(n: int, m: int, d: int, optimum: float) -> float:
    """Bound on the costs of two optimal paths found by different computations.

    Each path is optimal up to twice the rounding of the accumulated costs
    that chose it, and its cost is then summed along it.
    """
    return 2 * accumulated_tolerance(n, m, d) + path_sum_tolerance(n + m - 1, d, optimum)


def naive_dtw_cost(C: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Textbook double-loop DP over the cost matrix (the reference)."""
    n, m = C.shape
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for i in range(n):
        for j in range(m):
            if mask is None or mask[i, j]:
                D[i + 1, j + 1] = C[i, j] + min(D[i, j], D[i, j + 1], D[i + 1, j])
    return D[n, m]


def assert_valid_path(path, n, m, mask=None):
    assert path.dtype.kind == "i" and path.shape[1] == 2
    assert path[0].tolist() == [0, 0] and path[-1].tolist() == [n - 1, m - 1]
    steps = {tuple(s) for s in np.diff(path, axis=0)}
    assert steps <= {(1, 0), (0, 1), (1, 1)}
    if mask is not None:
        assert mask[path[:, 0], path[:, 1]].all()


def random_inputs(rng, n, m, d, zero_fraction=0.2):
    V = rng.standard_normal((n, d))
    W = rng.standard_normal((m, d))
    V[rng.random(n) < zero_fraction] = 0.0
    W[rng.random(m) < zero_fraction] = 0.0
    return V, W


def test_cost_matrix_is_cosine_distance_and_zero_for_zero_vectors():
    rng = np.random.default_rng(0)
    V, W = random_inputs(rng, 7, 9, 4)
    V[2] = 0.0
    W[[0, 5]] = 0.0
    C = cost_matrix(V, W)
    for i in range(7):
        for j in range(9):
            nv, nw = np.linalg.norm(V[i]), np.linalg.norm(W[j])
            expected = 0.0 if nv == 0 or nw == 0 else 1 - V[i] @ W[j] / (nv * nw)
            assert C[i, j] == pytest.approx(expected, abs=cost_tolerance(4))
    assert np.any(np.linalg.norm(V, axis=1) == 0) and np.any(np.linalg.norm(W, axis=1) == 0)


@pytest.mark.parametrize("memory", ["full", "linear"])
def test_exact_cost_equals_naive_dp(memory, monkeypatch):
    # a tiny direct-solve budget makes the linear mode recurse (Hirschberg splits) on small inputs
    monkeypatch.setattr(dtw_module, "_LINEAR_DIRECT_CELLS", 24)
    rng = np.random.default_rng(1)
    for _ in range(40):
        n, m = rng.integers(1, 45, size=2)
        V, W = random_inputs(rng, n, m, int(rng.integers(1, 6)))
        d = V.shape[1]
        path, cost = dtw_path(V, W, memory=memory)
        reference = naive_dtw_cost(cost_matrix(V, W))
        assert_valid_path(path, n, m)
        assert cost == pytest.approx(reference, abs=optimum_tolerance(n, m, d, reference))
        assert cost == pytest.approx(cost_matrix(V, W)[path[:, 0], path[:, 1]].sum(),
                                     abs=path_sum_tolerance(len(path), d, cost))


def test_all_zero_inputs_cost_nothing():
    path, cost = dtw_path(np.zeros((5, 3)), np.zeros((8, 3)))
    assert cost == 0.0
    assert_valid_path(path, 5, 8)


@pytest.mark.parametrize("memory", ["full", "linear"])
def test_windows_equal_masked_naive_dp(memory, monkeypatch):
    monkeypatch.setattr(dtw_module, "_LINEAR_DIRECT_CELLS", 24)
    rng = np.random.default_rng(2)
    n, m = 31, 40
    V, W = random_inputs(rng, n, m, 3)
    C = cost_matrix(V, W)
    costs = []
    for radius in (0, 1, 3, 8, 100):
        lo, hi = dtw_module._window_band(radius, n, m)
        mask = (np.arange(m) >= lo[:, None]) & (np.arange(m) < hi[:, None])
        path, cost = dtw_path(V, W, window=radius, memory=memory)
        assert_valid_path(path, n, m, mask)
        tolerance = optimum_tolerance(n, m, 3, cost)
        assert cost == pytest.approx(naive_dtw_cost(C, mask), abs=tolerance)
        assert dtw_path(V, W, window=mask, memory=memory)[1] == pytest.approx(cost, abs=tolerance)
        costs.append(cost)
    # wider bands never cost more
    assert np.all(np.diff(costs) <= optimum_tolerance(n, m, 3, costs[0]))
    assert costs[-1] == pytest.approx(naive_dtw_cost(C), abs=optimum_tolerance(n, m, 3, costs[-1]))


def test_itakura_like_mask_and_explicit_intervals():
    rng = np.random.default_rng(3)
    n, m = 25, 25
    V, W = random_inputs(rng, n, m, 2, zero_fraction=0.0)
    i, j = np.mgrid[0:n, 0:m]
    # Itakura parallelogram: slopes between 1/2 and 2 from both corners
    back_i, back_j = n - 1 - i, m - 1 - j
    mask = (j <= 2 * i + 1) & (i <= 2 * j + 1) & (back_j <= 2 * back_i + 1) & (back_i <= 2 * back_j + 1)
    lo = np.argmax(mask, axis=1)
    hi = m - np.argmax(mask[:, ::-1], axis=1)
    contiguous = (np.arange(m) >= lo[:, None]) & (np.arange(m) < hi[:, None])
    path, cost = dtw_path(V, W, window=(lo, hi))
    assert_valid_path(path, n, m, contiguous)
    assert cost == pytest.approx(naive_dtw_cost(cost_matrix(V, W), contiguous),
                                 abs=optimum_tolerance(n, m, 2, cost))


def test_bad_inputs_raise_motion_tensor_errors():
    V = np.ones((4, 2))
    with pytest.raises(MotionTensorError, match="feature dimensions"):
        dtw_path(V, np.ones((4, 3)))
    with pytest.raises(MotionTensorError, match="NaN"):
        dtw_path(np.full((3, 2), np.nan), V)
    with pytest.raises(MotionTensorError, match="at least one frame"):
        dtw_path(np.zeros((0, 2)), V)
    gap = np.ones((4, 4), dtype=bool)
    gap[1, 1:3] = False
    gap[1, 0] = True
    gap[1, 3] = True
    with pytest.raises(MotionTensorError, match="contiguous"):
        dtw_path(V, V, window=gap)
    blocked = np.eye(4, dtype=bool)
    blocked[2, 2] = False
    with pytest.raises(MotionTensorError, match="row 2"):
        dtw_path(V, V, window=blocked)
    disconnected = np.zeros((4, 4), dtype=bool)
    disconnected[:2, :2] = True
    disconnected[2:, 3:] = True
    with pytest.raises(MotionTensorError, match="no warping path"):
        dtw_path(V, V, window=disconnected)
    with pytest.raises(MotionTensorError, match="memory"):
        dtw_path(V, V, memory="tiny")


def test_known_warp_is_recovered_exactly():
    t = np.linspace(0, 3 * np.pi, 200)
    V = np.stack([np.cos(t), np.sin(t), np.cos(2.5 * t)], axis=1)
    frames = np.r_[np.arange(0, 80), np.repeat(80, 6), np.repeat(np.arange(81, 200), 2)]
    path, cost = dtw_path(V, V[frames])
    assert cost == pytest.approx(0.0, abs=path_sum_tolerance(len(path), 3, 0.0))
    assert np.array_equal(path, np.stack([frames, np.arange(len(frames))], axis=1))


def smooth_walk(rng, n, d, sigma):
    return gaussian_filter1d(np.cumsum(rng.standard_normal((n, d)), axis=0), sigma, axis=0)


def time_warped(rng, V, noise):
    """``V`` under a smooth random monotone time warp (local speed about 0.6-1.6x), plus noise."""
    n = len(V)
    speed = np.exp(0.3 * np.sqrt(n / 20) * gaussian_filter1d(rng.standard_normal(n), n / 20))
    t = np.cumsum(speed)
    t = (t - t[0]) / (t[-1] - t[0]) * (n - 1)
    W = np.stack([np.interp(t, np.arange(n), V[:, k]) for k in range(V.shape[1])], axis=1)
    return W + noise * W.std() * rng.standard_normal(W.shape)


@pytest.mark.parametrize("dims, sigma", [(3, 3), (8, 10), (30, 8)])
def test_multiscale_stays_near_optimal_on_smooth_inputs(dims, sigma):
    # low-dimensional, briskly varying walks are where FastDTW (radius 1) loses the path
    rng = np.random.default_rng(dims)
    for _ in range(3):
        V = smooth_walk(rng, 1500, dims, sigma)
        W = time_warped(rng, V, noise=0.05)
        path, cost = multiscale_dtw_path(V, W, fps=120)
        assert_valid_path(path, len(V), len(W))
        assert cost == pytest.approx(cost_matrix(V, W)[path[:, 0], path[:, 1]].sum(),
                                     abs=path_sum_tolerance(len(path), dims, cost))
        assert cost <= 1.01 * dtw_path(V, W)[1]


@pytest.mark.parametrize("seed", range(4))
def test_multiscale_keeps_the_alignment_of_unrelated_walks(seed):
    # Independent walks: the 3.75 Hz costs say little about the 120 Hz ones.  With one 5 %
    # margin at every coarse level, seed 0 ended 7.9 % above the optimum (seed 1: 1.3 %).
    rng = np.random.default_rng(seed)
    V, W = smooth_walk(rng, 2000, 3, 3), smooth_walk(rng, 2000, 3, 3)
    assert multiscale_dtw_path(V, W, fps=120)[1] <= 1.02 * dtw_path(V, W)[1]


def test_multiscale_recovers_a_pure_time_warp_and_touches_a_band_only(monkeypatch):
    rng = np.random.default_rng(7)
    V = smooth_walk(rng, 3000, 6, 6)
    frames = np.sort(rng.choice(np.arange(1, 3000), 2399, replace=False))
    W = V[np.r_[0, frames]]                                   # every frame of W is a frame of V
    visited = []
    for solver in ("_solve_band", "_through_costs"):        # every level goes through one of them
        original = getattr(dtw_module, solver)

        def counting(A, B, band, original=original):
            visited.append(band.cells())
            return original(A, B, band)

        monkeypatch.setattr(dtw_module, solver, counting)
    path, cost = multiscale_dtw_path(V, W, fps=120)
    assert len(visited) == 6
    assert cost <= 1.01 * dtw_path(V, W)[1]
    assert sum(visited[:-1]) < 0.1 * 3000 * 2400          # the multiscale calls, not the exact one


def test_multiscale_levels_and_arguments():
    rng = np.random.default_rng(8)
    V = smooth_walk(rng, 40, 3, 2)
    path, cost = multiscale_dtw_path(V, V, fps=120)              # too short for six levels
    assert np.array_equal(path, np.stack([np.arange(40)] * 2, axis=1))
    assert cost == pytest.approx(0.0, abs=path_sum_tolerance(len(path), 3, 0.0))
    one_level = multiscale_dtw_path(V, V[::-1], fps=120, levels=1)
    exact = dtw_path(V, V[::-1])[1]
    assert one_level[1] == pytest.approx(exact, abs=optimum_tolerance(40, 40, 3, exact))
    with pytest.raises(MotionTensorError, match="fps"):
        multiscale_dtw_path(V, V, fps=0)
    with pytest.raises(MotionTensorError, match="feature dimensions"):
        multiscale_dtw_path(V, V[:, :2], fps=120)


def test_levels_are_window_sums_whose_costs_are_those_of_the_means():
    rng = np.random.default_rng(9)
    X = rng.standard_normal((1003, 4))                      # odd lengths leave short last windows
    Y = rng.standard_normal((777, 4))
    for level, (sums, other) in enumerate(zip(dtw_module._halving_sums(X, 6),
                                              dtw_module._halving_sums(Y, 6)), start=1):
        window = 2 ** level
        starts = np.arange(0, len(X), window)
        expected = np.add.reduceat(X, starts, axis=0)
        assert sums.shape == expected.shape
        # two summation orders of up to `window` terms: each within window * u * sum |x|
        rounding = window * EPS * np.add.reduceat(np.abs(X), starts, axis=0)
        assert np.all(np.abs(sums - expected) <= rounding)
        counts = np.diff(np.append(starts, len(X)))
        other_starts = np.arange(0, len(Y), window)
        other_counts = np.diff(np.append(other_starts, len(Y)))
        means_cost = cost_matrix(expected / counts[:, None], other / other_counts[:, None])
        # a cosine cost moves by at most 2 |dv| / |v| when v moves by dv: the sums' rounding
        # relative to their norms is the conditioning here (the division by counts adds u)
        relative = np.linalg.norm(rounding, axis=1) / np.linalg.norm(sums, axis=1) + EPS
        bound = cost_tolerance(4) + 2 * relative[:, None]
        assert np.all(np.abs(cost_matrix(sums, other) - means_cost) <= bound)


def test_multiscale_path_is_optimal_in_its_final_band(monkeypatch):
    # the full-rate solve is the exact DP restricted to the band (narrow, diagonal: its row
    # blocks start their prefix sums left of most rows' first column)
    rng = np.random.default_rng(10)
    V = smooth_walk(rng, 300, 4, 3)
    W = time_warped(rng, V, noise=0.1)
    bands = []
    original = dtw_module._solve_band

    def recording(A, B, band):
        bands.append(band)
        return original(A, B, band)

    monkeypatch.setattr(dtw_module, "_solve_band", recording)
    path, cost = multiscale_dtw_path(V, W, fps=120)
    band = bands[-1]
    assert band.cells() < 0.5 * len(V) * len(W)
    mask = (np.arange(len(W)) >= band.lo[:, None]) & (np.arange(len(W)) < band.hi[:, None])
    assert cost == pytest.approx(naive_dtw_cost(cost_matrix(V, W), mask),
                                 abs=optimum_tolerance(len(V), len(W), 4, cost))


def lockstep_tolerance(layout, n: int, m: int, d: int) -> float:
    """Bound on an accumulated cost from the anti-diagonal lockstep against the row recurrence.

    Both round as :func:`accumulated_tolerance` allows; and the lockstep ends
    once a round changes every segment's inputs by one constant within
    ``_ROUNDS_AGREE`` relative to the values (at most ``2K``), whose offsets
    then add up over the ``G`` segments.
    """
    K = n + m - 1
    return (accumulated_tolerance(n, m, d)
            + layout.G * antidiagonal._ROUNDS_AGREE * (1.0 + 2 * K))


def random_band(rng, n, m, width):
    """Per-row intervals around a random monotone path, some rows meeting only diagonally."""
    centre = np.sort(rng.integers(0, m, n))
    centre[0], centre[-1] = 0, m - 1
    lo = np.maximum.accumulate(np.clip(centre - rng.integers(0, width, n), 0, m))
    hi = np.clip(centre + 1 + rng.integers(0, width, n), 0, m)
    hi = np.minimum.accumulate(np.maximum(hi, np.append(lo[1:], m))[::-1])[::-1]
    return Band(lo, hi, m)


@pytest.mark.parametrize("segment", [2, 6, 128])
@pytest.mark.parametrize("shape", [(300, 300, 3), (400, 170, 9), (170, 420, 2)])
def test_anti_diagonal_lockstep_equals_the_row_recurrence(shape, segment, monkeypatch):
    # short segments force many segments, rounds and hand-overs between differently placed ones;
    # small chunks make the cost blocks span several of them
    monkeypatch.setattr(antidiagonal, "_DIAGONAL_MIN_SEGMENT", segment)
    monkeypatch.setattr(antidiagonal, "_CHUNK_CELLS", 700)
    monkeypatch.setattr(antidiagonal, "_DIAGONAL_SEGMENT", 0)
    n, m, width = shape
    rng = np.random.default_rng(n + m + segment)
    V, W = random_inputs(rng, n, m, 4)
    A, B = dtw_module._augmented(V, W)
    band = random_band(rng, n, m, width)
    rows = row_band.accumulate(A, B, band)[band.positions()]
    layout = antidiagonal.Diagonals(band)
    i, k = (np.concatenate(x) for x in zip(*[c[3:] for c in antidiagonal.cell_chunks(band)]))
    assert len(i) == band.cells()
    at = layout.cell_positions(i, k)
    cost = antidiagonal.band_costs(A, B, band, layout)
    assert np.all(np.abs(cost[at] - cost_matrix(V, W)[i, k - i]) <= cost_tolerance(4))
    assert np.isfinite(cost).sum() == band.cells()
    diagonals = antidiagonal.accumulate(layout, cost)
    tolerance = lockstep_tolerance(layout, n, m, 4)
    assert np.all(np.abs(diagonals[layout.position(i, k - i)] - rows) <= tolerance)
    path = antidiagonal.backtrack(layout, diagonals)
    assert_valid_path(path, n, m)
    assert ((path[:, 1] >= band.lo[path[:, 0]]) & (path[:, 1] < band.hi[path[:, 0]])).all()
    assert dtw_module._path_cost(A, B, path) == pytest.approx(
        rows[-1], abs=2 * tolerance + path_sum_tolerance(len(path), 4, rows[-1]))


@pytest.mark.parametrize("segment", [6, 128])
def test_through_costs_agree_between_the_two_solvers(segment, monkeypatch):
    # forward and backward run side by side in one layout, each band's segments on their own
    monkeypatch.setattr(antidiagonal, "_CHUNK_CELLS", 2000)
    monkeypatch.setattr(antidiagonal, "_DIAGONAL_MIN_SEGMENT", segment)
    monkeypatch.setattr(antidiagonal, "_DIAGONAL_SEGMENT", 0)
    rng = np.random.default_rng(11)
    V, W = random_inputs(rng, 500, 430, 3)
    A, B = dtw_module._augmented(V, W)
    band = random_band(rng, 500, 430, 30)
    assert dtw_module._by_diagonals(band)
    diagonal_through, diagonal_optimum = dtw_module._through_costs(A, B, band)
    monkeypatch.setattr(dtw_module, "_by_diagonals", lambda band: False)
    row_through, row_optimum = dtw_module._through_costs(A, B, band)
    # forward + backward - own cost: two accumulated costs and one local cost
    tolerance = 2 * lockstep_tolerance(antidiagonal.Diagonals(band, with_mirror=True),
                                       500, 430, 3) + cost_tolerance(3)
    assert np.all(np.abs(diagonal_through - row_through) <= tolerance)
    assert diagonal_optimum == pytest.approx(row_optimum, abs=tolerance)
    assert diagonal_through.min() == pytest.approx(row_optimum, abs=tolerance)


def test_multiscale_paths_on_facing_frame_features_do_not_depend_on_headings(mocap_dir):
    # features in each clip's facing frame: turning and moving one clip leaves the path alone
    from motion_tensor import load
    from motion_tensor.physics import motion_features
    from motion_tensor.physics.facing import up_rotation
    from motion_tensor.rotations import quat_apply, quat_multiply

    folder = mocap_dir / "hdm05" / "cut_amc" / "depositFloorR"
    reference, clip = (load(path) for path in sorted(folder.glob("*.amc"))[:2])
    turn = up_rotation(np.radians(200.0), clip.skeleton.up_axis)
    rotations = clip.rotations.copy()
    rotations[:, 0] = quat_multiply(turn, rotations[:, 0])
    turned = clip.copy(root_translation=quat_apply(turn, clip.root_translation) + [1.5, 0, 2.0],
                       rotations=rotations)
    target, features, turned_features = (motion_features(m, frame="facing")
                                         for m in (reference, clip, turned))
    path, cost = multiscale_dtw_path(features, target, fps=clip.fps)
    turned_path, turned_cost = multiscale_dtw_path(turned_features, target, fps=clip.fps)
    assert np.array_equal(turned_path, path)
    # a cosine cost moves by at most 2 |dv| / |v| when its vector v moves by dv (the rounding
    # of the turned clip's features)
    moved = (np.linalg.norm(turned_features - features, axis=1)
             / np.maximum(np.linalg.norm(features, axis=1), np.finfo(float).tiny))
    bound = len(path) * (2 * cost_tolerance(features.shape[1]) + 2 * moved.max())
    assert turned_cost == pytest.approx(cost, abs=bound + path_sum_tolerance(len(path), 39, cost))


def test_threads_keep_their_own_scratch_arrays():
    # the anti-diagonal solver reuses its arrays between calls, one set per thread
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(12)
    pairs = []
    for _ in range(4):
        V = smooth_walk(rng, 900, 4, 3)
        pairs.append((V, time_warped(rng, V, noise=0.1)))
    alone = [multiscale_dtw_path(V, W, fps=120) for V, W in pairs]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda pair: multiscale_dtw_path(*pair, fps=120), pairs * 3))
    for (path, cost), (expected_path, expected_cost) in zip(together, alone * 3):
        assert np.array_equal(path, expected_path) and cost == expected_cost
