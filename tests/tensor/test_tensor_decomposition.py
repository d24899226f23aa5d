"""HOSVD, HOOI, mode products and low-rank imputation on arrays with known answers."""

import numpy as np
import pytest

from motion_tensor.errors import MotionTensorError
from motion_tensor.tensor.decomposition import (fold, full_ranks, hooi, hosvd, mode_dot,
                                                mode_singular_values, multi_mode_dot, partial_hosvd, unfold)
from motion_tensor.tensor.imputation import impute_missing, per_mode_mean_fill, truncated_hosvd_projection
from tolerances import (EPS, eigen_residual_tolerance, full_rank_tolerance, orthonormality_tolerance,
                        product_tolerance, singular_vector_tolerance, truncation_tolerance)

SHAPES = [(95, 119, 4, 3, 2), (7, 5, 4), (40, 3), (3, 50, 2), (200, 2, 3, 2), (2, 3, 4, 2)]


def _random(shape, seed=0):
    return np.random.default_rng(seed).standard_normal(shape)


def test_unfold_fold_round_trip_and_mode_dot_matches_einsum():
    a = _random((4, 5, 6))
    for mode in range(3):
        assert np.array_equal(fold(unfold(a, mode), mode, a.shape), a)
    m = _random((7, 5), 1)
    bound = product_tolerance(np.abs(m), np.abs(unfold(a, 1)), 5)
    assert np.all(np.abs(unfold(mode_dot(a, m, 1), 1) - unfold(np.einsum("ji,aib->ajb", m, a), 1)) <= bound)
    assert np.all(np.abs(mode_dot(a, m[0], 1) - np.einsum("i,aib->ab", m[0], a)).reshape(-1) <= bound[0])
    m = _random((2, 4))
    bound = product_tolerance(np.abs(m), np.abs(unfold(a, 0)), 4)
    assert np.all(np.abs(unfold(mode_dot(a, m, 0), 0) - unfold(np.einsum("ji,iab->jab", m, a), 0)) <= bound)


def test_multi_mode_dot_matches_sequential_products_with_gaps():
    a = _random((6, 5, 4, 3, 2))
    mats = [_random((3, 6), 1), None, _random((2, 4), 2), _random((3, 3), 3), _random((4, 2), 4)]
    expected, bound = a, np.abs(a)
    for k, m in enumerate(mats):
        if m is not None:
            expected = np.moveaxis(np.tensordot(m, expected, axes=(1, k)), 0, k)
            bound = np.moveaxis(np.tensordot(np.abs(m), bound, axes=(1, k)), 0, k)
    # |fl(product) - product| <= (sum of the contracted sizes) u |M_1| ... |M_N| |A|, per computation
    bound *= EPS * sum(m.shape[1] for m in mats if m is not None)
    assert np.all(np.abs(multi_mode_dot(a, mats) - expected) <= bound)
    transposed = [None if m is None else m.T for m in mats]
    assert np.all(np.abs(multi_mode_dot(a, transposed, transpose=True) - expected) <= bound)


@pytest.mark.parametrize("shape", SHAPES)
def test_full_hosvd_is_exact_orthonormal_and_all_orthogonal(shape):
    a = _random(shape)
    core, factors = hosvd(a)
    assert core.shape == full_ranks(shape)
    for f in factors:
        assert np.max(np.abs(f.T @ f - np.eye(f.shape[1]))) <= orthonormality_tolerance(f.shape[0])
    assert np.linalg.norm(multi_mode_dot(core, factors) - a) <= full_rank_tolerance(a)
    for mode, spectrum in enumerate(mode_singular_values(a)):
        slices = unfold(core, mode)
        gram = slices @ slices.T
        tolerance = eigen_residual_tolerance(shape, spectrum[0] ** 2)
        assert np.max(np.abs(gram - np.diag(np.diag(gram)))) <= tolerance
        assert np.max(np.abs(np.diag(gram) - spectrum ** 2)) <= tolerance  # squares: no sqrt near 0
        assert np.all(np.diff(spectrum) <= 0)


@pytest.mark.parametrize("shape", SHAPES + [(7140, 5, 4, 3), (2, 30, 2)])
def test_hosvd_never_forms_the_gram_matrix_of_the_large_side(monkeypatch, shape):
    """Every Gram matrix HOSVD forms is ``M M^T`` of a matrix with at most as many rows as columns."""
    import motion_tensor.tensor.decomposition as decomposition
    grams = []

    def recording_gram(matrix):
        grams.append(matrix.shape)  # the Gram is rows x rows
        return gram(matrix)

    gram = decomposition._gram
    monkeypatch.setattr(decomposition, "_gram", recording_gram)
    a = _random(shape)
    core, factors = hosvd(a)
    assert np.linalg.norm(multi_mode_dot(core, factors) - a) <= full_rank_tolerance(a)
    assert grams and all(rows <= cols for rows, cols in grams), grams


