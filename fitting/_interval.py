"""Outward-rounded interval arithmetic with a first derivative, in numpy float64.

Used only to *certify* error bounds (`fitting.certified_error_bound`): every operation returns
an interval that contains the exact real result for every real input in the input intervals.

Rounding model (what the proof relies on):

- `+ - * /` and `sqrt` are IEEE 754 correctly rounded, so the exact result lies within half an
  ulp of the computed one; widening each computed endpoint outward by one ulp (`nextafter`)
  therefore contains it.
- `exp, log, sin, cos, tan, arctan, erf`, the other elementary functions of
  `_expr.FUNCTIONS` (`asin`, `tanh`, `log1p`, `cbrt`, `erfc`, ...) and `x**n` come from the
  platform libm / numpy, which is not guaranteed correctly rounded. We widen their endpoints
  by `_LIBM_ULPS = 4` ulps, which covers every mainstream libm (glibc documents <= 1-2 ulp
  for these functions in double); a bound that involves them is rigorous under that
  assumption, and `Interval` says which functions an expression used
  (`_expr.Expr.uses_libm`).

An `Interval` is a pair of arrays `lo <= hi` (any shape); an empty or undefined result (sqrt of a
negative interval, division by an interval containing 0) is represented by `lo = -inf,
hi = +inf`, which makes any bound built on it infinite (never silently finite).
"""

import math

import numpy as np

_LIBM_ULPS = 4
_INF = np.inf


def _down(x: np.ndarray, ulps: int = 1) -> np.ndarray:
    for _ in range(ulps):
        x = np.nextafter(x, -_INF)
    return x


def _up(x: np.ndarray, ulps: int = 1) -> np.ndarray:
    for _ in range(ulps):
        x = np.nextafter(x, _INF)
    return x


def _sum_error(x: np.ndarray, y: np.ndarray, s: np.ndarray) -> np.ndarray:
    """`(x + y) - s` exactly, for `s = fl(x + y)` (Knuth's TwoSum; 0 when the sum is exact)."""
    with np.errstate(invalid="ignore", over="ignore"):
        y_part = s - x
        error = (x - (s - y_part)) + (y - y_part)
    # Overflow or infinite operands: no exactness information, widen as usual.
    return np.where(np.isfinite(s), error, np.nan)


