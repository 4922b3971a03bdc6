"""B-spline basis functions and the batched NURBS hot path.

Inputs: a degree ``p``, a clamped knot vector on [0, 1] and parameters ``s`` in [0, 1].
Outputs: dense basis matrices (value and derivatives) and, through :class:`SampledBasis`, rational
points, first and second derivatives and curvature for a whole population of curves at once.
Rate: :class:`SampledBasis` is built once per (degree, knots, samples) and its ``evaluate`` is
called thousands of times per second by the planner. State: none beyond the precomputed
(immutable) matrices.

Conventions: ``N`` curves, ``n`` control points, ``d`` spatial dimensions, ``m`` samples.
Derivatives are with respect to the curve parameter ``s`` (not arc length). Basis functions use
half-open spans [u_i, u_{i+1}) (at a knot of reduced continuity, derivatives are the right-hand
ones); ``s = 1`` belongs to the last non-empty span, so every curve is defined at its end.
"""

from __future__ import annotations

import functools
import math
import threading

import numpy as np
from numba import njit

from companion.planning.kernels import basis_band

__all__ = [
    "SampledBasis",
    "basis_matrices",
    "check_knots",
    "check_parameters",
    "clamped_uniform_knots",
    "curvature_from_derivatives",
    "rational_derivatives",
]

# Parameters this far outside [0, 1] (rounding of s = a + b and the like) are clipped, not refused.
PARAM_SLACK = 1e-12


