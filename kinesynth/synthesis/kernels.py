"""Radial-basis regression: a linear model plus radial basis functions on its residuals (thesis ch. III).

:class:`RadialBasisRegressor` maps inputs ``X`` (E, d) to outputs ``Y`` (E, k) in scikit-learn's
convention: hyperparameters in ``__init__``, ``fit(X, Y)`` returns ``self``, learned attributes end in
``_``, ``predict(X)``. The verbs and adverbs encode whole motions with it (``X`` the adverbs, ``Y``
every time index, joint and segment duration side by side); the touch interpreters reuse it.

Inputs are centred on the training mean and, with ``scale="range"``, divided by each input's spread,
so that inputs in different units (metres and radians) weigh alike in the distances; ``scale="none"``
keeps the raw values (centred), ``scale=`` an array of d positive numbers divides by those. Below
``z`` is a scaled input and ``z_e`` the scaled training input of sample ``e``.

Fitting modes
    ``mode="thesis"``, the thesis' two steps. Linear least squares ``A x = Y`` with ``A = [1, z]``
    (eq. 8; the pseudo-inverse, eq. 6, so the minimum-norm solution when E < d + 1), the residual
    ``Ȳ = Y - A x`` (eq. 10), and radial basis coefficients ``r = D⁻¹ Ȳ`` with
    ``D[i, j] = φ(‖z_i - z_j‖)`` (eq. 11-12).
    ``mode="augmented"``, the RBF and the degree-1 polynomial solved together,
    ``[[D, A], [Aᵀ, 0]] [r; x] = [Y; 0]`` (SciPy's ``RBFInterpolator`` with ``degree=1``). It is the
    well-posed form for conditionally positive definite kernels (thin plate). When the inputs do not
    determine a degree-1 polynomial (fewer than d + 1 affinely independent samples, e.g. collinear
    inputs) the system's minimum-norm solution is taken, as eq. (6) does for the thesis mode.
    ``smoothing`` > 0 is added to the diagonal of D in both modes: 0 interpolates the samples exactly.
    All k outputs are one right-hand side, so each step is one solve, never a loop over outputs.

Prediction, eq. (15): ``y(z) = A(z) x + D(z) r`` with ``A(z) = [1, z]`` and ``D(z)_e = φ(‖z - z_e‖)``.

Kernels φ of the distance ``d`` between scaled inputs
    ``"gaussian"``: ``exp(-(d / w)^2)``. The thesis prints ``e^{d/α}`` (α = 1000, adverbs in inches and
    degrees); the decaying kernel is meant: with α = 1000 the growing one is about 1 for every pair of
    samples, a singular D. The width ``w`` (``width=``) defaults to the mean distance from each sample
    to its nearest other sample.
    ``"bspline"``: Rose et al. 1998, a cubic B-spline dilated per sample so that its support is twice
    the distance from that sample to its nearest other one (1 at the sample, 1/4 at its nearest
    neighbour, 0 beyond twice that distance); ``width=`` fixes the support radius instead.
    ``"thin_plate"``: ``d^2 log d``. Only conditionally positive definite (its D has a zero diagonal):
    the thesis' two-step solve is defined but can swing far between and beyond the samples; the
    augmented mode is the well-posed one.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.distance import cdist
from sklearn.base import BaseEstimator, RegressorMixin

from kinesynth.errors import InvalidInputError, KinesynthError, KinesynthWarning
from kinesynth.trajectory import FloatArray
from kinesynth.validation import check_array, check_choice, check_nonnegative, check_positive, describe

__all__ = [
    "KERNELS",
    "MODES",
    "NotFittedError",
    "RadialBasisRegressor",
    "coincident_pair",
    "cubic_bspline",
    "features",
    "kernel_values",
    "kernel_widths",
    "nearest_other_distance",
    "solve_small",
]

KERNELS = ("gaussian", "bspline", "thin_plate")
MODES = ("thesis", "augmented")
SCALES = ("range", "none")
#: condition number above which a kernel system is solved by the pseudo-inverse (with a warning)
MAX_CONDITION = 1e12


class NotFittedError(KinesynthError):
    """A regressor was used before ``fit``."""


# ----------------------------------------------------------------------------------------------------
# Kernels
# ----------------------------------------------------------------------------------------------------
def cubic_bspline(s: FloatArray) -> FloatArray:
    """The centred cubic B-spline of support [-2, 2], normalised to 1 at 0."""
    s = np.abs(s)
    inner = 2.0 / 3.0 - s**2 + 0.5 * s**3
    outer = (2.0 - np.minimum(s, 2.0)) ** 3 / 6.0
    return np.where(s <= 1.0, inner, outer) * 1.5


def kernel_values(kernel: str, distance: FloatArray, widths: FloatArray) -> FloatArray:
    """φ of ``distance`` (M, E) to the E samples; ``widths`` (E,) is each sample's kernel parameter
    (Gaussian width, B-spline support radius; unused by the thin plate)."""
    if kernel == "gaussian":
        return np.exp(-((distance / widths) ** 2))
    if kernel == "bspline":  # widths are the support radii (twice the nearest-neighbour distance)
        return cubic_bspline(2.0 * distance / widths)
    safe = np.where(distance > 0.0, distance, 1.0)
    return distance**2 * np.log(safe)


def nearest_other_distance(points: FloatArray) -> FloatArray:
    """Distance (E,) from each row of ``points`` to its nearest other row (1 for a single row)."""
    if len(points) < 2:
        return np.ones(len(points))
    d = cdist(points, points)
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def coincident_pair(points: FloatArray, tolerance: float = 1e-12) -> tuple[int, int] | None:
    """The first two rows (i < j) of ``points`` closer than ``tolerance``, or None."""
    if len(points) < 2:
        return None
    d = cdist(points, points)
    np.fill_diagonal(d, np.inf)
    i, j = np.unravel_index(np.argmin(d), d.shape)
    if d[i, j] >= tolerance:
        return None
    return (int(min(i, j)), int(max(i, j)))


def kernel_widths(kernel: str, points: FloatArray, width: float | None) -> FloatArray:
    """Each sample's kernel parameter (E,), from ``width`` or from the data (see the module notes)."""
    count = len(points)
    if kernel == "gaussian":
        return np.full(count, float(np.mean(nearest_other_distance(points))) if width is None else width)
    if kernel == "bspline":
        return 2.0 * (nearest_other_distance(points) if width is None else np.full(count, width / 2.0))
    return np.ones(count)


