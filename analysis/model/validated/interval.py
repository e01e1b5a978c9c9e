"""Vectorised interval arithmetic on numpy float64 arrays.

Soundness argument
------------------
Every elementary operation (+, -, *, /, sqrt) is first evaluated in IEEE-754
binary64 with the default rounding (round to nearest).  For these operations
IEEE-754 guarantees a correctly rounded result, i.e. the computed value is the
float nearest to the exact real result.  Hence the exact result lies strictly
between the two floating-point neighbours of the computed value, and the
interval ``[nextafter(r, -inf), nextafter(r, +inf)]`` contains it.  This also
holds at binade boundaries, in the subnormal range (the neighbour of 0 is the
smallest subnormal) and on overflow (``nextafter(inf, -inf)`` is the largest
finite float, which is below any exact value that rounds to ``inf``).  For
``*`` and ``/`` the exact range over the interval operands is attained at the
four endpoint combinations; the min (max) of the correctly rounded endpoint
values, pushed down (up) by one ulp, is below (above) every exact value because
``nextafter`` is monotone.

Division by an interval that contains 0 gives ``[-inf, inf]`` (never a finite
wrong answer).  Any NaN produced along the way (0*inf, inf/inf) is replaced by
the whole line ``[-inf, inf]``.

``Interval.sum`` (a sum along one axis, used for dot products) is evaluated with
numpy's float summation and then widened by an a-priori bound: for any
summation order, ``|fl(sum x_i) - sum x_i| <= gamma_{n-1} sum |x_i|`` with
``gamma_k = k u / (1 - k u)``, ``u = 2^-53`` (Higham, *Accuracy and Stability
of Numerical Algorithms*, 2nd ed., eq. (4.4)); this model has no underflow term
for additions (a sum that underflows is exact).  We widen by
``2 n u * fl(sum |x_i|) + n * 2^-1074`` which dominates that bound including
the rounding committed while computing ``sum |x_i|`` itself, and then apply the
one-ulp outward step of the final subtraction/addition.

No libm transcendental function is used.  Constants (Fractions, python-flint
``arb`` balls) are converted to floats with outward rounding checked by exact
comparison (``Interval.from_fraction``, ``Interval.from_arb``).
"""

from __future__ import annotations

from collections.abc import Iterable
from fractions import Fraction

import numpy as np

__all__ = [
    "Interval",
    "imatmul",
    "fraction_enclosure",
    "arb_enclosure",
    "up",
    "down",
    "UNIT_ROUNDOFF",
]

_INF = np.inf
UNIT_ROUNDOFF = 2.0**-53
_TINY = 2.0**-1074  # smallest positive subnormal


def down(x):
    """One ulp towards -inf (elementwise)."""
    return np.nextafter(x, -_INF)


def up(x):
    """One ulp towards +inf (elementwise)."""
    return np.nextafter(x, _INF)


def _fix_nan(lo, hi):
    # cheap test first: a sum is finite iff no entry is inf/nan
    if np.isfinite(np.sum(lo)) and np.isfinite(np.sum(hi)):
        return lo, hi
    bad = np.isnan(lo) | np.isnan(hi)
    if np.any(bad):
        lo = np.where(bad, -_INF, lo)
        hi = np.where(bad, _INF, hi)
    return lo, hi


def fraction_enclosure(x) -> tuple[float, float]:
    """Floats (lo, hi) with lo <= x <= hi for an exact rational x (Fraction/int/str)."""
    fr = Fraction(x)
    f = float(fr)  # correctly rounded in CPython (exact integer division)
    lo = hi = f
    if Fraction(lo) > fr:
        lo = float(np.nextafter(lo, -_INF))
    if Fraction(hi) < fr:
        hi = float(np.nextafter(hi, _INF))
    assert Fraction(lo) <= fr <= Fraction(hi)
    return lo, hi


def arb_enclosure(x) -> tuple[float, float]:
    """Floats (lo, hi) containing every point of the python-flint arb ball x.

    The check uses arb's rigorous comparisons between an exact float (converted
    exactly to arb) and the ball.
    """
    from flint import arb

    lo = float(x.lower())
    hi = float(x.upper())
    while not (arb(lo) <= x):
        lo = float(np.nextafter(lo, -_INF))
    while not (arb(hi) >= x):
        hi = float(np.nextafter(hi, _INF))
    return lo, hi