def clamped_uniform_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Clamped uniform knot vector, shape (n_ctrl + degree + 1,), on [0, 1].

    ``degree + 1`` zeros, ``n_ctrl - degree - 1`` evenly spaced interior knots, ``degree + 1`` ones.
    """
    degree = check_degree(degree)
    if isinstance(n_ctrl, bool) or not isinstance(n_ctrl, int | np.integer):
        raise ValueError(f"n_ctrl must be an integer, got {n_ctrl!r}")
    n_ctrl = int(n_ctrl)
    if n_ctrl <= degree:
        raise ValueError(
            f"n_ctrl must exceed degree (need at least degree + 1 = {degree + 1} control "
            f"points), got n_ctrl={n_ctrl}, degree={degree}"
        )
    interior = np.arange(1, n_ctrl - degree) / (n_ctrl - degree)
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


def check_degree(degree: object) -> int:
    """Return ``degree`` as an int >= 1 or raise ValueError naming ``degree``."""
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer):
        raise ValueError(f"degree must be an integer, got {degree!r}")
    if degree < 1:
        raise ValueError(f"degree must be >= 1, got {degree}")
    return int(degree)


def check_knots(knots: object, n_ctrl: int, degree: int) -> np.ndarray:
    """Validate a clamped knot vector on [0, 1] for ``n_ctrl`` points of ``degree``.

    Returns a read-only float copy, shape (n_ctrl + degree + 1,). Raises ValueError naming
    ``knots`` for a wrong length, NaN/inf, decreasing values, a domain other than [0, 1], ends that
    are not clamped (multiplicity degree + 1) or an interior knot of multiplicity > degree.
    """
    try:
        k = np.array(knots, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"knots must be a 1-D array of floats: {exc}") from None
    expected = n_ctrl + degree + 1
    if k.ndim != 1 or k.shape[0] != expected:
        raise ValueError(
            f"knots must have shape ({expected},) = n_ctrl + degree + 1 for n_ctrl={n_ctrl}, "
            f"degree={degree}; got shape {k.shape}"
        )
    code = _knots_code(k, int(degree)) if k.size else 3  # (3: k[0] raises IndexError)
    if code == 1:
        raise ValueError("knots must be finite (found NaN or inf)")
    if code == 2:
        raise ValueError("knots must be non-decreasing")
    if code == 3:
        raise ValueError(f"knots must span [0, 1], got [{k[0]}, {k[-1]}]")
    if code == 4:
        raise ValueError(
            f"knots must be clamped: the first and last degree + 1 = {degree + 1} knots must "
            "equal 0 and 1"
        )
    if code == 5:
        raise ValueError(
            f"knots: interior knot multiplicity must be <= degree = {degree} "
            "(and interior knots strictly inside (0, 1))"
        )
    k.setflags(write=False)
    return k


@njit(cache=True)
def _knots_code(k, degree):
    """Which of :func:`check_knots` 's tests a 1-D float knot vector fails first (0: none):
    1 not finite, 2 decreasing, 3 not on [0, 1], 4 ends not clamped, 5 an interior knot of
    multiplicity > degree or at 0 or 1. One pass instead of a dozen numpy calls."""
    n = k.shape[0]
    for i in range(n):
        if not math.isfinite(k[i]):
            return 1
    for i in range(n - 1):
        if k[i + 1] - k[i] < 0.0:
            return 2
    if k[0] != 0.0 or k[n - 1] != 1.0:
        return 3
    for x in k[: degree + 1]:
        if x != 0.0:
            return 4
    for x in k[-degree - 1 :]:
        if x != 1.0:
            return 4
    interior = k[degree + 1 : -degree - 1]
    run = 0
    for i in range(interior.shape[0]):
        x = interior[i]
        if x == 0.0 or x == 1.0:
            return 5
        run = run + 1 if i and x == interior[i - 1] else 1
        if run > degree:
            return 5
    return 0


def check_parameters(s: object, name: str = "s") -> np.ndarray:
    """Return ``s`` as a float array (any shape) in [0, 1], or raise ValueError naming ``name``.

    Values within 1e-12 of the domain are clipped onto it (rounding slack).
    """
    try:
        arr = np.asarray(s, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a float or an array of floats: {exc}") from None
    if arr.ndim == 1:  # one compiled pass (the same tests, np.clip's result)
        code, out = _clip_parameters(arr, -PARAM_SLACK, 1.0 + PARAM_SLACK)
        if code == 0:
            return out
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (found NaN or inf)")
    if arr.size and (arr.min() < -PARAM_SLACK or arr.max() > 1.0 + PARAM_SLACK):
        raise ValueError(f"{name} must lie in [0, 1], got values in [{arr.min()}, {arr.max()}]")
    return np.clip(arr, 0.0, 1.0)


@njit(cache=True)
def _clip_parameters(s, lo, hi):
    """(0, ``np.clip(s, 0.0, 1.0)``) of a 1-D float array within [lo, hi] and finite, else
    (1, s) (the caller raises). numpy clips with scalar bounds as (x < 0 ? 0 : x), then
    (> 1 ? 1 :), so a -0.0 stays."""
    n = s.shape[0]
    for i in range(n):
        x = s[i]
        if not (math.isfinite(x) and lo <= x <= hi):
            return 1, s.copy()
    out = np.empty(n)
    for i in range(n):
        x = s[i]
        y = 0.0 if x < 0.0 else x
        out[i] = 1.0 if y > 1.0 else y
    return 0, out


def basis_matrices(degree: int, knots: np.ndarray, s: np.ndarray, max_order: int) -> np.ndarray:
    """Dense basis values and derivatives, shape (max_order + 1, m, n).

    ``out[k, j, i]`` is the k-th derivative of N_{i,p} at ``s[j]``, n = len(knots) - degree - 1.
    ``knots`` and ``s`` (shape (m,)) are assumed validated; orders above ``degree`` are zero.
    The band of :func:`companion.planning.kernels.basis_band` (compiled Cox-de Boor), spread
    over the n columns; the tests hold it to scipy's BSpline with identity coefficients.
    """
    first, values = basis_band_of(degree, knots, s, max_order)
    return dense_from_band(first, values, knots.shape[0] - degree - 1)


def basis_band_of(
    degree: int, knots: np.ndarray, s: np.ndarray, max_order: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`companion.planning.kernels.basis_band` on validated ``knots`` and ``s`` (m,)."""
    s = np.ascontiguousarray(np.asarray(s, dtype=float).reshape(-1))
    return basis_band(int(degree), np.ascontiguousarray(knots, dtype=float), s, int(max_order))


