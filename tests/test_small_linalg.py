"""The kernels' loop linear algebra against numpy, on the sizes and layouts the kernels use."""

import numpy as np
import pytest

from handover_drake.small_linalg import matmul, matvec, solve, solve_vector

SHAPES = [(6, 12, 14), (14, 14, 14), (14, 14, 8), (12, 14, 6), (3, 3, 3), (1, 1, 1)]


@pytest.mark.parametrize("n, k, m", SHAPES)
def test_products_equal_numpy(n, k, m):
    rng = np.random.default_rng(n * 100 + k * 10 + m)
    A = rng.standard_normal((n, k))
    A[rng.random((n, k)) < 0.3] = 0.0  # the kernels' templates are sparse: the skip must not skip sums
    B = rng.standard_normal((k, m))
    x = rng.standard_normal(k)
    np.testing.assert_allclose(matmul(A, B), A @ B, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(matvec(A, x), A @ x, rtol=1e-12, atol=1e-12)
    # Transposed (non-contiguous) operands, as the kernels pass them.
    np.testing.assert_allclose(matmul(B.T, A.T), B.T @ A.T, rtol=1e-12, atol=1e-12)
    y = rng.standard_normal(k)
    np.testing.assert_allclose(matvec(B.T, y), B.T @ y, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n, m", [(6, 12), (14, 8), (6, 1), (2, 3)])
def test_solve_equals_numpy_with_pivoting(n, m):
    rng = np.random.default_rng(n + m)
    for trial in range(50):
        A = rng.standard_normal((n, n)) + (0.0 if trial % 2 else 3.0) * np.eye(n)
        A[0, 0] = 0.0  # forces a row exchange at the first column
        B = rng.standard_normal((n, m))
        expected = np.linalg.solve(A, B)
        scale = np.linalg.cond(A)
        np.testing.assert_allclose(solve(A, B), expected, rtol=1e-12 * scale, atol=1e-12 * scale)
        np.testing.assert_allclose(solve_vector(A, B[:, 0]), expected[:, 0], rtol=1e-12 * scale,
                                   atol=1e-12 * scale)


def test_solve_leaves_its_arguments_alone():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5)) + 5 * np.eye(5)
    B = rng.standard_normal((5, 2))
    A0, B0 = A.copy(), B.copy()
    solve(A, B)
    solve_vector(A, B[:, 0])
    assert np.array_equal(A, A0) and np.array_equal(B, B0)


def test_a_singular_matrix_gives_nan_not_an_exception():
    """Where LAPACK's dgesv reports a zero pivot, the solve returns NaN (compiled, a division by
    zero would raise ZeroDivisionError); a nonsingular matrix right next to it still solves."""
    A = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]])  # rows 0 and 1 dependent
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(A, np.ones(3))
    assert np.isnan(solve_vector(A, np.ones(3))).all()
    assert np.isnan(solve(A, np.ones((3, 2)))).all()
    A[1, 1] = 4.5
    np.testing.assert_allclose(solve_vector(A, np.ones(3)), np.linalg.solve(A, np.ones(3)), rtol=1e-12)