class Interval:
    """An array of closed intervals [lo, hi] (numpy float64, broadcasting).

    Arithmetic with python/numpy numbers treats those numbers as exact points
    (a float is an exact real number).  Use ``Interval.from_fraction`` for
    constants that are not floats.
    """

    __slots__ = ("lo", "hi")
    __array_ufunc__ = None  # make ndarray (op) Interval defer to Interval

    def __init__(self, lo, hi=None):
        lo = np.asarray(lo, dtype=np.float64)
        hi = lo if hi is None else np.asarray(hi, dtype=np.float64)
        if lo.shape != hi.shape:
            lo, hi = np.broadcast_arrays(lo, hi)
            lo = np.array(lo)
            hi = np.array(hi)
        self.lo = lo
        self.hi = hi

    # ------------------------------------------------------------ constructors
    @staticmethod
    def point(x) -> Interval:
        x = np.asarray(x, dtype=np.float64)
        return Interval(x, x)

    @staticmethod
    def from_fraction(values) -> Interval:
        """Outward-rounded enclosure of an (array-like, nested) of exact rationals."""
        arr = np.asarray(values, dtype=object)
        lo = np.empty(arr.shape, dtype=np.float64)
        hi = np.empty(arr.shape, dtype=np.float64)
        for idx in np.ndindex(arr.shape):
            lo[idx], hi[idx] = fraction_enclosure(arr[idx])
        return Interval(lo, hi)

    @staticmethod
    def from_arb(values) -> Interval:
        arr = np.asarray(values, dtype=object)
        lo = np.empty(arr.shape, dtype=np.float64)
        hi = np.empty(arr.shape, dtype=np.float64)
        for idx in np.ndindex(arr.shape):
            lo[idx], hi[idx] = arb_enclosure(arr[idx])
        return Interval(lo, hi)

    @staticmethod
    def zeros(shape) -> Interval:
        z = np.zeros(shape)
        return Interval(z, z.copy())

    @staticmethod
    def empty(shape) -> Interval:
        return Interval(np.empty(shape), np.empty(shape))

    @staticmethod
    def concatenate(items: Iterable, axis=0) -> Interval:
        items = [_as_interval(x) for x in items]
        return Interval(
            np.concatenate([x.lo for x in items], axis=axis),
            np.concatenate([x.hi for x in items], axis=axis),
        )

    @staticmethod
    def stack(items: Iterable, axis=0) -> Interval:
        items = [_as_interval(x) for x in items]
        return Interval(
            np.stack([x.lo for x in items], axis=axis), np.stack([x.hi for x in items], axis=axis)
        )

    # --------------------------------------------------------------- structure
    @property
    def shape(self):
        return self.lo.shape

    @property
    def ndim(self):
        return self.lo.ndim

    def __len__(self):
        return len(self.lo)

    def __getitem__(self, idx) -> Interval:
        return Interval(self.lo[idx], self.hi[idx])

    def __setitem__(self, idx, value):
        v = _as_interval(value)
        self.lo[idx] = v.lo
        self.hi[idx] = v.hi

    def reshape(self, *shape) -> Interval:
        return Interval(self.lo.reshape(*shape), self.hi.reshape(*shape))

    def swapaxes(self, a, b) -> Interval:
        return Interval(self.lo.swapaxes(a, b), self.hi.swapaxes(a, b))

    @property
    def T(self):
        return self.swapaxes(-1, -2)

    def copy(self) -> Interval:
        return Interval(self.lo.copy(), self.hi.copy())

    def broadcast_to(self, shape) -> Interval:
        return Interval(
            np.array(np.broadcast_to(self.lo, shape)), np.array(np.broadcast_to(self.hi, shape))
        )

    def __repr__(self):
        return f"Interval(lo={self.lo!r}, hi={self.hi!r})"

    # ------------------------------------------------------------- predicates
    def mid(self) -> np.ndarray:
        """A float inside the interval (not an enclosure of anything)."""
        with np.errstate(all="ignore"):
            m = 0.5 * self.lo + 0.5 * self.hi
        return np.clip(m, self.lo, self.hi)

    def rad_upper(self, center=None) -> np.ndarray:
        """Upper bound of max(hi - c, c - lo) (default c = mid())."""
        c = self.mid() if center is None else np.asarray(center, dtype=np.float64)
        with np.errstate(all="ignore"):
            r = np.maximum(up(self.hi - c), up(c - self.lo))
        return r

    def width_upper(self) -> np.ndarray:
        with np.errstate(all="ignore"):
            return up(self.hi - self.lo)

    def mag(self) -> np.ndarray:
        """max |x| over the interval (exact: no rounding involved)."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def mig(self) -> np.ndarray:
        """min |x| over the interval (exact)."""
        m = np.minimum(np.abs(self.lo), np.abs(self.hi))
        return np.where((self.lo <= 0) & (self.hi >= 0), 0.0, m)

    def contains(self, x) -> np.ndarray:
        """Elementwise lo <= x <= hi for float x.  For an exact rational x use contains_fraction."""
        x = np.asarray(x, dtype=np.float64)
        return (self.lo <= x) & (x <= self.hi)

    def contains_fraction(self, values) -> np.ndarray:
        arr = np.asarray(values, dtype=object)
        out = np.empty(arr.shape, dtype=bool)
        lo = np.broadcast_to(self.lo, arr.shape)
        hi = np.broadcast_to(self.hi, arr.shape)
        for idx in np.ndindex(arr.shape):
            v = Fraction(arr[idx])  # type: ignore[call-overload]  # object array of exact numbers
            l, h = float(lo[idx]), float(hi[idx])
            if np.isnan(l) or np.isnan(h):
                out[idx] = False
                continue
            ok_lo = l == -_INF or (l != _INF and Fraction(l) <= v)
            ok_hi = h == _INF or (h != -_INF and v <= Fraction(h))
            out[idx] = ok_lo and ok_hi
        return out

    def subset_of(self, other) -> np.ndarray:
        o = _as_interval(other)
        return (o.lo <= self.lo) & (self.hi <= o.hi)

    def isfinite(self) -> np.ndarray:
        return np.isfinite(self.lo) & np.isfinite(self.hi)

    def contains_zero(self) -> np.ndarray:
        return (self.lo <= 0) & (self.hi >= 0)

    def hull(self, other) -> Interval:
        o = _as_interval(other)
        return Interval(np.minimum(self.lo, o.lo), np.maximum(self.hi, o.hi))

    def intersect(self, other) -> Interval:
        o = _as_interval(other)
        return Interval(np.maximum(self.lo, o.lo), np.minimum(self.hi, o.hi))

    def widen(self, r) -> Interval:
        """[lo - r, hi + r] rounded outward (r >= 0 float array)."""
        r = np.asarray(r, dtype=np.float64)
        with np.errstate(all="ignore"):
            return Interval(down(self.lo - r), up(self.hi + r))

    # ------------------------------------------------------------- arithmetic
    def __neg__(self):
        return Interval(-self.hi, -self.lo)

    def __pos__(self):
        return self

    def __add__(self, other):
        if isinstance(other, Interval):
            with np.errstate(all="ignore"):
                return Interval(down(self.lo + other.lo), up(self.hi + other.hi))
        o = np.asarray(other, dtype=np.float64)
        with np.errstate(all="ignore"):
            return Interval(down(self.lo + o), up(self.hi + o))

    __radd__ = __add__

    def __sub__(self, other):
        if isinstance(other, Interval):
            with np.errstate(all="ignore"):
                return Interval(down(self.lo - other.hi), up(self.hi - other.lo))
        o = np.asarray(other, dtype=np.float64)
        with np.errstate(all="ignore"):
            return Interval(down(self.lo - o), up(self.hi - o))

    def __rsub__(self, other):
        o = np.asarray(other, dtype=np.float64)
        with np.errstate(all="ignore"):
            return Interval(down(o - self.hi), up(o - self.lo))

    def __mul__(self, other):
        with np.errstate(all="ignore"):
            if isinstance(other, Interval):
                a, b, c, d = (
                    self.lo * other.lo,
                    self.lo * other.hi,
                    self.hi * other.lo,
                    self.hi * other.hi,
                )
                lo = np.minimum(np.minimum(a, b), np.minimum(c, d))
                hi = np.maximum(np.maximum(a, b), np.maximum(c, d))
            else:
                o = np.asarray(other, dtype=np.float64)
                a, b = self.lo * o, self.hi * o
                lo = np.minimum(a, b)
                hi = np.maximum(a, b)
            lo, hi = _fix_nan(lo, hi)
            return Interval(down(lo), up(hi))

    __rmul__ = __mul__

    def __truediv__(self, other):
        o = _as_interval(other)
        with np.errstate(all="ignore"):
            a, b, c, d = (self.lo / o.lo, self.lo / o.hi, self.hi / o.lo, self.hi / o.hi)
            lo = np.minimum(np.minimum(a, b), np.minimum(c, d))
            hi = np.maximum(np.maximum(a, b), np.maximum(c, d))
            lo, hi = _fix_nan(lo, hi)
            z = o.contains_zero()
            lo = np.where(z, -_INF, down(lo))
            hi = np.where(z, _INF, up(hi))
        return Interval(lo, hi)

    def __rtruediv__(self, other):
        return _as_interval(other) / self

    def sqr(self) -> Interval:
        """Tight enclosure of {x^2}."""
        with np.errstate(all="ignore"):
            a = self.lo * self.lo
            b = self.hi * self.hi
            hi = up(np.maximum(a, b))
            lo = np.where(self.contains_zero(), 0.0, np.maximum(down(np.minimum(a, b)), 0.0))
            lo, hi = _fix_nan(lo, hi)
        return Interval(lo, hi)

    def sqrt(self) -> Interval:
        """Enclosure of {sqrt(x) : x in X, x >= 0}.  Raises if X has no point >= 0."""
        if np.any(self.hi < 0):
            raise ValueError("sqrt of an interval that is entirely negative")
        with np.errstate(all="ignore"):
            lo = np.where(
                self.lo <= 0, 0.0, np.maximum(down(np.sqrt(np.maximum(self.lo, 0.0))), 0.0)
            )
            hi = up(np.sqrt(self.hi))
        return Interval(lo, hi)

    def abs(self) -> Interval:
        return Interval(self.mig(), self.mag())

    def sum(self, axis=-1) -> Interval:
        """Rigorous sum along ``axis`` (see module docstring for the bound)."""
        n = self.lo.shape[axis]
        if n == 0:
            shp = list(self.lo.shape)
            del shp[axis]
            return Interval.zeros(tuple(shp))
        if n == 1:
            return Interval(np.take(self.lo, 0, axis=axis), np.take(self.hi, 0, axis=axis))
        c = 2.0 * n * UNIT_ROUNDOFF
        tiny = n * _TINY
        with np.errstate(all="ignore"):
            slo = np.sum(self.lo, axis=axis)
            shi = np.sum(self.hi, axis=axis)
            elo = np.sum(np.abs(self.lo), axis=axis) * c + tiny
            ehi = np.sum(np.abs(self.hi), axis=axis) * c + tiny
            lo = down(slo - elo)
            hi = up(shi + ehi)
            lo, hi = _fix_nan(lo, hi)
        return Interval(lo, hi)


def _as_interval(x) -> Interval:
    if isinstance(x, Interval):
        return x
    x = np.asarray(x, dtype=np.float64)
    return Interval(x, x)


def imatmul_elementwise(A, B) -> Interval:
    """Enclosure of A @ B by elementwise interval products and a rigorous sum (slow, simple)."""
    Ae: Interval | np.ndarray
    Be: Interval | np.ndarray
    if isinstance(A, Interval):
        Ae = A[..., :, :, None]
    else:
        Ae = np.asarray(A, dtype=np.float64)[..., :, :, None]
    if isinstance(B, Interval):
        Be = B[..., None, :, :]
    else:
        Be = np.asarray(B, dtype=np.float64)[..., None, :, :]
    if isinstance(Ae, Interval):
        prod = Ae * Be
    elif isinstance(Be, Interval):
        prod = Be * Ae
    else:
        prod = Interval.point(Ae) * Be
    return prod.sum(axis=-2)


def _midrad(X):
    if isinstance(X, Interval):
        m = X.mid()
        return m, X.rad_upper(m)
    X = np.asarray(X, dtype=np.float64)
    return X, None


def imatmul(A, B) -> Interval:
    """Rigorous enclosure of the matrix product A @ B (batched over leading axes).

    A, B: Interval or float ndarray (floats are exact points), shapes
    (..., m, k) and (..., k, n).  Mid-radius evaluation with the float matrix
    product (numpy/BLAS, conventional O(k) dot products in any order, with or
    without FMA): with A = [Am +- Ar], B = [Bm +- Br],
        A B  subset  Am Bm +- (|Am| Br + Ar (|Bm| + Br)),
    and |fl(Am Bm) - Am Bm| <= gamma_k |Am||Bm| + k eta (Higham Thm 3.5 plus the
    underflow term eta = 2^-1074; Rump, Acta Numerica 2010, Sect. 2).  All
    float products used for the radius are themselves inflated by
    2 (k+2) u (covering their own rounding) and the final step rounds outward.
    Valid for k u < 1e-3.
    """
    Am, Ar = _midrad(A)
    Bm, Br = _midrad(B)
    k = Am.shape[-1]
    if k * UNIT_ROUNDOFF > 1e-3:
        return imatmul_elementwise(A, B)
    c1 = 2.0 * (k + 2) * UNIT_ROUNDOFF
    c2 = 1.0 + c1
    eta4 = 4.0 * k * _TINY
    with np.errstate(all="ignore"):
        C = Am @ Bm
        aAm = np.abs(Am)
        aBm = np.abs(Bm)
        rad = up(up((aAm @ aBm) * c1) + eta4)
        extra = None
        if Br is not None:
            extra = aAm @ Br
        if Ar is not None:
            t = Ar @ (up(aBm + Br) if Br is not None else aBm)
            extra = t if extra is None else up(extra + t)
        if extra is not None:
            rad = up(rad + up(extra * c2))
        lo = down(C - rad)
        hi = up(C + rad)
        lo, hi = _fix_nan(lo, hi)
    return Interval(lo, hi)