def dense_from_band(first: np.ndarray, values: np.ndarray, n_ctrl: int) -> np.ndarray:
    """(orders, m, n_ctrl) with the band ``values`` (orders, m, width) at columns first[j]..."""
    return _dense_kernel(np.asarray(first, dtype=np.int64), np.asarray(values, dtype=float), n_ctrl)


@njit(cache=True)
def _dense_kernel(first, values, n_ctrl):
    """``dense_from_band``: zeros with ``values[o, j, b]`` at ``[o, j, first[j] + b]``."""
    orders, m, width = values.shape
    out = np.zeros((orders, m, n_ctrl))
    for o in range(orders):
        for j in range(m):
            for b in range(width):
                out[o, j, first[j] + b] = values[o, j, b]
    return out


@njit(cache=True)
def _quotient_kernel(R4, d):
    """Rational points and derivatives (3, m, d, N) from the homogeneous sums R4 (3, m,
    d + 1, N): ``SampledBasis.evaluate`` 's quotient rule, element by element in the same
    order (C = A / w, D1 = A' / w - r1 C, D2 = A'' / w - 2 r1 D1 - r2 C, r = w^(k) / w)."""
    _, m, _, N = R4.shape
    out = np.empty((3, m, d, N))
    for j in range(m):
        for i in range(N):
            inv = 1.0 / R4[0, j, d, i]
            r1 = R4[1, j, d, i] * inv
            r2 = R4[2, j, d, i] * inv
            for c in range(d):
                C = R4[0, j, c, i] * inv
                D1 = R4[1, j, c, i] * inv
                D1 -= r1 * C
                D2 = R4[2, j, c, i] * inv
                D2 -= (r1 * 2.0) * D1
                D2 -= r2 * C
                out[0, j, c, i] = C
                out[1, j, c, i] = D1
                out[2, j, c, i] = D2
    return out


def rational_derivatives(homogeneous: np.ndarray) -> list[np.ndarray]:
    """Rational derivatives from homogeneous ones.

    ``homogeneous`` has shape (K + 1, ..., d + 1): the k-th derivative of (w·C, w) along axis 0.
    Returns [C, C', ..., C^(K)], each (..., d), by the generalised quotient rule
    C^(k) = (A^(k) - sum_{i=1..k} binom(k, i) w^(i) C^(k-i)) / w.
    """
    if homogeneous.ndim == 3 and homogeneous.dtype == np.float64:  # one compiled pass
        return list(_rational_kernel(homogeneous))
    a = homogeneous[..., :-1]
    w = homogeneous[..., -1:]
    inv_w = 1.0 / w[0]
    ders: list[np.ndarray] = []
    for k in range(homogeneous.shape[0]):
        v = a[k].copy()
        binom = 1.0
        for i in range(1, k + 1):
            binom = binom * (k - i + 1) / i
            v -= binom * w[i] * ders[k - i]
        ders.append(v * inv_w)
    return ders


@njit(cache=True)
def _rational_kernel(H):
    """:func:`rational_derivatives` of (K + 1, m, d + 1) homogeneous derivatives: the same
    quotient rule, term by term in the same order, (K + 1, m, d)."""
    K1, m, d1 = H.shape
    d = d1 - 1
    out = np.empty((K1, m, d))
    for j in range(m):
        inv = 1.0 / H[0, j, d]
        for k in range(K1):
            for c in range(d):
                v = H[k, j, c]
                binom = 1.0
                for i in range(1, k + 1):
                    binom = binom * (k - i + 1) / i
                    v -= binom * H[i, j, d] * out[k - i, j, c]
                out[k, j, c] = v * inv
    return out


