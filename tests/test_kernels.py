"""RadialBasisRegressor (kinesynth.synthesis.kernels): scikit-learn conventions, eq. (8)-(15) on general
inputs and outputs, both fitting modes and every kernel, input checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator
from sklearn.base import clone

from kinesynth.errors import InvalidInputError
from kinesynth.synthesis.hull import PointHull
from kinesynth.synthesis.kernels import KERNELS, NotFittedError, RadialBasisRegressor, kernel_values


def data(count: int = 12, dims: int = 3, outputs: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 2.0, (count, dims)) * np.array([1.0, 10.0, 0.1])[:dims]
    y = np.column_stack([np.sin(x @ rng.normal(size=dims)) + k for k in range(outputs)])
    return x, y


@pytest.mark.parametrize("mode", ["thesis", "augmented"])
@pytest.mark.parametrize("kernel", KERNELS)
def test_fit_returns_self_and_interpolates_the_samples(kernel: str, mode: str) -> None:
    x, y = data()
    model = RadialBasisRegressor(kernel=kernel, mode=mode)
    assert model.fit(x, y) is model
    assert (
        model.coefficients_.shape == (1 + 3 + 12, 4) and model.n_features_in_ == 3 and model.n_outputs_ == 4
    )
    np.testing.assert_allclose(model.predict(x), y, atol=1e-8)
    # a linear function is reproduced everywhere by the linear part (eq. 8): no residual for the RBFs
    linear = 0.5 + x @ np.array([1.0, -0.2, 3.0])
    fitted = RadialBasisRegressor(kernel=kernel, mode=mode).fit(x, linear)
    query = data(5, seed=1)[0]
    np.testing.assert_allclose(fitted.predict(query), 0.5 + query @ np.array([1.0, -0.2, 3.0]), atol=1e-7)
    assert fitted.predict(query).shape == (5,)


def test_thesis_mode_is_least_squares_then_rbf_on_the_residuals() -> None:
    """Eq. (8): x = lstsq([1, z], Y); eq. (10)-(12): r = D⁻¹ (Y - A x); eq. (15) at new points."""
    x, y = data()
    model = RadialBasisRegressor(kernel="gaussian", width=0.7).fit(x, y)
    z = (x - x.mean(axis=0)) / np.ptp(x, axis=0)
    design = np.hstack([np.ones((12, 1)), z])
    linear = np.linalg.lstsq(design, y, rcond=None)[0]
    gram = np.exp(-((np.linalg.norm(z[:, None] - z[None], axis=2) / 0.7) ** 2))
    radial = np.linalg.solve(gram, y - design @ linear)
    np.testing.assert_allclose(model.coefficients_, np.vstack([linear, radial]), atol=1e-9)
    query = data(7, seed=3)[0]
    zq = (query - x.mean(axis=0)) / np.ptp(x, axis=0)
    dq = np.exp(-((np.linalg.norm(zq[:, None] - z[None], axis=2) / 0.7) ** 2))
    np.testing.assert_allclose(model.predict(query), np.hstack([np.ones((7, 1)), zq]) @ linear + dq @ radial)


@pytest.mark.parametrize("kernel", ["gaussian", "thin_plate"])
def test_augmented_mode_equals_scipy(kernel: str) -> None:
    x, y = data()
    model = RadialBasisRegressor(kernel=kernel, mode="augmented", smoothing=1e-3).fit(x, y)
    z = model.transform(x)
    epsilon = 1.0 / model.widths_[0] if kernel == "gaussian" else 1.0
    name = {"gaussian": "gaussian", "thin_plate": "thin_plate_spline"}[kernel]
    reference = RBFInterpolator(z, y, kernel=name, epsilon=epsilon, degree=1, smoothing=1e-3)
    query = data(9, seed=2)[0]
    np.testing.assert_allclose(model.predict(query), reference(model.transform(query)), atol=1e-9)


def test_scikit_learn_conventions() -> None:
    model = RadialBasisRegressor(kernel="bspline", mode="augmented", width=0.5, smoothing=0.1, scale="none")
    assert model.get_params() == {
        "kernel": "bspline",
        "mode": "augmented",
        "width": 0.5,
        "smoothing": 0.1,
        "scale": "none",
    }
    copy = clone(model)
    assert copy.get_params() == model.get_params() and not hasattr(copy, "coefficients_")
    x, y = data()
    assert model.fit(x, y).score(x, y) > 0.99  # RegressorMixin's R²
    with pytest.raises(NotFittedError, match="fit"):
        RadialBasisRegressor().predict(x)


def test_scale_options() -> None:
    x, y = data()
    assert np.allclose(RadialBasisRegressor(scale="none").fit(x, y).scale_, 1.0)
    np.testing.assert_allclose(RadialBasisRegressor().fit(x, y).scale_, np.ptp(x, axis=0))
    np.testing.assert_allclose(RadialBasisRegressor(scale=[1, 2, 4]).fit(x, y).scale_, [1, 2, 4])
    with pytest.raises(InvalidInputError, match="scale"):
        RadialBasisRegressor(scale=[1, -2, 4]).fit(x, y)
    with pytest.raises(InvalidInputError, match="scale"):
        RadialBasisRegressor(scale="minmax").fit(x, y)


def test_bad_input_names_the_argument() -> None:
    x, y = data()
    cases = [
        (RadialBasisRegressor(kernel="multiquadric"), x, y, "kernel"),
        (RadialBasisRegressor(mode="joint"), x, y, "mode"),
        (RadialBasisRegressor(width=-1.0), x, y, "width"),
        (RadialBasisRegressor(smoothing=float("nan")), x, y, "smoothing"),
        (RadialBasisRegressor(), x[:, 0], y, "X must have shape"),
        (RadialBasisRegressor(), x, y[:5], r"Y must have shape \(12, k\)"),
        (RadialBasisRegressor(), np.where(x > 1.5, np.inf, x), y, "X.*finite"),
        (RadialBasisRegressor(), np.vstack([x[:11], x[3]]), y, "rows 3 and 11 of X are equal"),
    ]
    for model, xx, yy, message in cases:
        with pytest.raises(InvalidInputError, match=message):
            model.fit(xx, yy)
    fitted = RadialBasisRegressor().fit(x, y)
    with pytest.raises(InvalidInputError, match=r"X must have shape \(any, 3\)"):
        fitted.predict(x[:, :2])


@pytest.mark.parametrize("kernel", KERNELS)
def test_augmented_mode_with_undetermined_polynomial_still_interpolates(kernel: str) -> None:
    """Three samples in three inputs, and collinear samples: the minimum-norm augmented solution."""
    x, y = data()
    for inputs in (x[:3], np.outer(np.linspace(0.0, 1.0, 5), [1.0, 2.0, -1.0])):
        outputs = y[: len(inputs)]
        model = RadialBasisRegressor(kernel=kernel, mode="augmented").fit(inputs, outputs)
        np.testing.assert_allclose(model.predict(inputs), outputs, atol=1e-8)


def test_restored_regressor_predicts_alike_and_checks_its_arrays() -> None:
    x, y = data()
    model = RadialBasisRegressor(kernel="bspline").fit(x, y)
    arrays = {k: getattr(model, k + "_") for k in ("center", "scale", "points", "widths", "coefficients")}
    restored = RadialBasisRegressor.from_arrays(kernel="bspline", mode="thesis", smoothing=0.0, **arrays)
    np.testing.assert_array_equal(restored.predict(x[:4] + 0.1), model.predict(x[:4] + 0.1))
    for key, value in (("scale", np.zeros(3)), ("coefficients", np.full((16, 4), np.nan))):
        with pytest.raises(InvalidInputError, match=key):
            RadialBasisRegressor.from_arrays(
                kernel="bspline", mode="thesis", smoothing=0.0, **{**arrays, key: value}
            )


def test_kernel_values_decay() -> None:
    d = np.linspace(0.0, 3.0, 31)[None]
    for kernel in ("gaussian", "bspline"):
        values = kernel_values(kernel, d, np.full(31, 1.0))[0]
        assert values[0] == pytest.approx(1.0) and np.all(np.diff(values) <= 1e-15)


def test_hull_inside_nearest_and_distance() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    hull = PointHull(square)
    z = np.array([[0.5, 0.5], [2.0, 0.5], [1.5, 1.5], [-1.0, -1.0]])
    np.testing.assert_array_equal(hull.inside(z), [True, False, False, False])
    np.testing.assert_allclose(hull.nearest(z), [[0.5, 0.5], [1.0, 0.5], [1.0, 1.0], [0.0, 0.0]], atol=1e-6)
    np.testing.assert_allclose(hull.distance(z), [0.0, 1.0, np.sqrt(0.5), np.sqrt(2.0)], atol=1e-6)
    far = hull.farthest_outside(np.array([[0.5, 0.5], [1.2, 0.5], [3.0, 0.4], [0.5, -0.1]]))
    assert far is not None and far.index == 2 and far.count == 3 and far.distance == pytest.approx(2.0)
    assert hull.farthest_outside(z[:1]) is None
    segment = PointHull(np.array([[0.0], [2.0]]))
    np.testing.assert_allclose(segment.distance(np.array([[3.0], [1.0]])), [1.0, 0.0])
