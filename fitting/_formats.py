"""Number formats that polynomial coefficients are stored in: binary floating point (`Float32`,
`Float16`, `BFloat16`, `Float64`, each coefficient with its own exponent, as GPUs store them),
binary fixed point (`Fixed(k)`: multiples of `2^-k`) and decimal (`Decimal(d)`: `d` digits
after the point, as papers print them).

A format answers four questions, all in numpy float64 (every value of these formats is a
float64, or for `Decimal` the float64 nearest to it):

- `round(x)`: the nearest value of the format (ties to even; overflow to `inf` for floats);
- `spacing(x)`: the distance between consecutive values of the format near `x` (the unit of
  the integer grid the lattice search works on);
- `literal(value)`: how the value is written in C / GLSL source;
- for the binary floating formats also `values(a, b)`: every value in `[a, b]`, enumerated
  through an ordered integer key (`key`/`from_key`), which makes exhaustive checks possible.

Formats are small frozen `equinox.Module`s (options as objects); strings such as
`"float16"` or `"fixed:16"` are parsed only at the command line.
"""

import abc
import math
from decimal import Decimal as _ExactDecimal
from typing import ClassVar

import equinox as eqx
import numpy as np
from jaxtyping import ArrayLike


class AbstractFormat(eqx.Module):
    """A set of representable coefficient values (see the module docstring)."""

    @property
    @abc.abstractmethod
    def label(self) -> str:
        """Canonical name, e.g. `"float16"`, `"fixed:16"`, `"decimal:3"`."""

    @abc.abstractmethod
    def round(self, x: ArrayLike) -> np.ndarray:
        """Nearest value of the format to each `x` (float64 array of the shape of `x`)."""

    @abc.abstractmethod
    def spacing(self, x: ArrayLike) -> np.ndarray:
        """Distance between the format's neighbouring values around `x` (positive)."""

    @abc.abstractmethod
    def literal(self, value: float) -> dict[str, str]:
        """Source text of a value of the format: `{"c": ..., "glsl": ..., "decimal": ...}`
        (and `"hex"` for binary formats: the exact value as a C99 hexadecimal float)."""

    def contains(self, x: ArrayLike) -> np.ndarray:
        """Whether each `x` is a value of the format (boolean array)."""
        x = np.asarray(x, np.float64)
        return np.asarray(self.round(x) == x)

    def check_value(self, value: float) -> float:
        """`value` as a float, or `ValueError` if it is not a finite value of the format."""
        value = float(value)
        if not math.isfinite(value) or not bool(self.contains(value)):
            raise ValueError(
                f"{value!r} is not a value of {self.label}; round it first "
                f"(format.round gives {float(self.round(value))!r})."
            )
        return value


def _hex(value: float) -> str:
    """Exact C99 hexadecimal float, trailing zero digits dropped: `0x1.5c28f6p-1`."""
    if value == 0:
        return "-0x0p+0" if math.copysign(1.0, value) < 0 else "0x0p+0"
    text = float(value).hex()
    mantissa, exponent = text.split("p")
    if "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}p{exponent}"


