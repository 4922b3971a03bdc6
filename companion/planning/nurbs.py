"""Clamped NURBS curves on [0, 1]: evaluation, derivatives, curvature, length, split, projection.

Inputs: control points (n, d) in metres (planning uses d = 2, (north_m, east_m), or d = 3 NED),
positive weights (n,), a degree 1 <= p < n and a clamped knot vector on [0, 1] (default: clamped
uniform). Outputs: points (metres); derivatives with respect to the curve parameter s (metres
per unit s, per unit s^2); curvature (1/m); arc length (metres); parameters s in [0, 1].
Rate: per-curve work (a replan cut, a projection, guidance sampling), typically 0.05-2 ms per
call; populations go through the batched path. State: a :class:`NurbsCurve` is immutable (its
arrays are read-only); every operation returns new objects.

The batched hot path (a whole population of curves at fixed samples) is
:class:`~companion.planning.basis.SampledBasis`; the paper's end-orientation construction is in
:mod:`companion.planning.orientation`. Both are re-exported here.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.interpolate import BSpline

from companion.planning.basis import (
    SampledBasis,
    check_degree,
    check_knots,
    check_parameters,
    clamped_uniform_knots,
    curvature_from_derivatives,
    rational_derivatives,
)
from companion.planning.orientation import end_orientation_points, oriented_control_points

__all__ = [
    "NurbsCurve",
    "SampledBasis",
    "clamped_uniform_knots",
    "curvature_from_derivatives",
    "end_orientation_points",
    "oriented_control_points",
]

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(10)
_LENGTH_BUDGET = 1e-10  # summed local error estimates stay below this fraction of the length
_MAX_ROUNDS = 40
_MAX_INTERVALS = 2048  # live intervals of the length quadrature (converging ones need a few)


@dataclass(frozen=True, eq=False)
class NurbsCurve:
    """A clamped NURBS curve C(s), s in [0, 1].

    ``control_points`` (n, d), ``weights`` (n,) > 0 (None: all ones, i.e. a B-spline), ``degree``
    1 <= p < n, ``knots`` (n + p + 1,) clamped on [0, 1] (None: :func:`clamped_uniform_knots`).
    Bad input raises ValueError naming the argument.
    """

    control_points: np.ndarray
    weights: np.ndarray | None = None
    degree: int = 3
    knots: np.ndarray | None = None
    _homogeneous: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        try:
            P = np.array(self.control_points, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"control_points must be an (n, d) array of floats: {exc}") from None
        if P.ndim != 2 or P.shape[1] < 1:
            raise ValueError(f"control_points must have shape (n, d), got {P.shape}")
        if not _all_finite(P):
            raise ValueError("control_points must be finite (found NaN or inf)")
        n = P.shape[0]
        degree = check_degree(self.degree)
        if degree >= n:
            raise ValueError(
                f"degree must be < number of control points ({n}), got degree={degree}"
            )
        if self.weights is None:
            w = np.ones(n)
        else:
            try:
                w = np.array(self.weights, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"weights must be an (n,) array of floats: {exc}") from None
            if w.shape != (n,):
                raise ValueError(f"weights must have shape ({n},), got {w.shape}")
            code = _weights_code(w)
            if code == 1:
                raise ValueError("weights must be finite (found NaN or inf)")
            if code == 2:
                raise ValueError(f"weights must be > 0, got min {w.min()}")
        if self.knots is None:
            knots = clamped_uniform_knots(n, degree)
            knots.setflags(write=False)
        else:
            knots = check_knots(self.knots, n, degree)
        P.setflags(write=False)
        w.setflags(write=False)
        H = _homogeneous_of(P, w)  # [P * w[:, None], w[:, None]]
        H.setflags(write=False)
        object.__setattr__(self, "control_points", P)
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "degree", degree)
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "_homogeneous", H)

    @classmethod
    def _trusted(cls, P: object, w: object, degree: int, knots: object) -> NurbsCurve:
        """A curve from arrays or nested lists this module computed itself (a split, a knot
        insertion): the same object the constructor builds, without re-validating what is
        valid by construction (the per-replan cut builds two curves at 10 Hz)."""
        P = np.array(P, dtype=float)
        w = np.array(w, dtype=float)
        return cls._owned(P, w, degree, np.array(knots, dtype=float), _homogeneous_of(P, w))

    @classmethod
    def _owned(
        cls, P: np.ndarray, w: np.ndarray, degree: int, knots: np.ndarray, H: np.ndarray
    ) -> NurbsCurve:
        """:meth:`_trusted` of fresh float arrays this module computed (a compiled split),
        taken as they are: ``H`` is ``[P * w[:, None], w[:, None]]``."""
        self = object.__new__(cls)
        for a in (P, w, knots, H):
            a.setflags(write=False)
        object.__setattr__(self, "control_points", P)
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "degree", int(degree))
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "_homogeneous", H)
        return self

    @property
    def _spline(self) -> BSpline:
        """scipy's compiled de Boor evaluation of the homogeneous curve (w C, w) and its
        derivatives, built on first use (many cut pieces are never evaluated)."""
        spline = self.__dict__.get("_spline_cache")
        if spline is None:  # the curve's arrays are valid (and contiguous) by construction
            spline = BSpline.construct_fast(
                self.knots, self._homogeneous, self.degree, extrapolate=False
            )
            object.__setattr__(self, "_spline_cache", spline)
        return spline

    def __reduce__(self):
        # Rebuild through the constructor (validation, read-only arrays, the cached spline).
        return (NurbsCurve, (self.control_points, self.weights, self.degree, self.knots))

    # ------------------------------------------------------------------ basic queries
    @property
    def dimension(self) -> int:
        return int(self.control_points.shape[1])

    @property
    def n_ctrl(self) -> int:
        return int(self.control_points.shape[0])

    def _ders(self, s: np.ndarray, order: int) -> list[np.ndarray]:
        """[C, C', ..., C^(order)] at flat s (m,), each (m, d)."""
        spline = self._spline
        homogeneous = np.empty((order + 1, s.shape[0], self._homogeneous.shape[1]))
        for k in range(order + 1):
            homogeneous[k] = spline(s, nu=k)
        return rational_derivatives(homogeneous)

    def derivatives(self, s: object, order: int = 2) -> list[np.ndarray]:
        """[C(s), C'(s), ..., C^(order)(s)], each of shape s.shape + (d,)."""
        if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
            raise ValueError(f"order must be an integer >= 0, got {order!r}")
        arr = check_parameters(s)
        ders = self._ders(arr.reshape(-1), int(order))
        return [x.reshape(arr.shape + (self.dimension,)) for x in ders]

    def evaluate(self, s: object) -> np.ndarray:
        """C(s): scalar s -> (d,), array s (m,) -> (m, d)."""
        return self.derivatives(s, 0)[0]

    def derivative(self, s: object, order: int = 1) -> np.ndarray:
        """d^k C / ds^k (exact rational derivative), shape as :meth:`evaluate`; order >= 0."""
        return self.derivatives(s, order)[-1]

    def curvature(self, s: object) -> np.ndarray | float:
        """Unsigned curvature kappa = |C' x C''| / |C'|^3 (1/m), shape s.shape; +inf at a cusp."""
        _, d1, d2 = self.derivatives(s, 2)
        kappa = curvature_from_derivatives(d1, d2)
        return float(kappa) if kappa.ndim == 0 else kappa

    def sampled_basis(self, s: object) -> SampledBasis:
        """The batched evaluator for this curve's degree and knots at samples ``s`` (m,)."""
        return SampledBasis(self.degree, self.knots, s)

    # ------------------------------------------------------------------ length
    def _speed(self, s: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self._ders(s.reshape(-1), 1)[1], axis=1).reshape(s.shape)

    def length(self, s0: float = 0.0, s1: float = 1.0) -> float:
        """Arc length (m) between parameters s0 <= s1 in [0, 1].

        Adaptive Gauss-Legendre quadrature of |C'(s)|: each knot span starts as one interval; an
        interval is accepted when the 10-point rule on it agrees with the rule on its two halves
        to within its share of a 1e-10 relative budget, else it is halved (all intervals of a
        round are evaluated in one batch). Accurate to well below 1e-6 relative. Where rounding
        noise in |C'| exceeds the budget (a very short span far from the origin) the halving
        stops at ``_MAX_INTERVALS`` live intervals and their halves' sum is taken. The whole
        curve's length is computed once and remembered (the curve is immutable).
        """
        a0 = _scalar_parameter(s0, "s0")
        b0 = _scalar_parameter(s1, "s1")
        if b0 < a0:
            raise ValueError(f"s0 must be <= s1, got s0={a0}, s1={b0}")
        if b0 == a0:
            return 0.0
        if a0 == 0.0 and b0 == 1.0:
            whole = self.__dict__.get("_length_cache")
            if whole is None:
                whole = self._length(a0, b0)
                object.__setattr__(self, "_length_cache", whole)
            return whole
        return self._length(a0, b0)

    def _length(self, a0: float, b0: float) -> float:
        edges = _span_edges(self.knots, a0, b0)  # a0, the distinct knots inside, b0
        a, b = edges[:-1], edges[1:]
        total = 0.0
        budget = None
        for _ in range(_MAX_ROUNDS):
            mid = 0.5 * (a + b)
            # One batch: the rule on [a, b] and on both halves (3 x 10 nodes per interval).
            est = self._gauss(np.concatenate([a, a, mid]), np.concatenate([b, mid, b]))
            third = est.shape[0] // 3  # np.split(est, 3)
            coarse, left, right = est[:third], est[third : 2 * third], est[2 * third :]
            fine = left + right
            if budget is None:
                budget = _LENGTH_BUDGET * float(fine.sum()) / (b0 - a0)
            ok = np.abs(fine - coarse) <= budget * (b - a)
            total += float(fine[ok].sum())
            if ok.all():
                return total
            if 2 * int((~ok).sum()) > _MAX_INTERVALS:
                # What is left is rounding noise, not the rule's error (a span 1e-4 wide at
                # 1e3 m from the origin gives |C'| to ~1e-9 only): halving cannot meet the
                # budget and would double the work each round. The halves' sum stands.
                return total + float(fine[~ok].sum())
            a, b, mid = a[~ok], b[~ok], mid[~ok]
            a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
        return total + float(self._gauss(a, b).sum())

    def _gauss(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        half = 0.5 * (b - a)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * _GL_NODES[None, :]
        return half * (self._speed(nodes) @ _GL_WEIGHTS)

    def parameter_at_length(self, length_m: float) -> float:
        """The parameter s with length(0, s) = length_m (clipped to the curve's length).

        Safeguarded Newton (ds = residual / |C'(s)|) inside a shrinking bracket; 1e-9 relative.
        """
        target = float(length_m)
        if not np.isfinite(target):
            raise ValueError(f"length_m must be finite, got {length_m!r}")
        total = self.length()
        if target <= 0.0:
            return 0.0
        if target >= total:
            return 1.0
        lo, hi = 0.0, 1.0
        s, length_s = 0.0, 0.0  # current iterate and length(0, s)
        guess = target / total
        for _ in range(60):
            # Update length(0, s) incrementally: only the piece between iterates is integrated.
            if guess >= s:
                length_s += self.length(s, guess)
            else:
                length_s -= self.length(guess, s)
            s = guess
            residual = length_s - target
            if abs(residual) <= 1e-9 * total:
                break
            if residual > 0.0:
                hi = s
            else:
                lo = s
            speed = float(self._speed(np.array([s]))[0])
            step = s - residual / speed if speed > 0.0 else -1.0
            guess = step if lo < step < hi else 0.5 * (lo + hi)
        return s

    # ------------------------------------------------------------------ split
    def split(self, s: float) -> tuple[NurbsCurve, NurbsCurve]:
        """Cut at 0 < s < 1 by exact knot insertion; both halves reparametrised to [0, 1].

        Returns (a, b) with a(t) = C(s t) and b(t) = C(s + (1 - s) t). The knot s is inserted
        until its multiplicity equals the degree (Boehm's algorithm on homogeneous points), so
        the two control polygons reproduce the original curve exactly (to rounding). One
        compiled pass (:func:`_split_kernel`; the per-replan cut calls this at 10 Hz).
        """
        u = _scalar_parameter(s, "s")
        if not 0.0 < u < 1.0:
            raise ValueError(f"s must lie strictly inside (0, 1) to split, got {u}")
        p = self.degree
        PL, wL, UL, HL, PR, wR, UR, HR = _split_kernel(self._homogeneous, self.knots, p, u)
        return NurbsCurve._owned(PL, wL, p, UL, HL), NurbsCurve._owned(PR, wR, p, UR, HR)

    def insert_knot(self, u: float) -> NurbsCurve:
        """The same curve with the knot ``u`` (0 < u < 1) inserted once (Boehm's algorithm):
        one control point more, the geometry unchanged (to rounding). Refused (ValueError)
        where ``u`` already has multiplicity ``degree``."""
        u = _scalar_parameter(u, "u")
        if not 0.0 < u < 1.0:
            raise ValueError(f"u must lie strictly inside (0, 1), got {u}")
        p, U = self.degree, self.knots.tolist()
        mult = U.count(u)
        if mult >= p:
            raise ValueError(f"u = {u} already has multiplicity {mult} = degree")
        k = bisect.bisect_right(U, u) - 1
        Q = _insert_knot(self._homogeneous.tolist(), U, p, u, k, mult, 1)
        return _from_homogeneous(Q, p, U[: k + 1] + [u] + U[k + 1 :])

    # ------------------------------------------------------------------ projection
    def closest_parameter(
        self, point: object, s_hint: float | None = None, window: float = 0.25
    ) -> float:
        """Parameter of the curve point nearest to ``point`` (d,).

        Global search: on a grid (16 samples per knot span, at least 129) the sign changes of
        g(s) = C'(s).(C(s) - q) bracket the local minima of the distance; the four nearest are
        refined by safeguarded Newton (bisection when Newton leaves its bracket), and the best of
        them, the nearest grid point and the two ends wins, so an end is returned exactly when
        it is nearest. With ``s_hint`` the search is restricted to [s_hint - window,
        s_hint + window] (continuity when tracking a moving point along a curve that comes back
        near itself).
        """
        try:
            q = np.array(point, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"point must be a ({self.dimension},) array: {exc}") from None
        if q.shape != (self.dimension,):
            raise ValueError(f"point must have shape ({self.dimension},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("point must be finite (found NaN or inf)")
        lo, hi = 0.0, 1.0
        if s_hint is not None:
            hint = _scalar_parameter(s_hint, "s_hint")
            if not (np.isfinite(window) and window > 0.0):
                raise ValueError(f"window must be finite and > 0, got {window!r}")
            lo, hi = max(0.0, hint - window), min(1.0, hint + window)
        n_spans = int(np.count_nonzero(np.diff(self.knots) > 0.0))
        grid = np.linspace(lo, hi, max(129, 16 * n_spans + 1))
        c, d1 = self._ders(grid, 1)
        diff = c - q
        dist2 = np.sum(diff * diff, axis=1)
        g = np.sum(d1 * diff, axis=1)  # (1/2) d|C - q|^2 / ds
        # A sign change - -> + of g between grid points brackets a local minimum of the distance.
        idx = np.flatnonzero((g[:-1] < 0.0) & (g[1:] >= 0.0))
        idx = idx[np.argsort(np.minimum(dist2[idx], dist2[idx + 1]), kind="stable")[:4]]
        cands = [grid[[0, -1, int(np.argmin(dist2))]]]
        if idx.size:
            start = np.where(dist2[idx] <= dist2[idx + 1], grid[idx], grid[idx + 1])
            cands.append(_refine_projection(self, q, grid[idx], grid[idx + 1], start))
        cands = np.concatenate(cands)
        d2 = np.sum((self._ders(cands, 0)[0] - q) ** 2, axis=1)
        return float(cands[int(np.argmin(d2))])


@njit(cache=True)
def _span_edges(knots, a0, b0):
    """``np.concatenate([[a0], np.unique(knots[(knots > a0) & (knots < b0)]), [b0]])`` for
    sorted knots (a validated curve's): the distinct knots strictly inside, in order."""
    out = np.empty(knots.shape[0] + 2)
    out[0] = a0
    cnt = 1
    for x in knots:
        if a0 < x < b0 and (cnt == 1 or x != out[cnt - 1]):
            out[cnt] = x
            cnt += 1
    out[cnt] = b0
    return out[: cnt + 1].copy()


@njit(cache=True)
def _all_finite(P):
    """``np.all(np.isfinite(P))`` of an (n, d) float array."""
    for i in range(P.shape[0]):
        for c in range(P.shape[1]):
            if not math.isfinite(P[i, c]):
                return False
    return True


@njit(cache=True)
def _weights_code(w):
    """The first weight test failed (0 none): 1 not finite (any), 2 not > 0 (any)."""
    for x in w:
        if not math.isfinite(x):
            return 1
    for x in w:
        if not x > 0.0:
            return 2
    return 0


@njit(cache=True)
def _homogeneous_of(P, w):
    """``np.concatenate([P * w[:, None], w[:, None]], axis=1)``."""
    n, d = P.shape
    H = np.empty((n, d + 1))
    for i in range(n):
        for c in range(d):
            H[i, c] = P[i, c] * w[i]
        H[i, d] = w[i]
    return H


def _scalar_parameter(value: object, name: str) -> float:
    if type(value) is float and 0.0 < value <= 1.0:
        return value  # what check_parameters returns for it (0 takes the long way: -0.0 -> 0.0)
    arr = check_parameters(value, name)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got shape {arr.shape}")
    return float(arr)


def _insert_knot(
    Pw: list[list[float]], U: list[float], p: int, u: float, k: int, mult: int, r: int
) -> list[list[float]]:
    """Insert knot u r times (Piegl & Tiller, The NURBS Book, A5.1) into homogeneous points Pw.

    ``Pw`` (n rows of d + 1) and the knots ``U`` as Python floats (a curve has a dozen control
    points: scalar arithmetic is cheaper than numpy's on such small arrays, and each new point
    is the same IEEE expression alpha * P[i + 1] + (1 - alpha) * P[i] either way). ``k`` is the
    span index (U[k] <= u < U[k + 1]) and ``mult`` the existing multiplicity of u. Returns the
    new homogeneous control points, n + r rows (rows may be shared with ``Pw``: never mutated).
    """
    n = len(Pw)
    if r == 0:
        return list(Pw)
    Q: list = [None] * (n + r)
    Q[: k - p + 1] = Pw[: k - p + 1]
    Q[k - mult + r :] = Pw[k - mult :]
    R = Pw[k - p : k - mult + 1]
    L = k - p
    for j in range(1, r + 1):
        L = k - p + j
        for i in range(p - j - mult + 1):
            alpha = (u - U[L + i]) / (U[i + k + 1] - U[L + i])
            beta = 1.0 - alpha
            R[i] = [alpha * b + beta * a for a, b in zip(R[i], R[i + 1], strict=True)]
        Q[L] = R[0]
        Q[k + r - j - mult] = R[p - j - mult]
    Q[L + 1 : k - mult] = R[1 : k - mult - L]
    return Q


@njit(cache=True)
def _half(Q, lo, hi, knots):
    """Rows lo..hi - 1 of homogeneous points ``Q`` as a curve's arrays: (P = (w P) / w, w,
    knots, H = [P w, w]) (what :func:`_from_homogeneous` and ``_trusted`` compute)."""
    n = hi - lo
    d = Q.shape[1] - 1
    P = np.empty((n, d))
    w = np.empty(n)
    H = np.empty((n, d + 1))
    for i in range(n):
        wi = Q[lo + i, d]
        w[i] = wi
        for c in range(d):
            P[i, c] = Q[lo + i, c] / wi
            H[i, c] = P[i, c] * wi
        H[i, d] = wi
    return P, w, knots, H


@njit(cache=True)
def _split_kernel(Pw, U, p, u):
    """:meth:`NurbsCurve.split` at 0 < u < 1 of the curve with homogeneous points ``Pw`` (n,
    d + 1) and knots ``U``: both halves' (P, w, knots, H). Boehm's insertion as
    :func:`_insert_knot` (each new point alpha * P[i + 1] + (1 - alpha) * P[i]), then the
    knots of both halves as the list form computes them, in one compiled pass."""
    n, d1 = Pw.shape
    nk = U.shape[0]
    k = -1  # bisect_right(U, u) - 1
    mult = 0
    for i in range(nk):
        if U[i] <= u:
            k = i
        if U[i] == u:
            mult += 1
    r = max(p - mult, 0)
    Q = np.empty((n + r, d1))
    if r == 0:
        Q[:, :] = Pw
    else:
        for i in range(k - p + 1):
            Q[i] = Pw[i]
        for i in range(k - mult, n):
            Q[i + r] = Pw[i]
        R = Pw[k - p : k - mult + 1].copy()
        L = k - p
        for j in range(1, r + 1):
            L = k - p + j
            for i in range(p - j - mult + 1):
                alpha = (u - U[L + i]) / (U[i + k + 1] - U[L + i])
                beta = 1.0 - alpha
                for c in range(d1):
                    R[i, c] = alpha * R[i + 1, c] + beta * R[i, c]
            Q[L] = R[0]
            Q[k + r - j - mult] = R[p - j - mult]
        for i in range(L + 1, k - mult):
            Q[i] = R[i - L]
    cut = k + r - p  # = k - mult: the control point at C(u), shared by both halves
    # UQ = U[: k + 1] + [u] * r + U[k + 1 :]; left = UQ[: k + r + 1] + [u], right = [u] +
    # UQ[k - mult + 1 :], scaled to [0, 1] and clamped
    UQ = np.empty(nk + r)
    UQ[: k + 1] = U[: k + 1]
    UQ[k + 1 : k + 1 + r] = u
    UQ[k + 1 + r :] = U[k + 1 :]
    left = np.empty(k + r + 2)
    for i in range(k + r + 1):
        left[i] = UQ[i] / u
    left[k + r + 1] = u / u
    rest = UQ[k - mult + 1 :]
    right = np.empty(rest.shape[0] + 1)
    right[0] = (u - u) / (1.0 - u)
    for i in range(rest.shape[0]):
        right[i + 1] = (rest[i] - u) / (1.0 - u)
    right[: p + 1] = 0.0
    left[left.shape[0] - p - 1 :] = 1.0
    PL, wL, UL, HL = _half(Q, 0, cut + 1, left)
    PR, wR, UR, HR = _half(Q, cut, n + r, right)
    return PL, wL, UL, HL, PR, wR, UR, HR


def _from_homogeneous(Q: list[list[float]], degree: int, knots: list[float]) -> NurbsCurve:
    """The curve of homogeneous points ``Q`` (rows (w P, w)): P = (w P) / w, elementwise as
    numpy would divide."""
    w = [row[-1] for row in Q]
    P = [[x / row[-1] for x in row[:-1]] for row in Q]
    return NurbsCurve._trusted(P, w, degree, knots)


def _refine_projection(
    curve: NurbsCurve, q: np.ndarray, a: np.ndarray, b: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """Safeguarded Newton on g(s) = C'(s).(C(s) - q) for several brackets at once.

    Each bracket [a, b] has g(a) < 0 <= g(b); Newton steps that leave it are replaced by
    bisection, so every candidate converges (quadratically once Newton takes over).
    """
    a, b, x = a.copy(), b.copy(), x.copy()
    for _ in range(100):
        c, d1, d2 = curve._ders(x, 2)
        diff = c - q
        g = np.sum(d1 * diff, axis=1)
        gp = np.sum(d2 * diff, axis=1) + np.sum(d1 * d1, axis=1)
        a = np.where(g < 0.0, x, a)
        b = np.where(g > 0.0, x, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = x - g / gp
        ok = (gp > 0.0) & (step >= a) & (step <= b)
        new = np.where(ok, step, 0.5 * (a + b))
        done = (g == 0.0) | (np.abs(new - x) <= 4e-16) | (b - a <= 4e-16)
        x = np.where(g == 0.0, x, new)
        if done.all():
            break
    return x