def solve_small(matrix: FloatArray, rhs: FloatArray, what: str) -> FloatArray:
    """``matrix⁻¹ rhs`` for a small square ``matrix`` and a wide ``rhs`` (thousands of columns).

    The inverse of the (E x E) matrix times ``rhs`` is one BLAS product, much faster here than a LAPACK
    solve with thousands of right-hand sides; it is accurate to about ``cond * eps``. An ill-conditioned
    matrix (cond > ``MAX_CONDITION``) falls back to the pseudo-inverse with a ``KinesynthWarning``.
    """
    condition = float(np.linalg.cond(matrix))
    if not np.isfinite(condition) or condition > MAX_CONDITION:
        warnings.warn(
            f"the {what} matrix is singular or ill-conditioned (condition number {condition:.3g}); "
            "using the least-squares (pseudo-inverse) solution",
            KinesynthWarning,
            stacklevel=4,
        )
        return np.linalg.pinv(matrix) @ rhs
    return np.linalg.inv(matrix) @ rhs


# ----------------------------------------------------------------------------------------------------
# The regressor
# ----------------------------------------------------------------------------------------------------
class RadialBasisRegressor(RegressorMixin, BaseEstimator):
    """Linear least squares plus radial basis functions on the residuals (eq. 8, 11-12; eq. 15).

    Parameters
    ----------
    kernel : ``"gaussian"``, ``"bspline"`` or ``"thin_plate"`` (see the module notes).
    mode : ``"thesis"`` (two steps, eq. 8 then eq. 11-12) or ``"augmented"`` (one system).
    width : Gaussian width or B-spline support radius in scaled input units; None: from the data.
    smoothing : ≥ 0, added to the diagonal of D; 0 interpolates the training samples exactly.
    scale : ``"range"``, ``"none"`` or d positive numbers dividing the centred inputs.

    Learned attributes
    ------------------
    center_ (d,), scale_ (d,) : the input centring and scaling; ``points_`` (E, d) the scaled
    training inputs; ``widths_`` (E,) each sample's kernel parameter; ``coefficients_``
    (1 + d + E, k): rows ``[x (1 + d); r (E)]`` of eq. (15); ``n_features_in_`` = d; ``n_outputs_`` = k.
    """

    def __init__(
        self,
        kernel: str = "gaussian",
        mode: str = "thesis",
        width: float | None = None,
        smoothing: float = 0.0,
        scale: str | ArrayLike = "range",
    ) -> None:
        self.kernel = kernel
        self.mode = mode
        self.width = width
        self.smoothing = smoothing
        self.scale = scale

    # ------------------------------------------------------------------------------------ fit
    def fit(self, X: ArrayLike, Y: ArrayLike) -> RadialBasisRegressor:
        """Fit to inputs ``X`` (E, d) and outputs ``Y`` (E, k) or (E,); returns ``self``."""
        kernel = check_choice(self.kernel, "kernel", KERNELS)
        mode = check_choice(self.mode, "mode", MODES)
        width = None if self.width is None else check_positive(self.width, "width")
        smoothing = check_nonnegative(self.smoothing, "smoothing")
        inputs = check_array(X, "X", shape=(None, None))
        count, dims = inputs.shape
        if count < 1 or dims < 1:
            raise InvalidInputError(f"X must have at least one row and one column, got shape {inputs.shape}")
        outputs = check_array(Y, "Y")
        self._single_output = outputs.ndim == 1
        outputs = outputs[:, None] if outputs.ndim == 1 else outputs
        if outputs.ndim != 2 or outputs.shape[0] != count:
            raise InvalidInputError(
                f"Y must have shape ({count}, k) or ({count},), one row per row of X; got shape {outputs.shape}"
            )
        center = inputs.mean(axis=0)
        spread = self._spread(inputs)
        points = (inputs - center) / spread
        pair = None if smoothing > 0 else coincident_pair(points)
        if pair is not None:
            raise InvalidInputError(
                f"rows {pair[0]} and {pair[1]} of X are equal; exact interpolation (smoothing=0) cannot pass "
                "through two different outputs at one input (drop one, or use smoothing > 0)"
            )
        widths = kernel_widths(kernel, points, width)
        if mode == "thesis":
            coefficients = self._fit_thesis(kernel, points, widths, outputs, smoothing)
        else:
            coefficients = self._fit_augmented(kernel, points, widths, outputs, smoothing)
        self._set(kernel, center, spread, points, widths, coefficients)
        return self

    def _spread(self, inputs: FloatArray) -> FloatArray:
        dims = inputs.shape[1]
        valid = f"'range', 'none' or {dims} positive numbers"
        if isinstance(self.scale, str):
            if check_choice(self.scale, "scale", SCALES) == "none":
                return np.ones(dims)
            spread = np.ptp(inputs, axis=0)
            return np.where(spread > 0, spread, 1.0)
        try:
            values = check_array(self.scale, "scale", shape=(dims,))
        except InvalidInputError as err:
            raise InvalidInputError(f"scale must be {valid}; got {describe(self.scale)} ({err})") from None
        if not np.all(values > 0):
            raise InvalidInputError(f"scale must be {valid}; got {describe(self.scale)}")
        return values

    def _set(
        self,
        kernel: str,
        center: FloatArray,
        scale: FloatArray,
        points: FloatArray,
        widths: FloatArray,
        coefficients: FloatArray,
    ) -> None:
        self.center_, self.scale_, self.points_, self.widths_ = center, scale, points, widths
        self.coefficients_ = np.ascontiguousarray(coefficients, dtype=float)
        self.n_features_in_ = int(points.shape[1])
        self.n_outputs_ = int(self.coefficients_.shape[1])
        self._kernel = kernel
        for array in (self.center_, self.scale_, self.points_, self.widths_, self.coefficients_):
            array.setflags(write=False)

    @staticmethod
    def _fit_thesis(
        kernel: str, points: FloatArray, widths: FloatArray, outputs: FloatArray, smoothing: float
    ) -> FloatArray:
        design = np.hstack([np.ones((len(points), 1)), points])  # A of eq. (3) / (8)
        # x of eq. (8) for every output at once; the pseudo-inverse is the least-squares solution (eq. 6)
        # and the minimum-norm one when there are fewer samples than inputs + 1
        linear = np.linalg.pinv(design) @ outputs
        residual = outputs - design @ linear  # Ȳ, eq. (10)
        gram = kernel_values(kernel, cdist(points, points), widths) + smoothing * np.eye(
            len(points)
        )  # eq. (11)
        radial = solve_small(gram, residual, "radial-basis (D)")  # r, eq. (12)
        return np.vstack([linear, radial])

    @classmethod
    def _fit_augmented(
        cls, kernel: str, points: FloatArray, widths: FloatArray, outputs: FloatArray, smoothing: float
    ) -> FloatArray:
        count, dims = points.shape
        poly = np.hstack([np.ones((count, 1)), points])
        determined = np.linalg.matrix_rank(poly) == dims + 1
        # the augmented system of eq. (3) for every output at once; its minimum-norm solution when the
        # inputs do not determine the polynomial (fewer than d + 1 affinely independent samples), as
        # eq. (6) takes for the thesis mode's linear part
        gram = kernel_values(kernel, cdist(points, points), widths) + smoothing * np.eye(count)
        system = np.block([[gram, poly], [poly.T, np.zeros((dims + 1, dims + 1))]])
        rhs = np.vstack([outputs, np.zeros((dims + 1, outputs.shape[1]))])
        solution = solve_small(system, rhs, "augmented RBF") if determined else np.linalg.pinv(system) @ rhs
        return np.vstack([solution[count:], solution[:count]])

    # -------------------------------------------------------------------------------- restore
    @classmethod
    def from_arrays(
        cls,
        *,
        kernel: str,
        mode: str,
        smoothing: float,
        center: ArrayLike,
        scale: ArrayLike,
        points: ArrayLike,
        widths: ArrayLike,
        coefficients: ArrayLike,
    ) -> RadialBasisRegressor:
        """A fitted regressor from its learned arrays (as a file stores them), every one checked:
        finite, consistent shapes, positive scales and widths."""
        regressor = cls(kernel=kernel, mode=mode, smoothing=smoothing)
        kernel = check_choice(kernel, "kernel", KERNELS)
        check_choice(mode, "mode", MODES)
        check_nonnegative(smoothing, "smoothing")
        z = check_array(points, "points", shape=(None, None))
        count, dims = z.shape
        spread = check_array(scale, "scale", shape=(dims,))
        parameters = check_array(widths, "widths", shape=(count,))
        for name, values in (("scale", spread), ("widths", parameters)):
            if not np.all(values > 0):
                k = int(np.argmin(values))
                raise InvalidInputError(f"{name}[{k}] is {values[k]!r}; every {name} entry must be > 0")
        c = check_array(coefficients, "coefficients", shape=(1 + dims + count, None))
        regressor._set(kernel, check_array(center, "center", shape=(dims,)), spread, z, parameters, c)
        return regressor

    # -------------------------------------------------------------------------------- predict
    def _check_fitted(self) -> None:
        if not hasattr(self, "coefficients_"):
            raise NotFittedError("this RadialBasisRegressor is not fitted yet; call fit(X, Y) first")

    def transform(self, X: ArrayLike) -> FloatArray:
        """Scaled inputs ``z = (X - center_) / scale_`` (M, d)."""
        self._check_fitted()
        inputs = check_array(X, "X", shape=(None, self.n_features_in_))
        return (inputs - self.center_) / self.scale_

    def predict_scaled(self, z: FloatArray) -> FloatArray:
        """Eq. (15) at already scaled, already checked inputs ``z`` (M, d): (M, k)."""
        radial = kernel_values(self._kernel, cdist(z, self.points_), self.widths_)
        c, dims = self.coefficients_, self.n_features_in_
        return c[0] + z @ c[1 : dims + 1] + radial @ c[dims + 1 :]

    def predict(self, X: ArrayLike) -> FloatArray:
        """Eq. (15) at inputs ``X`` (M, d): outputs (M, k), or (M,) if fitted on a 1-D ``Y``."""
        out = self.predict_scaled(self.transform(X))
        return out[:, 0] if getattr(self, "_single_output", False) else out


def features(kernel: str, z: FloatArray, points: FloatArray, widths: FloatArray) -> FloatArray:
    """Rows ``[1, z, D(z)]`` (M, 1 + d + E): the A of eq. (13) and the D of eq. (14) side by side."""
    radial = kernel_values(kernel, cdist(z, points), widths)
    return np.hstack([np.ones((len(z), 1)), z, radial])