def curvature_from_derivatives(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Unsigned curvature |C' x C''| / |C'|^3 (1/m), shape d1.shape[:-1].

    ``d1``, ``d2``: (..., d) first and second derivatives with respect to any parameter, d = 2 or
    3 (other d use Lagrange's identity |a x b|^2 = |a|^2 |b|^2 - (a . b)^2). Where |C'| = 0 the
    curvature is undefined and reported as +inf (a cusp violates any curvature bound).
    """
    d1 = np.asarray(d1, dtype=float)
    d2 = np.asarray(d2, dtype=float)
    if d1.shape != d2.shape or d1.ndim < 1:
        raise ValueError(f"d1 and d2 must have the same shape (..., d), got {d1.shape}, {d2.shape}")
    dim = d1.shape[-1]
    if dim == 2:
        cross = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])
        speed2 = d1[..., 0] ** 2 + d1[..., 1] ** 2
    elif dim == 3:
        cross = np.linalg.norm(np.cross(d1, d2), axis=-1)
        speed2 = np.einsum("...i,...i->...", d1, d1)
    else:
        speed2 = np.einsum("...i,...i->...", d1, d1)
        bb = np.einsum("...i,...i->...", d2, d2)
        ab = np.einsum("...i,...i->...", d1, d2)
        cross = np.sqrt(np.maximum(speed2 * bb - ab * ab, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = cross / (speed2 * np.sqrt(speed2))
    cusp = speed2 == 0.0
    if np.any(cusp):
        kappa = np.where(cusp, np.inf, kappa)
    return kappa


class SampledBasis:
    """Basis functions of one (degree, knots) pair at fixed samples, for batched evaluation.

    ``SampledBasis(degree, knots, s)`` with ``knots`` clamped on [0, 1] (shape (n + degree + 1,))
    and ``s`` (m,) in [0, 1] precomputes the (m, n) matrices of basis values and first and second
    derivatives once. :meth:`evaluate` then maps a population of control polygons to rational
    points and derivatives with one matrix product. Attributes: ``degree``, ``knots``, ``s``,
    ``n_ctrl``, ``matrices`` (3, m, n), ``band`` (first column (m,), values (3, m, degree
    + 1)) (all read-only).

    The three returned arrays are fresh (later calls never overwrite them) but are strided views
    of one block laid out (3, m, d, N); use ``np.ascontiguousarray`` if a consumer needs C order.
    Scratch buffers are per thread, so one instance may be shared between threads.
    """

    def __init__(self, degree: int, knots: object, s: object, *, check: bool = True) -> None:
        if not check:  # trusted: a curve's validated knots and samples in [0, 1]
            self.degree = int(degree)
            self.knots = np.asarray(knots, dtype=float)
            self.s = np.asarray(s, dtype=float)
            self.n_ctrl = self.knots.shape[0] - self.degree - 1
            self._finish()
            return
        degree = check_degree(degree)
        try:
            k_len = len(knots)  # type: ignore[arg-type]
        except TypeError:
            raise ValueError(f"knots must be a 1-D array, got {knots!r}") from None
        n_ctrl = k_len - degree - 1
        if n_ctrl <= degree:
            raise ValueError(
                f"knots: length {k_len} gives n = {n_ctrl} control points for degree {degree}; "
                f"need at least degree + 1 = {degree + 1}"
            )
        self.degree = degree
        self.knots = check_knots(knots, n_ctrl, degree)
        s_arr = check_parameters(s, "s")
        if s_arr.ndim != 1 or s_arr.size == 0:
            raise ValueError(f"s must be a non-empty 1-D array, got shape {s_arr.shape}")
        s_arr.setflags(write=False)
        self.s = s_arr
        self.n_ctrl = n_ctrl
        self._finish()

    @classmethod
    def _from_band(
        cls, degree: int, knots: np.ndarray, s: np.ndarray, first: np.ndarray, band: np.ndarray
    ) -> SampledBasis:
        """``SampledBasis(degree, knots, s, check=False)`` with its band (``basis_band(degree,
        knots, s, 2)``) already computed (by a caller's compiled pass)."""
        self = object.__new__(cls)
        self.degree = int(degree)
        self.knots = np.asarray(knots, dtype=float)
        self.s = s  # the caller's float array, as it is
        self.n_ctrl = self.knots.shape[0] - self.degree - 1
        first.setflags(write=False)
        band.setflags(write=False)
        self.band = (first, band)
        self._local = threading.local()
        return self

    def _finish(self) -> None:
        first, band = basis_band_of(self.degree, self.knots, self.s, 2)
        first.setflags(write=False)
        band.setflags(write=False)
        self.band = (first, band)  # (m,) first non-zero column, (3, m, degree + 1) its values
        self._local = threading.local()

    @functools.cached_property
    def matrices(self) -> np.ndarray:
        """(3, m, n) dense basis values and derivatives (built at first use: the planner's
        problems mostly use the band)."""
        mats = dense_from_band(*self.band, self.n_ctrl)
        mats.setflags(write=False)
        return mats

    @functools.cached_property
    def _stacked(self) -> np.ndarray:
        """(3m, n) for one GEMM over the whole population."""
        return np.ascontiguousarray(self.matrices.reshape(3 * self.n_samples, self.n_ctrl))

    def points(self, control_points: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """The points (m, d) of one curve (control points (n, d), weights (n,), trusted) at
        the samples, from the band."""
        first, band = self.band
        cols = first[:, None] + np.arange(band.shape[2])[None, :]  # (m, width)
        w = np.asarray(weights, dtype=float)
        hw = band[0] * w[cols]
        return (
            np.einsum("mb,mbd->md", hw, np.asarray(control_points, dtype=float)[cols])
            / (hw.sum(axis=1)[:, None])
        )

    @property
    def n_samples(self) -> int:
        return int(self.s.shape[0])

    def _check(self, control_points: np.ndarray, weights: np.ndarray) -> None:
        n = self.n_ctrl
        if control_points.ndim != 3 or control_points.shape[1] != n or control_points.shape[2] < 1:
            raise ValueError(
                f"control_points must have shape (N, {n}, d), got {control_points.shape}"
            )
        if weights.shape != control_points.shape[:2]:
            raise ValueError(
                f"weights must have shape {control_points.shape[:2]} (N, n), got {weights.shape}"
            )
        if not np.isfinite(control_points).all():
            raise ValueError("control_points must be finite (found NaN or inf)")
        if not (weights > 0.0).all() or not np.isfinite(weights).all():
            raise ValueError("weights must be finite and > 0")

    def evaluate(
        self, control_points: object, weights: object, *, check: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points and first/second rational derivatives of N curves at the m samples.

        ``control_points`` (N, n, d), ``weights`` (N, n) > 0. Returns ``(points, d1, d2)``, each
        (N, m, d), derivatives w.r.t. s. ``check=False`` skips validation (trusted callers).
        """
        P = np.asarray(control_points, dtype=float)
        w = np.asarray(weights, dtype=float)
        if check:
            self._check(P, w)
        N, n, d = P.shape
        m = self.n_samples
        H, R, _ = self._scratch(N, d)
        # Homogeneous control points laid out (n, d + 1, N) so that one GEMM serves all curves
        # and the quotient rule below runs over contiguous rows of N curves. Large temporaries
        # live in per-thread scratch buffers: fresh ones per call would cost more than the maths.
        wt = w.T
        np.multiply(P.transpose(1, 2, 0), wt[:, None, :], out=H[:, :d, :])
        H[:, d, :] = wt
        np.matmul(self._stacked, H.reshape(n, (d + 1) * N), out=R)
        # the quotient rule, one compiled pass: C = A / w, D1 = A' / w - (w' / w) C,
        # D2 = A'' / w - 2 (w' / w) D1 - (w'' / w) C
        out = _quotient_kernel(R.reshape(3, m, d + 1, N), d)
        res = out.transpose(0, 3, 1, 2)  # (3, N, m, d) views
        return res[0], res[1], res[2]

    def _scratch(self, N: int, d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        local = self._local
        key = (N, d)
        if getattr(local, "key", None) != key:
            n, m = self.n_ctrl, self.n_samples
            local.buffers = (
                np.empty((n, d + 1, N)),
                np.empty((3 * m, (d + 1) * N)),
                np.empty((m, d, N)),
            )
            local.key = key
        return local.buffers

    @staticmethod
    def curvature_from_derivatives(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
        """Unsigned curvature (N, m) from ``d1``, ``d2`` (N, m, d); see the module function."""
        return curvature_from_derivatives(d1, d2)