def test_hosvd_factors_are_the_left_singular_vectors_of_each_unfolding():
    a = _random((9, 8, 3))
    _, factors = hosvd(a, ranks=(4, 3, 2))
    for mode, f in enumerate(factors):
        u = np.linalg.svd(unfold(a, mode))[0][:, :f.shape[1]]
        tolerance = singular_vector_tolerance(unfold(a, mode), f.shape[1])
        assert np.max(np.abs(np.abs(u.T @ f) - np.eye(f.shape[1]))) <= tolerance


def test_truncation_error_is_bounded_by_discarded_singular_values():
    a = _random((20, 15, 4, 3))
    ranks = (8, 6, 2, 3)
    core, factors = hosvd(a, ranks)
    error = np.linalg.norm(a - multi_mode_dot(core, factors)) ** 2
    bound = sum(np.sum(s[r:] ** 2) for s, r in zip(mode_singular_values(a), ranks))
    rounding = 2 * np.linalg.norm(a) * full_rank_tolerance(a)  # on squares of norms up to ||a||
    assert error <= bound + rounding
    assert abs(error - (np.linalg.norm(a) ** 2 - np.linalg.norm(core) ** 2)) <= rounding


def test_tall_mode_gets_rank_of_the_other_modes():
    a = _random((7140, 5, 4, 3))
    core, factors = hosvd(a)
    assert factors[0].shape == (7140, 60) and core.shape == (60, 5, 4, 3)
    assert np.linalg.norm(multi_mode_dot(core, factors) - a) <= full_rank_tolerance(a)


def test_exactly_low_rank_tensor_is_recovered_at_its_ranks():
    rng = np.random.default_rng(3)
    g = rng.standard_normal((3, 2, 2))
    us = [np.linalg.qr(rng.standard_normal((n, r)))[0] for n, r in [(30, 3), (10, 2), (5, 2)]]
    a = multi_mode_dot(g, us)
    core, factors = hosvd(a, (3, 2, 2))
    assert np.max(np.abs(multi_mode_dot(core, factors) - a)) <= truncation_tolerance(a, (3, 2, 2))


def test_hooi_fits_at_least_as_well_as_hosvd():
    a = _random((30, 20, 5, 4), 5)
    ranks = (6, 5, 2, 2)
    c1, f1 = hosvd(a, ranks)
    c2, f2, n_iter = hooi(a, ranks)
    e1 = np.linalg.norm(a - multi_mode_dot(c1, f1))
    e2 = np.linalg.norm(a - multi_mode_dot(c2, f2))
    assert e2 <= e1 + full_rank_tolerance(a) and e2 < e1 * 0.999 and n_iter >= 1
    for f in f2:
        assert np.max(np.abs(f.T @ f - np.eye(f.shape[1]))) <= orthonormality_tolerance(f.shape[0])


def test_bad_ranks_are_rejected():
    with pytest.raises(MotionTensorError, match="rank"):
        hosvd(_random((4, 3)), ranks=(5, 3))
    with pytest.raises(MotionTensorError, match="one entry per mode"):
        hosvd(_random((4, 3)), ranks=(2,))



def test_partial_hosvd_decomposes_only_its_modes():
    """The factors of the modes named are HOSVD's (the left singular vectors of the array's unfoldings);
    the other modes stay, so at full rank the core times the factors is the array again."""
    a = _random((9, 8, 4, 3), 7)
    core, factors = partial_hosvd(a, (2, 3), (2, None))
    assert core.shape == (9, 8, 2, 3) and [f.shape for f in factors] == [(4, 2), (3, 3)]
    for mode, f in zip((2, 3), factors):
        u = np.linalg.svd(unfold(a, mode))[0][:, :f.shape[1]]
        assert np.max(np.abs(np.abs(u.T @ f) - np.eye(f.shape[1]))) <= singular_vector_tolerance(unfold(a, mode),
                                                                                               f.shape[1])
    core, factors = partial_hosvd(a, (2, 3))
    assert np.linalg.norm(multi_mode_dot(core, [None, None] + factors) - a) <= full_rank_tolerance(a)
    with pytest.raises(MotionTensorError, match="rank"):
        partial_hosvd(a, (2,), (5,))
    with pytest.raises(MotionTensorError, match="distinct axes"):
        partial_hosvd(a, (2, 2))

@pytest.mark.parametrize("ranks", [(None, None, None, 1), (5, None, 2, 2), (3, 4, 1, 1)])
def test_truncated_hosvd_projection_is_the_truncated_hosvd_reconstruction(ranks):
    a = _random((12, 9, 4, 3), 11)
    core, factors = hosvd(a, ranks)
    full = full_ranks(a.shape)
    checked = [top if r is None else r for r, top in zip(ranks, full)]
    truncated = [k for k, (r, top) in enumerate(zip(checked, full)) if r < top]
    difference = truncated_hosvd_projection(a, checked, truncated) - multi_mode_dot(core, factors)
    assert np.max(np.abs(difference)) <= truncation_tolerance(a, checked)