def round_to_precision(
    x: ArrayLike, precision: int, min_exponent: int, max_value: float
) -> np.ndarray:
    """Round float64 `x` to the nearest binary floating-point number with `precision`
    significand bits, normal exponents `>= min_exponent` (subnormals below) and largest value
    `max_value` (beyond: `inf`), ties to even; exact for `precision <= 53`."""
    x = np.asarray(x, np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        _, e = np.frexp(x)
        shift = np.maximum(e.astype(np.int64) - 1, min_exponent) - (precision - 1)
        # Scaling by a power of two is exact, so `np.round` (ties to even) is the only
        # rounding: the result is the correctly rounded value.
        r = np.ldexp(np.round(np.ldexp(x, -shift)), shift)
        r = np.where(np.abs(r) > max_value, np.copysign(np.inf, x), r)
    return np.where(np.isfinite(x), r, x)


class AbstractFloatingFormat(AbstractFormat):
    """Binary floating point with `precision` significand bits (the leading bit included),
    normal exponents `min_exponent .. max_exponent` (`x = m 2^e`, `1 <= |m| < 2`), gradual
    underflow (subnormals) and round-to-nearest-even, as IEEE 754 defines it.

    Arithmetic in the format (`fitting.horner_in_format`) rounds every operation to it.
    """

    precision: ClassVar[int]
    min_exponent: ClassVar[int]
    max_exponent: ClassVar[int]
    name: ClassVar[str]
    c_type: ClassVar[str]
    glsl_type: ClassVar[str]
    c_suffix: ClassVar[str]
    glsl_suffix: ClassVar[str]
    native_dtype: ClassVar[type | None]

    @property
    def label(self) -> str:
        return self.name

    @property
    def max_value(self) -> float:
        """The largest finite value."""
        return math.ldexp(2.0 - 2.0 ** (1 - self.precision), self.max_exponent)

    @property
    def smallest_subnormal(self) -> float:
        return math.ldexp(1.0, self.min_exponent - self.precision + 1)

    @property
    def unit_roundoff(self) -> float:
        """`u = 2^-precision`: the relative error bound of one rounding (normal range)."""
        return math.ldexp(1.0, -self.precision)

    def _native_bits(self) -> tuple[type, int] | None:
        """`(unsigned integer dtype, bit pattern of +inf)` of a format numpy has natively
        (the patterns below that of +inf are the finite non-negative values, in order)."""
        if self.native_dtype is None:
            return None
        unsigned = {2: np.uint16, 4: np.uint32}.get(np.dtype(self.native_dtype).itemsize)
        if unsigned is None:
            return None
        inf = np.array(np.inf, self.native_dtype).view(unsigned)
        return unsigned, int(inf)

    def _exponent(self, x: np.ndarray) -> np.ndarray:
        # Exponent of the leading bit, clamped to the subnormal range's.
        _, e = np.frexp(x)
        return np.maximum(e.astype(np.int64) - 1, self.min_exponent)

    def round(self, x: ArrayLike) -> np.ndarray:
        x = np.asarray(x, np.float64)
        if self.native_dtype is not None:
            # numpy's float64 -> float32 / float16 casts round correctly (to nearest, ties to
            # even, overflow to inf); `round_to_precision` is the same for any format.
            with np.errstate(over="ignore"):
                return x.astype(self.native_dtype).astype(np.float64)
        return round_to_precision(x, self.precision, self.min_exponent, self.max_value)

    def spacing(self, x: ArrayLike) -> np.ndarray:
        x = np.asarray(x, np.float64)
        return np.ldexp(1.0, self._exponent(x) - (self.precision - 1))

    def literal(self, value: float) -> dict[str, str]:
        value = self.check_value(value)
        hex_text = _hex(value)
        decimal = self.shortest_decimal(value)
        return {
            "hex": hex_text,
            "decimal": decimal,
            "c": f"{hex_text}{self.c_suffix}",
            "glsl": f"{decimal}{self.glsl_suffix}",
        }

    def shortest_decimal(self, value: float) -> str:
        """The shortest decimal string that rounds back to `value` in this format."""
        value = self.check_value(value)
        for digits in range(1, 18):
            text = f"{value:.{digits}g}"
            if float(self.round(float(text))) == value:
                break
        if "e" not in text and "." not in text:
            text += ".0"
        return text

    # Ordered keys: key k >= 0 is the k-th non-negative value (0, the subnormals, then the
    # normals binade by binade: the IEEE bit pattern without the sign), key -k its negative.
    # Consecutive keys are consecutive values, so ranges of keys enumerate `[a, b]` exactly.

    def key(self, x: ArrayLike) -> np.ndarray:
        """Ordered integer key of each value `x` of the format (int64)."""
        x = np.asarray(x, np.float64)
        if not np.all(np.isfinite(x)) or not np.all(self.contains(x)):
            raise ValueError("`key` takes finite values of the format only.")
        mag = np.abs(x)
        e = self._exponent(mag)
        half = 1 << (self.precision - 1)
        m = np.ldexp(mag, -(e - (self.precision - 1))).astype(np.int64)
        biased = np.where(m >= half, e - self.min_exponent + 1, 0)
        k = biased * half + (m - np.where(m >= half, half, 0))
        return np.where(x < 0, -k, k).astype(np.int64)

    def from_key(self, keys: ArrayLike) -> np.ndarray:
        """Inverse of `key` (float64 array)."""
        keys = np.asarray(keys, np.int64)
        k = np.abs(keys)
        bits = self._native_bits()
        if bits is not None and (k.size == 0 or int(k.max()) < bits[1]):
            # For an IEEE interchange format the key of a finite non-negative value is its
            # bit pattern (the biased exponent, then the significand): a view reads the same
            # values, much faster (keys past the largest value take the general path).
            value = k.astype(bits[0]).view(self.native_dtype).astype(np.float64)
            return np.where(keys < 0, -value, value)
        half = 1 << (self.precision - 1)
        biased = k // half
        m = np.where(biased > 0, half + k % half, k % half)
        e = np.where(biased > 0, biased - 1 + self.min_exponent, self.min_exponent)
        with np.errstate(over="ignore"):  # keys past the largest value give inf
            value = np.ldexp(m.astype(np.float64), (e - (self.precision - 1)).astype(np.int64))
        return np.where(keys < 0, -value, value)

    def key_range(self, a: float, b: float) -> tuple[int, int]:
        """Keys `(first, last)` of the smallest and largest value in `[a, b]`
        (`first > last` when there is none)."""
        a = max(float(a), -self.max_value)
        b = min(float(b), self.max_value)
        lo = float(self.round(a))
        if lo < a:
            lo = float(self.from_key(self.key(lo) + 1))
        hi = float(self.round(b))
        if hi > b:
            hi = float(self.from_key(self.key(hi) - 1))
        return int(self.key(lo)), int(self.key(hi))

    def count(self, a: float, b: float) -> int:
        """How many values of the format lie in `[a, b]` (`0` and `-0` count once)."""
        first, last = self.key_range(a, b)
        return max(0, last - first + 1)

    def values(self, a: float, b: float, *, max_count: int = 2**24) -> np.ndarray:
        """Every value of the format in `[a, b]`, increasing (float64 array).

        **Raises:** `ValueError` when there are more than `max_count` of them.
        """
        first, last = self.key_range(a, b)
        count = max(0, last - first + 1)
        if count > max_count:
            raise ValueError(
                f"[{a}, {b}] holds {count} {self.name} values, more than max_count = {max_count}."
            )
        return self.from_key(np.arange(first, last + 1))


class Float64(AbstractFloatingFormat):
    """IEEE 754 binary64 (`double`): 53-bit significand."""

    precision: ClassVar[int] = 53
    min_exponent: ClassVar[int] = -1022
    max_exponent: ClassVar[int] = 1023
    name: ClassVar[str] = "float64"
    c_type: ClassVar[str] = "double"
    glsl_type: ClassVar[str] = "double"
    c_suffix: ClassVar[str] = ""
    glsl_suffix: ClassVar[str] = "lf"
    native_dtype: ClassVar[type | None] = np.float64


class Float32(AbstractFloatingFormat):
    """IEEE 754 binary32 (`float`): 24-bit significand, exponents -126..127. A GLSL `float`."""

    precision: ClassVar[int] = 24
    min_exponent: ClassVar[int] = -126
    max_exponent: ClassVar[int] = 127
    name: ClassVar[str] = "float32"
    c_type: ClassVar[str] = "float"
    glsl_type: ClassVar[str] = "float"
    c_suffix: ClassVar[str] = "f"
    glsl_suffix: ClassVar[str] = ""
    native_dtype: ClassVar[type | None] = np.float32


class Float16(AbstractFloatingFormat):
    """IEEE 754 binary16 (half): 11-bit significand, exponents -14..15. C `_Float16`
    (suffix `f16`), GLSL `float16_t` (suffix `hf`, `GL_EXT_shader_explicit_arithmetic_types`)."""

    precision: ClassVar[int] = 11
    min_exponent: ClassVar[int] = -14
    max_exponent: ClassVar[int] = 15
    name: ClassVar[str] = "float16"
    c_type: ClassVar[str] = "_Float16"
    glsl_type: ClassVar[str] = "float16_t"
    c_suffix: ClassVar[str] = "f16"
    glsl_suffix: ClassVar[str] = "hf"
    native_dtype: ClassVar[type | None] = np.float16


class BFloat16(AbstractFloatingFormat):
    """bfloat16 (brain float): 8-bit significand, float32's exponent range -126..127.
    C `__bf16` (suffix `bf16`, GCC/Clang); GLSL has no bfloat16 literal: written as a
    `float` that converts exactly (`GL_EXT_bfloat16` converts with `bfloat16_t(...)`)."""

    precision: ClassVar[int] = 8
    min_exponent: ClassVar[int] = -126
    max_exponent: ClassVar[int] = 127
    name: ClassVar[str] = "bfloat16"
    c_type: ClassVar[str] = "__bf16"
    glsl_type: ClassVar[str] = "bfloat16_t"
    c_suffix: ClassVar[str] = "bf16"
    glsl_suffix: ClassVar[str] = ""
    native_dtype: ClassVar[type | None] = None


class Fixed(AbstractFormat):
    """Binary fixed point with `fraction_bits` bits after the point: the multiples of
    `2^-fraction_bits` (integer part unbounded), `0 <= fraction_bits <= 60`."""

    fraction_bits: int = eqx.field(static=True)

    def __check_init__(self):
        if (
            not isinstance(self.fraction_bits, int | np.integer)
            or isinstance(self.fraction_bits, bool)
            or not 0 <= self.fraction_bits <= 60
        ):
            raise ValueError(
                f"Fixed(fraction_bits) needs an integer in 0..60; got {self.fraction_bits!r}."
            )

    @property
    def label(self) -> str:
        return f"fixed:{self.fraction_bits}"

    def round(self, x: ArrayLike) -> np.ndarray:
        x = np.asarray(x, np.float64)
        return np.ldexp(np.round(np.ldexp(x, self.fraction_bits)), -self.fraction_bits)

    def spacing(self, x: ArrayLike) -> np.ndarray:
        return np.full(np.shape(x), math.ldexp(1.0, -self.fraction_bits))

    def literal(self, value: float) -> dict[str, str]:
        value = self.check_value(value)
        integer = int(round(math.ldexp(value, self.fraction_bits)))
        exact = format(_ExactDecimal(value), "f")
        if "." not in exact:
            exact += ".0"
        return {
            "hex": _hex(value),
            "decimal": exact,
            "integer": f"{integer} * 2^-{self.fraction_bits}",
            "c": f"{_hex(value)}",
            "glsl": exact,
        }


class Decimal(AbstractFormat):
    """Decimal fixed point with `digits` digits after the point, as a paper prints
    coefficients (`0.681`): the value `k 10^-digits` is represented by its nearest float64
    (what `float("0.681")` gives), `0 <= digits <= 15`."""

    digits: int = eqx.field(static=True)

    def __check_init__(self):
        if (
            not isinstance(self.digits, int | np.integer)
            or isinstance(self.digits, bool)
            or not 0 <= self.digits <= 15
        ):
            raise ValueError(f"Decimal(digits) needs an integer in 0..15; got {self.digits!r}.")

    @property
    def label(self) -> str:
        return f"decimal:{self.digits}"

    def integers(self, x: ArrayLike) -> np.ndarray:
        """The integers `k` with `k 10^-digits` nearest to `x`."""
        return np.round(np.asarray(x, np.float64) * 10.0**self.digits)

    def round(self, x: ArrayLike) -> np.ndarray:
        return self.integers(x) / 10.0**self.digits

    def spacing(self, x: ArrayLike) -> np.ndarray:
        return np.full(np.shape(x), 10.0**-self.digits)

    def literal(self, value: float) -> dict[str, str]:
        text = f"{self.check_value(value):.{self.digits}f}"
        if self.digits == 0:
            text += ".0"
        return {"decimal": text, "c": text, "glsl": text}


FLOATING_FORMATS: tuple[type[AbstractFloatingFormat], ...] = (Float16, BFloat16, Float32, Float64)


def evaluation_format(formats) -> AbstractFloatingFormat:
    """The floating format a shader computes a polynomial with these coefficient `formats` in:
    the widest of them when all are floating, else float32 (fixed-point and decimal
    coefficients are stored, not computed in)."""
    formats = tuple(formats)
    if formats and all(isinstance(f, AbstractFloatingFormat) for f in formats):
        return max(formats, key=lambda f: f.precision)
    return Float32()


def horner_source(
    coefficients: ArrayLike,
    format: AbstractFloatingFormat,
    language: str = "glsl",
    variable: str = "z",
) -> str:
    """One line of shader code computing `p = c_0 + c_1 z + ...` by Horner's rule in the
    floating `format`: `language` `"glsl"` (`float p = 0.68066406 + z * (...);`) or `"c"`
    (exact hexadecimal literals with the type's suffix), the ascending `coefficients` written
    as `format` stores them. Zero coefficients (absent monomials) are left out: adding an
    exact 0 changes nothing, so the line computes what Horner over every power computes."""
    if not isinstance(format, AbstractFloatingFormat):
        raise ValueError(f"horner_source needs a floating format; got {format!r}.")
    if language not in ("glsl", "c"):
        raise ValueError(f"`language` must be 'glsl' or 'c'; got {language!r}.")
    stored = [float(format.round(c)) for c in np.ravel(np.asarray(coefficients, np.float64))]
    if not stored:
        raise ValueError("horner_source needs at least one coefficient.")
    texts = [format.literal(c)[language] for c in stored]
    expr = texts[-1]
    for text, c in zip(texts[-2::-1], stored[-2::-1]):
        expr = f"{variable} * ({expr})" if c == 0 else f"{text} + {variable} * ({expr})"
    kind = format.glsl_type if language == "glsl" else format.c_type
    return f"{kind} p = {expr};"