def _sum_down(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A float `<=` the exact `x + y`: the rounded sum, moved down only if it rounded up (so an
    exactly representable sum, such as `1 - 1`, is not widened)."""
    with np.errstate(over="ignore", invalid="ignore"):
        s = x + y
    error = _sum_error(x, y, s)
    return np.where(error >= 0, s, _down(s))


def _sum_up(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A float `>=` the exact `x + y` (see `_sum_down`)."""
    with np.errstate(over="ignore", invalid="ignore"):
        s = x + y
    error = _sum_error(x, y, s)
    return np.where(error <= 0, s, _up(s))


_TWO_OVER_SQRT_PI = 2 / math.sqrt(math.pi)


class Interval:
    """A set of closed real intervals `[lo, hi]` (elementwise), outward rounded."""

    __slots__ = ("lo", "hi")

    def __init__(self, lo, hi=None):
        lo = np.asarray(lo, dtype=np.float64)
        hi = lo if hi is None else np.asarray(hi, dtype=np.float64)
        lo, hi = np.broadcast_arrays(lo, hi)
        bad = np.isnan(lo) | np.isnan(hi) | (lo > hi)
        self.lo = np.where(bad, -_INF, lo)
        self.hi = np.where(bad, _INF, hi)

    @classmethod
    def point(cls, x) -> "Interval":
        """The exact float `x` (no widening: a float is a real number)."""
        return cls(x, x)

    @classmethod
    def real(cls, x) -> "Interval":
        """A real constant known only as its nearest float `x`: widened by one ulp."""
        x = np.asarray(x, dtype=np.float64)
        exact_integer = (x == np.round(x)) & (np.abs(x) < 2.0**53)
        return cls(np.where(exact_integer, x, _down(x)), np.where(exact_integer, x, _up(x)))

    def magnitude(self) -> np.ndarray:
        """`max |x|` over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def mignitude(self) -> np.ndarray:
        """`min |x|` over the interval (0 if it contains 0)."""
        contains_zero = (self.lo <= 0) & (self.hi >= 0)
        return np.where(contains_zero, 0.0, np.minimum(np.abs(self.lo), np.abs(self.hi)))

    def contains_zero(self) -> np.ndarray:
        return (self.lo <= 0) & (self.hi >= 0)

    def is_zero(self) -> np.ndarray:
        """Where the interval is exactly `[0, 0]`."""
        return (self.lo == 0) & (self.hi == 0)

    def is_finite(self) -> np.ndarray:
        return np.isfinite(self.lo) & np.isfinite(self.hi)

    def where_zero(self, exact: np.ndarray) -> "Interval":
        """This interval, exactly `[0, 0]` where `exact`."""
        if not np.any(exact):
            return self
        return Interval(np.where(exact, 0.0, self.lo), np.where(exact, 0.0, self.hi))

    def __add__(self, other: "Interval") -> "Interval":
        return Interval(_sum_down(self.lo, other.lo), _sum_up(self.hi, other.hi))

    def __sub__(self, other: "Interval") -> "Interval":
        return Interval(_sum_down(self.lo, -other.hi), _sum_up(self.hi, -other.lo))

    def __neg__(self) -> "Interval":
        return Interval(-self.hi, -self.lo)

    def __mul__(self, other: "Interval") -> "Interval":
        with np.errstate(invalid="ignore"):
            products = np.stack(
                [self.lo * other.lo, self.lo * other.hi, self.hi * other.lo, self.hi * other.hi]
            )
        # 0 * inf is nan; the true product set is still bounded by the other products.
        products_lo = np.where(np.isnan(products), _INF, products)
        products_hi = np.where(np.isnan(products), -_INF, products)
        out = Interval(_down(products_lo.min(0)), _up(products_hi.max(0)))
        # 0 times a finite real is exactly 0 (no rounding to widen for).
        exact = (self.is_zero() & other.is_finite()) | (other.is_zero() & self.is_finite())
        return out.where_zero(exact)

    def reciprocal(self) -> "Interval":
        zero = self.contains_zero()
        with np.errstate(divide="ignore"):
            lo = _down(1.0 / self.hi)
            hi = _up(1.0 / self.lo)
        return Interval(np.where(zero, -_INF, lo), np.where(zero, _INF, hi))

    def __truediv__(self, other: "Interval") -> "Interval":
        zero = other.contains_zero()
        with np.errstate(divide="ignore", invalid="ignore"):
            quotients = np.stack(
                [self.lo / other.lo, self.lo / other.hi, self.hi / other.lo, self.hi / other.hi]
            )
        quotients_lo = np.where(np.isnan(quotients), -_INF, quotients)
        quotients_hi = np.where(np.isnan(quotients), _INF, quotients)
        lo = _down(quotients_lo.min(0))
        hi = _up(quotients_hi.max(0))
        out = Interval(np.where(zero, -_INF, lo), np.where(zero, _INF, hi))
        return out.where_zero(self.is_zero() & ~zero & other.is_finite())

    def sqrt(self) -> "Interval":
        undefined = self.lo < 0
        with np.errstate(invalid="ignore"):
            lo = _down(np.sqrt(np.maximum(self.lo, 0.0)))
            hi = _up(np.sqrt(self.hi))
        lo = np.maximum(lo, 0.0)
        return Interval(np.where(undefined, -_INF, lo), np.where(undefined, _INF, hi))

    def exp(self) -> "Interval":
        with np.errstate(over="ignore"):
            lo = np.maximum(_down(np.exp(self.lo), _LIBM_ULPS), 0.0)
            hi = _up(np.exp(self.hi), _LIBM_ULPS)
        return Interval(lo, hi)

    def log(self) -> "Interval":
        undefined = self.lo <= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = _down(np.log(self.lo), _LIBM_ULPS)
            hi = _up(np.log(self.hi), _LIBM_ULPS)
        return Interval(np.where(undefined, -_INF, lo), np.where(undefined, _INF, hi))

    def atan(self) -> "Interval":
        return Interval(_down(np.arctan(self.lo), _LIBM_ULPS), _up(np.arctan(self.hi), _LIBM_ULPS))

    arctan = atan

    def _monotone(
        self,
        fn,
        *,
        increasing: bool = True,
        domain: tuple[float, float] = (-_INF, _INF),
        open_ends: bool = False,
        values: tuple[float, float] = (-_INF, _INF),
    ) -> "Interval":
        """`fn` (a monotone libm function) over the interval: its values at the ends,
        widened by `_LIBM_ULPS` and clipped to the range `values`; undefined (`[-inf, inf]`)
        where the interval leaves `domain` (closed, or open with `open_ends`)."""
        if open_ends:
            undefined = (self.lo <= domain[0]) | (self.hi >= domain[1])
        else:
            undefined = (self.lo < domain[0]) | (self.hi > domain[1])
        with np.errstate(all="ignore"):
            at_lo = fn(np.clip(self.lo, *domain))
            at_hi = fn(np.clip(self.hi, *domain))
        if not increasing:
            at_lo, at_hi = at_hi, at_lo
        lo = np.maximum(_down(at_lo, _LIBM_ULPS), values[0])
        hi = np.minimum(_up(at_hi, _LIBM_ULPS), values[1])
        bad = undefined | np.isnan(lo) | np.isnan(hi)
        return Interval(np.where(bad, -_INF, lo), np.where(bad, _INF, hi))

    def asin(self) -> "Interval":
        return self._monotone(np.arcsin, domain=(-1.0, 1.0), values=(-np.pi, np.pi))

    def acos(self) -> "Interval":
        return self._monotone(np.arccos, increasing=False, domain=(-1.0, 1.0), values=(0.0, 4.0))

    def sinh(self) -> "Interval":
        return self._monotone(np.sinh)

    def tanh(self) -> "Interval":
        return self._monotone(np.tanh, values=(-1.0, 1.0))

    def cosh(self) -> "Interval":
        with np.errstate(over="ignore"):
            lo = np.where(self.contains_zero(), 1.0, _down(np.cosh(self.mignitude()), _LIBM_ULPS))
            hi = _up(np.cosh(self.magnitude()), _LIBM_ULPS)
        return Interval(np.maximum(lo, 1.0), hi)

    def asinh(self) -> "Interval":
        return self._monotone(np.arcsinh)

    def acosh(self) -> "Interval":
        return self._monotone(np.arccosh, domain=(1.0, _INF), values=(0.0, _INF))

    def atanh(self) -> "Interval":
        return self._monotone(np.arctanh, domain=(-1.0, 1.0), open_ends=True)

    def exp2(self) -> "Interval":
        return self._monotone(np.exp2, values=(0.0, _INF))

    def expm1(self) -> "Interval":
        return self._monotone(np.expm1, values=(-1.0, _INF))

    def log2(self) -> "Interval":
        return self._monotone(np.log2, domain=(0.0, _INF), open_ends=True)

    def log10(self) -> "Interval":
        return self._monotone(np.log10, domain=(0.0, _INF), open_ends=True)

    def log1p(self) -> "Interval":
        return self._monotone(np.log1p, domain=(-1.0, _INF), open_ends=True)

    def cbrt(self) -> "Interval":
        return self._monotone(np.cbrt)

    def erfc(self) -> "Interval":
        import scipy.special  # on first use, as in `erf`

        return self._monotone(scipy.special.erfc, increasing=False, values=(0.0, 2.0))

    def min(self, other: "Interval") -> "Interval":
        return Interval(np.minimum(self.lo, other.lo), np.minimum(self.hi, other.hi))

    def max(self, other: "Interval") -> "Interval":
        return Interval(np.maximum(self.lo, other.lo), np.maximum(self.hi, other.hi))

    def hull(self, other: "Interval") -> "Interval":
        """The smallest interval containing both."""
        return Interval(np.minimum(self.lo, other.lo), np.maximum(self.hi, other.hi))

    def erf(self) -> "Interval":
        # Increasing; |erf| <= 1.
        import scipy.special  # on first use: importing scipy costs a command 0.2 s

        lo = np.maximum(_down(scipy.special.erf(self.lo), _LIBM_ULPS), -1.0)
        hi = np.minimum(_up(scipy.special.erf(self.hi), _LIBM_ULPS), 1.0)
        return Interval(lo, hi)

    def _periodic_extreme(self, phase: float) -> np.ndarray:
        """True where the interval (conservatively) contains `phase + 2 pi k` for some k."""
        slack = 1e-9 * (1.0 + np.abs(self.lo) + np.abs(self.hi))
        k = np.ceil((self.lo - slack - phase) / (2 * np.pi))
        return (phase + 2 * np.pi * k <= self.hi + slack) | ~np.isfinite(self.hi - self.lo)

    def cos(self) -> "Interval":
        with np.errstate(invalid="ignore"):
            a = np.cos(self.lo)
            b = np.cos(self.hi)
        lo = np.where(self._periodic_extreme(np.pi), -1.0, _down(np.minimum(a, b), _LIBM_ULPS))
        hi = np.where(self._periodic_extreme(0.0), 1.0, _up(np.maximum(a, b), _LIBM_ULPS))
        return Interval(np.maximum(lo, -1.0), np.minimum(hi, 1.0))

    def sin(self) -> "Interval":
        with np.errstate(invalid="ignore"):
            a = np.sin(self.lo)
            b = np.sin(self.hi)
        lo = np.where(self._periodic_extreme(-np.pi / 2), -1.0, _down(np.minimum(a, b), _LIBM_ULPS))
        hi = np.where(self._periodic_extreme(np.pi / 2), 1.0, _up(np.maximum(a, b), _LIBM_ULPS))
        return Interval(np.maximum(lo, -1.0), np.minimum(hi, 1.0))

    def tan(self) -> "Interval":
        # Poles at pi/2 + pi k, i.e. at pi/2 + 2 pi k and -pi/2 + 2 pi k.
        pole = self._periodic_extreme(np.pi / 2) | self._periodic_extreme(-np.pi / 2)
        with np.errstate(invalid="ignore"):
            lo = _down(np.tan(self.lo), _LIBM_ULPS)
            hi = _up(np.tan(self.hi), _LIBM_ULPS)
        return Interval(np.where(pole, -_INF, lo), np.where(pole, _INF, hi))

    def abs(self) -> "Interval":
        lo = self.mignitude()
        return Interval(lo, self.magnitude())

    def sign(self) -> "Interval":
        """An enclosure of the derivative of `|x|` (any value in [-1, 1] at 0)."""
        lo = np.where(self.lo > 0, 1.0, -1.0)
        hi = np.where(self.hi < 0, -1.0, 1.0)
        return Interval(lo, hi)

    def power(self, exponent: "Interval") -> "Interval":
        """`self ** exponent`, defined for a non-negative base (undefined where the base may be
        negative, as in JAX for a non-integer exponent). For a positive exponent the base may
        touch 0 (`0 ** p = 0`); `x ** p` is monotonic in `x` and in `p` on each piece, so the
        range over the box is spanned by its four corners."""
        positive_exponent = exponent.lo > 0
        undefined = (self.lo < 0) | ((self.lo <= 0) & ~positive_exponent)
        with np.errstate(all="ignore"):
            corners = np.stack(
                [
                    np.power(np.maximum(self.lo, 0.0), exponent.lo),
                    np.power(np.maximum(self.lo, 0.0), exponent.hi),
                    np.power(self.hi, exponent.lo),
                    np.power(self.hi, exponent.hi),
                ]
            )
        bad = np.any(np.isnan(corners), axis=0) | undefined
        lo = np.maximum(_down(corners.min(0), _LIBM_ULPS), 0.0)
        hi = _up(corners.max(0), _LIBM_ULPS)
        return Interval(np.where(bad, -_INF, lo), np.where(bad, _INF, hi))

    def integer_power(self, n: int) -> "Interval":
        if n == 0:
            return Interval(np.ones_like(self.lo))
        if n < 0:
            return self.integer_power(-n).reciprocal()
        return self._positive_power(n).where_zero(self.is_zero())

    def _positive_power(self, n: int) -> "Interval":
        with np.errstate(over="ignore", invalid="ignore"):
            a = self.lo**n
            b = self.hi**n
        if n % 2 == 1:
            return Interval(_down(a, _LIBM_ULPS), _up(b, _LIBM_ULPS))
        lo = np.where(self.contains_zero(), 0.0, _down(np.minimum(a, b), _LIBM_ULPS))
        hi = _up(np.maximum(a, b), _LIBM_ULPS)
        return Interval(np.maximum(lo, 0.0), hi)


def _fixing_zero(method):
    """`method` (a function that vanishes at 0: `sin`, `atan`, `sqrt`, ...), returning
    exactly `[0, 0]` where its argument is exactly `[0, 0]`: the real value there is 0, so
    there is no rounding to widen for (what lets `fitting.certified_bound` see that `f` and
    `p` share the zero of an odd `f` at 0)."""

    def wrapped(self):
        return method(self).where_zero(self.is_zero())

    wrapped.__name__ = method.__name__
    wrapped.__doc__ = method.__doc__
    return wrapped


_VANISHING_AT_ZERO = (
    "sqrt",
    "cbrt",
    "sin",
    "tan",
    "atan",
    "asin",
    "sinh",
    "tanh",
    "asinh",
    "atanh",
    "expm1",
    "log1p",
    "erf",
)
for _name in _VANISHING_AT_ZERO:
    setattr(Interval, _name, _fixing_zero(getattr(Interval, _name)))
Interval.arctan = Interval.atan


def _libm_constant(c: float) -> Interval:
    """A real constant computed by libm (`log(2)`), widened by `_LIBM_ULPS` each way."""
    return Interval(_down(np.float64(c), _LIBM_ULPS), _up(np.float64(c), _LIBM_ULPS))


def _overlap(x: Interval, y: Interval) -> np.ndarray:
    return (x.lo <= y.hi) & (y.lo <= x.hi)


class Taylor1:
    """A value enclosure and a derivative enclosure (forward mode over intervals)."""

    __slots__ = ("value", "derivative")

    def __init__(self, value: Interval, derivative: Interval):
        self.value = value
        self.derivative = derivative

    @classmethod
    def variable(cls, x: Interval) -> "Taylor1":
        return cls(x, Interval(np.ones_like(x.lo)))

    @classmethod
    def constant(cls, c: Interval) -> "Taylor1":
        return cls(c, Interval(np.zeros_like(c.lo)))

    def __add__(self, other):
        return Taylor1(self.value + other.value, self.derivative + other.derivative)

    def __sub__(self, other):
        return Taylor1(self.value - other.value, self.derivative - other.derivative)

    def __neg__(self):
        return Taylor1(-self.value, -self.derivative)

    def __mul__(self, other):
        return Taylor1(
            self.value * other.value,
            self.derivative * other.value + self.value * other.derivative,
        )

    def __truediv__(self, other):
        quotient = self.value / other.value
        return Taylor1(quotient, (self.derivative - quotient * other.derivative) / other.value)

    def sqrt(self):
        root = self.value.sqrt()
        two = Interval(2.0)
        return Taylor1(root, self.derivative / (two * root))

    def exp(self):
        e = self.value.exp()
        return Taylor1(e, e * self.derivative)

    def log(self):
        return Taylor1(self.value.log(), self.derivative / self.value)

    def sin(self):
        return Taylor1(self.value.sin(), self.value.cos() * self.derivative)

    def cos(self):
        return Taylor1(self.value.cos(), -(self.value.sin() * self.derivative))

    def tan(self):
        t = self.value.tan()
        one = Interval(1.0)
        return Taylor1(t, (one + t.integer_power(2)) * self.derivative)

    def _erf_slope(self):
        # erf'(x) = 2 / sqrt(pi) exp(-x^2); the constant enclosed by its neighbours.
        scale = Interval(np.nextafter(_TWO_OVER_SQRT_PI, 0.0), np.nextafter(_TWO_OVER_SQRT_PI, 2.0))
        return scale * (-self.value.integer_power(2)).exp()

    def erf(self):
        return Taylor1(self.value.erf(), self._erf_slope() * self.derivative)

    def erfc(self):
        return Taylor1(self.value.erfc(), -(self._erf_slope() * self.derivative))

    def atan(self):
        one = Interval(1.0)
        return Taylor1(self.value.atan(), self.derivative / (one + self.value.integer_power(2)))

    arctan = atan

    def asin(self):
        one = Interval(1.0)
        slope = (one - self.value.integer_power(2)).sqrt().reciprocal()
        return Taylor1(self.value.asin(), slope * self.derivative)

    def acos(self):
        one = Interval(1.0)
        slope = (one - self.value.integer_power(2)).sqrt().reciprocal()
        return Taylor1(self.value.acos(), -(slope * self.derivative))

    def sinh(self):
        return Taylor1(self.value.sinh(), self.value.cosh() * self.derivative)

    def cosh(self):
        return Taylor1(self.value.cosh(), self.value.sinh() * self.derivative)

    def tanh(self):
        t = self.value.tanh()
        one = Interval(1.0)
        return Taylor1(t, (one - t.integer_power(2)) * self.derivative)

    def asinh(self):
        one = Interval(1.0)
        slope = (one + self.value.integer_power(2)).sqrt().reciprocal()
        return Taylor1(self.value.asinh(), slope * self.derivative)

    def acosh(self):
        one = Interval(1.0)
        slope = (self.value.integer_power(2) - one).sqrt().reciprocal()
        return Taylor1(self.value.acosh(), slope * self.derivative)

    def atanh(self):
        one = Interval(1.0)
        return Taylor1(self.value.atanh(), self.derivative / (one - self.value.integer_power(2)))

    def exp2(self):
        e = self.value.exp2()
        return Taylor1(e, _libm_constant(math.log(2)) * e * self.derivative)

    def expm1(self):
        return Taylor1(self.value.expm1(), self.value.exp() * self.derivative)

    def log2(self):
        scale = _libm_constant(math.log(2))
        return Taylor1(self.value.log2(), self.derivative / (scale * self.value))

    def log10(self):
        scale = _libm_constant(math.log(10))
        return Taylor1(self.value.log10(), self.derivative / (scale * self.value))

    def log1p(self):
        one = Interval(1.0)
        return Taylor1(self.value.log1p(), self.derivative / (one + self.value))

    def cbrt(self):
        root = self.value.cbrt()
        three = Interval(3.0)
        return Taylor1(root, self.derivative / (three * root.integer_power(2)))

    def _select(self, other, value, self_wins):
        """min/max: the derivative of the operand that is certainly selected, their hull
        where either may be."""
        other_wins = ~self_wins & ~_overlap(self.value, other.value)
        both = self.derivative.hull(other.derivative)
        lo = np.where(other_wins, other.derivative.lo, both.lo)
        hi = np.where(other_wins, other.derivative.hi, both.hi)
        lo = np.where(self_wins, self.derivative.lo, lo)
        hi = np.where(self_wins, self.derivative.hi, hi)
        return Taylor1(value, Interval(lo, hi))

    def min(self, other):
        return self._select(other, self.value.min(other.value), self.value.hi < other.value.lo)

    def max(self, other):
        return self._select(other, self.value.max(other.value), self.value.lo > other.value.hi)

    def abs(self):
        return Taylor1(self.value.abs(), self.value.sign() * self.derivative)

    def integer_power(self, n: int):
        if n == 0:
            return Taylor1.constant(Interval(np.ones_like(self.value.lo)))
        coefficient = Interval(float(n))
        return Taylor1(
            self.value.integer_power(n),
            coefficient * self.value.integer_power(n - 1) * self.derivative,
        )

    def power(self, other):
        """`self ** other` for a non-negative base (see `Interval.power`); derivative
        `u**v (v' log u + v u' / u)`."""
        value = self.value.power(other.value)
        slope = other.derivative * self.value.log() + other.value * self.derivative / self.value
        return Taylor1(value, value * slope)