def test_imputation_recovers_a_hidden_cell_of_a_low_rank_tensor():
    rng = np.random.default_rng(7)
    g = rng.standard_normal((4, 3, 2, 2))
    us = [np.linalg.qr(rng.standard_normal((n, r)))[0] for n, r in [(12, 4), (6, 3), (4, 2), (3, 2)]]
    a = multi_mode_dot(g, us)
    observed = np.ones((4, 3), bool)
    observed[1, 2] = False
    corrupted = a.copy()
    corrupted[:, :, 1, 2] = 100.0  # ignored: the cell is unobserved
    filled, n_iter = impute_missing(corrupted, observed, ranks=(None, None, 2, 2), n_iter_max=500,
                                    tol=1e-12)
    assert np.array_equal(filled[:, :, observed], a[:, :, observed])  # observed cells are kept as given
    baseline = np.delete(a[:, :, 1, :], 2, axis=-1).mean(axis=-1)
    truth = a[:, :, 1, 2]
    assert np.linalg.norm(filled[:, :, 1, 2] - truth) < 1e-3 * np.linalg.norm(baseline - truth)
    assert n_iter > 1


def test_per_mode_mean_fill_pools_the_observed_cells_on_each_fibre():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((5, 4, 3, 2, 3))
    observed = np.ones((3, 2, 3), bool)
    observed[1, 0, 2] = observed[1, 1, 2] = observed[0, 0, 2] = False
    lonely = np.zeros((3, 2, 3), bool)
    lonely[2, 1, 0] = True
    filled = per_mode_mean_fill(a, observed, 2)
    for cell in [(1, 0, 2), (0, 0, 2)]:
        pooled = [a[(slice(None), slice(None)) + other] for mode in range(3) for i in range(observed.shape[mode])
                  for other in [cell[:mode] + (i,) + cell[mode + 1:]] if observed[other]]
        expected = np.mean(pooled, axis=0)
        assert np.max(np.abs(filled[(slice(None), slice(None)) + cell] - expected)) <= 16 * EPS * np.abs(a).max()
    only = per_mode_mean_fill(a, lonely, 2)   # a cell with no observed neighbour takes the mean of all
    assert np.max(np.abs(only[:, :, 0, 0, 2] - a[:, :, 2, 1, 0])) <= 4 * EPS * np.abs(a).max()


def test_imputation_in_cell_space_is_the_whole_tensor_em():
    """Truncating natural modes only, EM runs on the cells' Gram matrix: the same iterates as a
    truncated HOSVD of the whole completed tensor per iteration, up to rounding."""
    rng = np.random.default_rng(5)
    a = rng.standard_normal((9, 7, 4, 3, 3))
    observed = np.ones((4, 3, 3), bool)
    observed[1, 2, 0] = observed[3, 0, 2] = False
    missing = ~observed[None, None]
    for ranks in [(9, 7, 4, 3, 1), (9, 7, 2, 2, 2)]:
        truncated = [k for k, (r, top) in enumerate(zip(ranks, full_ranks(a.shape))) if r < top]
        iterate = np.where(missing, per_mode_mean_fill(a, observed, 2), a)
        bound = 16 * EPS * np.abs(a).max()
        for n_iter in range(1, 4):
            iterate = np.where(missing, truncated_hosvd_projection(iterate, ranks, truncated), a)
            bound += truncation_tolerance(iterate, ranks)
            filled, done = impute_missing(a, observed, ranks, n_iter_max=n_iter, tol=0.0)
            assert done == n_iter
            assert np.array_equal(filled[:, :, observed], a[:, :, observed])
            assert np.max(np.abs(filled - iterate)) <= bound


def test_decompositions_run_on_one_blas_thread_and_give_the_pool_back(monkeypatch):
    """numpy's BLAS pool is bounded to one thread inside HOSVD / HOOI and restored afterwards."""
    from threadpoolctl import threadpool_info

    import motion_tensor.tensor.decomposition as decomposition

    def numpy_pool_threads():
        return [pool["num_threads"] for pool in threadpool_info()
                if pool["user_api"] == "blas" and "numpy" in pool["filepath"]]

    before = numpy_pool_threads()
    seen = []

    def recording_gram(matrix):
        seen.append(numpy_pool_threads())
        return gram(matrix)

    gram = decomposition._gram
    monkeypatch.setattr(decomposition, "_gram", recording_gram)
    a = _random((20, 15, 4, 3))
    hosvd(a)
    hooi(a, (5, 4, 2, 2), n_iter_max=2)
    assert before and seen and all(threads == [1] * len(before) for threads in seen)
    assert numpy_pool_threads() == before


def test_concurrent_decompositions_give_the_pool_back_once_all_are_done():
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import threadpool_info

    def numpy_pool_threads():
        return [pool["num_threads"] for pool in threadpool_info()
                if pool["user_api"] == "blas" and "numpy" in pool["filepath"]]

    before = numpy_pool_threads()
    tensors = [_random((30, 20, 4, 3), seed) for seed in range(8)]
    with ThreadPoolExecutor(4) as executor:
        cores = list(executor.map(lambda a: hosvd(a)[0], tensors))
    assert len(cores) == 8 and numpy_pool_threads() == before
