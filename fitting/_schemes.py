"""How a shader evaluates a polynomial: evaluation schemes as small straight-line programs, one
program for the three things a shader programmer asks of a form: its source code, its
operation count and its error in a number format, measured on that very program.

- `Horner()`: `c0 + z (c1 + z (c2 + ...))`, one multiply-add per power; for a polynomial of
  one parity (odd `sin`, even `cos`) in `w = z^2` (`square=None`, the default, does this when
  it applies): `z (c1 + w (c3 + w (c5 + w c7)))`, about half the multiplications.
- `Estrin()`: Estrin's scheme (Knuth, *TAOCP* vol. 2, 4.6.4): pairs `c_2i + c_2i+1 v` combined
  with `v^2`, `v^4`, ... in a tree, the same number of operations as Horner or a few more, but
  a dependency chain of `O(log n)` instead of `O(n)` (instruction-level parallelism); `v` is
  `z`, or `z^2` for a polynomial of one parity.

With `fma=True` each multiply-add is one fused operation (`fma(a, b, c)`, rounded once), as
GPU compilers usually emit; the source writes it explicitly, so the code as emitted computes
what is measured. Every program is evaluated in a binary floating format with each operation
rounded to it (`evaluate_in_format`), exactly as `fitting.horner_in_format` does Horner's rule.
"""

import dataclasses
import math

import equinox as eqx
import numpy as np
from jaxtyping import ArrayLike

from ._checks import check_coefficients
from ._formats import AbstractFloatingFormat, Float32
from ._result import AbstractResult


def check_format(format) -> AbstractFloatingFormat:
    if not isinstance(format, AbstractFloatingFormat):
        raise ValueError(
            "Horner evaluation needs a binary floating format (fitting.Float32(), Float16(), "
            f"BFloat16()); got {format!r}. Fixed and decimal coefficients are stored, not "
            "computed in: evaluate them in the shader's float format, e.g. fitting.Float32()."
        )
    return format


def fused_sum(product: np.ndarray, addend: np.ndarray) -> np.ndarray:
    """`product + addend` (exact float64 inputs) rounded to odd in float64: the float64
    neighbour with an odd last bit when the sum is inexact."""
    with np.errstate(invalid="ignore", over="ignore"):
        s = product + addend
        bb = s - product
        err = (product - (s - bb)) + (addend - bb)
    inexact = err != 0
    if np.all(np.isfinite(s)):
        # On the bit pattern (the same values as below, faster): one ulp toward zero where
        # TwoSum's error has the other sign (the sum was rounded away from zero), then the
        # last bit set where inexact (the odd neighbour; an odd truncation stays).
        bits = s.view(np.int64) - (inexact & ((err < 0) != (s < 0)))
        return np.where(inexact, bits | 1, bits).view(np.float64)
    toward_zero = inexact & (np.sign(err) != np.sign(s))
    truncated = np.where(toward_zero, np.nextafter(s, 0.0), s)
    even = (truncated.view(np.int64) & 1) == 0
    away = np.nextafter(truncated, np.copysign(np.inf, truncated))
    return np.where(inexact & even, away, truncated)


def fused_round(
    format: AbstractFloatingFormat, product: np.ndarray, addend: np.ndarray
) -> np.ndarray:
    """`format.round(fused_sum(product, addend))`: the exact `product + addend` (exact
    float64 inputs) rounded once to `format` (`precision <= 51`), computed faster.

    The float64 sum `s` rounds to the format as the round-to-odd sum does except where `s`
    is exactly halfway between two values of the format: round-to-odd moves `s` at most to
    its float64 neighbour, and no halfway point lies strictly between two neighbours. So
    only those sums (their low `53 - precision` bits are `100...0`), the subnormal range
    and non-finite sums take `fused_sum`."""
    product, addend = np.broadcast_arrays(
        np.asarray(product, np.float64), np.asarray(addend, np.float64)
    )
    with np.errstate(invalid="ignore", over="ignore"):
        s = product + addend
    rounded = np.array(format.round(s), np.float64)
    drop = 53 - format.precision
    low = s.view(np.int64) & ((1 << drop) - 1)
    with np.errstate(invalid="ignore"):
        risky = (low == (1 << (drop - 1))) | ~(np.abs(s) >= math.ldexp(1.0, format.min_exponent))
    risky |= ~np.isfinite(s)
    if np.any(risky):
        rounded[risky] = format.round(fused_sum(product[risky], addend[risky]))
    return rounded


@dataclasses.dataclass(frozen=True)
class Program:
    """A straight-line program: `instructions[i]` computes value `i` from earlier values:
    `("var",)`, `("const", c)`, `("mul", i, j)`, `("add", i, j)`, `("fma", i, j, k)`
    (`v_i * v_j + v_k`, one rounding); the last value is `p(z)`."""

    instructions: tuple

    @property
    def counts(self) -> dict[str, int]:
        """Multiplies, adds and fused multiply-adds."""
        kinds = [op[0] for op in self.instructions]
        counts = {k: kinds.count(k) for k in ("mul", "add", "fma")}
        if "div" in kinds:
            counts["div"] = kinds.count("div")
        return counts

    @property
    def depth(self) -> int:
        """Operations on the longest dependency chain (the latency in operations)."""
        depth = []
        for op in self.instructions:
            depth.append(0 if op[0] in ("var", "const") else 1 + max(depth[i] for i in op[1:]))
        return depth[-1]


class _Builder:
    def __init__(self, fma: bool):
        self.ops: list[tuple] = [("var",)]
        self.fma = fma

    def emit(self, op: tuple) -> int:
        self.ops.append(op)
        return len(self.ops) - 1

    def const(self, c: float) -> int:
        return self.emit(("const", float(c)))

    def is_zero(self, i: int) -> bool:
        return self.ops[i] == ("const", 0.0)

    def mul(self, i: int, j: int) -> int:
        return self.emit(("mul", i, j))

    def square(self) -> int:
        """`w = z * z`, computed once however many parts use it."""
        if ("mul", 0, 0) in self.ops:
            return self.ops.index(("mul", 0, 0))
        return self.mul(0, 0)

    def madd(self, i: int, j: int, k: int) -> int:
        """`v_i * v_j + v_k`: one fused operation or a multiply and an add; an exact zero
        addend is left out (adding 0 changes nothing)."""
        if self.is_zero(k):
            return self.mul(i, j)
        if self.fma:
            return self.emit(("fma", i, j, k))
        return self.emit(("add", self.mul(i, j), k))

    def horner(self, a: list[float], v: int) -> int:
        acc = self.const(a[-1])
        for coefficient in a[-2::-1]:
            acc = self.madd(acc, v, self.const(coefficient))
        return acc

    def estrin(self, a: list[float], v: int) -> int:
        terms = []
        for i in range(0, len(a), 2):
            low = self.const(a[i])
            if i + 1 < len(a) and a[i + 1] != 0:
                terms.append(self.madd(self.const(a[i + 1]), v, low))
            else:
                terms.append(low)
        power = v
        while len(terms) > 1:
            power = self.mul(power, power)
            pairs = []
            for i in range(0, len(terms), 2):
                if i + 1 < len(terms) and not self.is_zero(terms[i + 1]):
                    pairs.append(self.madd(terms[i + 1], power, terms[i]))
                else:
                    pairs.append(terms[i])
            terms = pairs
        return terms[0]


def _parity(c: np.ndarray) -> int | None:
    """0 or 1 if every nonzero coefficient is of an even or of an odd power (and the degree
    is at least 2, so that `z^2` helps), else None."""
    powers = np.flatnonzero(c)
    if powers.size == 0 or powers[-1] < 2:
        return None
    parities = set((powers % 2).tolist())
    return parities.pop() if len(parities) == 1 else None


def _trimmed(coefficients) -> np.ndarray:
    c = check_coefficients(coefficients)
    top = np.flatnonzero(c)
    return c[: top[-1] + 1] if top.size else c[:1]


class AbstractScheme(eqx.Module):
    """An evaluation scheme: `program(coefficients, fma)` builds its straight-line program."""

    label: eqx.AbstractClassVar[str]

    def program(self, coefficients: ArrayLike, fma: bool = False) -> Program:
        """The program computing the scheme's function of the ascending `coefficients`."""
        builder = _Builder(bool(fma))
        self.emit(builder, coefficients)
        return Program(tuple(builder.ops))

    def emit(self, builder: "_Builder", coefficients: ArrayLike) -> int:
        raise NotImplementedError


class _AbstractPolynomialScheme(AbstractScheme):
    """A scheme for `sum_k c_k z^k`. `square`: evaluate a polynomial of one parity in `z^2`
    (`None`: when it applies)."""

    square: bool | None = None

    def emit(self, builder: "_Builder", coefficients: ArrayLike) -> int:
        c = _trimmed(coefficients)
        parity = _parity(c)
        if self.square is True and parity is None:
            raise ValueError(
                f"{type(self).__name__}(square=True) needs a polynomial of one parity (only odd "
                "or only even powers, degree >= 2); use square=None or False."
            )
        if self.square is not False and parity is not None:
            w = builder.square()
            inner = self._build(builder, c[parity::2].tolist(), w)
            if parity:
                inner = builder.mul(0, inner)
            return inner
        return self._build(builder, c.tolist(), 0)

    def _build(self, builder: _Builder, a: list[float], v: int) -> int:
        raise NotImplementedError


class Horner(_AbstractPolynomialScheme):
    """Horner's rule (in `z^2` for a polynomial of one parity unless `square=False`)."""

    label = "Horner"

    def _build(self, builder, a, v):
        return builder.horner(a, v)


class Estrin(_AbstractPolynomialScheme):
    """Estrin's scheme (in `z^2` for a polynomial of one parity unless `square=False`)."""

    label = "Estrin"

    def _build(self, builder, a, v):
        return builder.estrin(a, v)


class Quotient(AbstractScheme):
    """`p(z) / q(z)` with one division: the coefficients given to `program` are `p`'s,
    `denominator` holds `q`'s (ascending), each evaluated by `scheme` (`w = z^2` shared)."""

    denominator: tuple[float, ...]
    scheme: _AbstractPolynomialScheme = Horner()

    label = "quotient"

    def emit(self, builder: "_Builder", coefficients: ArrayLike) -> int:
        numerator = self.scheme.emit(builder, coefficients)
        denominator = self.scheme.emit(builder, np.asarray(self.denominator))
        return builder.emit(("div", numerator, denominator))


def evaluate_in_format(
    program: Program, coefficients_format: AbstractFloatingFormat, x: ArrayLike
) -> np.ndarray:
    """`program` at the points `x` (any shape, rounded to the format first), every constant
    rounded to `format` and every operation rounded to it (a fused multiply-add once): what a
    shader computing in that format returns. Float64 numpy array of values of the format."""
    fmt = check_format(coefficients_format)
    if any(op[0] == "fma" for op in program.instructions) and fmt.precision > 26:
        raise ValueError(f"fma is implemented for formats of <= 26 bits, not {fmt.label}.")
    x = fmt.round(np.asarray(x, np.float64))
    native = isinstance(fmt, Float32)
    # Each value as float64 and, for float32, as float32 too (made from the other on first
    # use): every value is one of the format, so the casts are exact, and float32 arithmetic
    # on float32 arrays needs no cast per operation.
    wide: list[np.ndarray | None] = []
    narrow: list[np.ndarray | None] = []

    def as_wide(i):
        if wide[i] is None:
            wide[i] = narrow[i].astype(np.float64)
        return wide[i]

    def as_narrow(i):
        if narrow[i] is None:
            narrow[i] = wide[i].astype(np.float32)
        return narrow[i]

    with np.errstate(over="ignore", invalid="ignore"):
        for op in program.instructions:
            kind = op[0]
            value, value32 = None, None
            if kind == "var":
                value = x
            elif kind == "const":
                value = np.full_like(x, float(fmt.round(op[1])))
            elif kind == "fma":
                u, v, w = (as_wide(i) for i in op[1:])
                value = fused_round(fmt, u * v, w)
            elif native:
                value32 = _arithmetic(kind, as_narrow(op[1]), as_narrow(op[2]))
            else:
                # One rounding in float64 then one to the format: the same as one to the
                # format for + - * / when float64 has 2p + 2 bits or more (p <= 25).
                value = fmt.round(_arithmetic(kind, as_wide(op[1]), as_wide(op[2])))
            wide.append(value)
            narrow.append(value32)
    return as_wide(len(wide) - 1)


def _arithmetic(kind: str, u, v):
    if kind == "mul":
        return u * v
    if kind == "add":
        return u + v
    with np.errstate(divide="ignore", invalid="ignore"):
        return u / v


def source(
    program: Program, format: AbstractFloatingFormat, language: str = "glsl", variable: str = "z"
) -> str:
    """Shader code for `program`: `language` `"glsl"` or `"c"`, constants as `format` stores
    them (`format.literal`), a value used more than once (`w = z * z`) in a named temporary,
    fused multiply-adds as `fma(...)` (`fmaf` in C for float)."""
    if language not in ("glsl", "c"):
        raise ValueError(f"`language` must be 'glsl' or 'c'; got {language!r}.")
    fmt = check_format(format)
    kind = fmt.glsl_type if language == "glsl" else fmt.c_type
    fma_name = "fmaf" if language == "c" and isinstance(fmt, Float32) else "fma"
    uses = [0] * len(program.instructions)
    for op in program.instructions:
        if op[0] in ("mul", "add", "fma", "div"):
            for i in op[1:]:
                uses[i] += 1
    texts: list[str] = []
    lines: list[str] = []
    names = iter(["w", "w2", "w4", "w8", "w16", "w32", "w64"] + [f"t{k}" for k in range(99)])
    for i, op in enumerate(program.instructions):
        if op[0] == "var":
            text = variable
        elif op[0] == "const":
            text = fmt.literal(float(fmt.round(op[1])))[language]
        elif op[0] == "mul":
            left = _operand(texts, program, op[1], ("add",))
            right = _operand(texts, program, op[2], ("add", "mul"))
            text = f"{left} * {right}"
        elif op[0] == "add":
            text = f"{texts[op[1]]} + {_operand(texts, program, op[2], ('add',))}"
        elif op[0] == "div":
            left = _operand(texts, program, op[1], ("add", "mul"))
            right = _operand(texts, program, op[2], ("add", "mul"))
            text = f"{left} / {right}"
        else:
            text = f"{fma_name}({texts[op[1]]}, {texts[op[2]]}, {texts[op[3]]})"
        last = i == len(program.instructions) - 1
        if uses[i] > 1 and op[0] not in ("var", "const") and not last:
            name = next(names)
            lines.append(f"{kind} {name} = {text};")
            text = name
        texts.append(text)
    lines.append(f"{kind} p = {texts[-1]};")
    return " ".join(lines)


def _operand(texts: list[str], program: Program, i: int, grouped: tuple[str, ...]) -> str:
    """An operand, parenthesised where it is an inline operation of a kind in `grouped` (so
    that the text, read left to right as C and GLSL do, computes the program's order)."""
    text = texts[i]
    inline = " " in text and not text.startswith("fma")
    return f"({text})" if program.instructions[i][0] in grouped and inline else text


class ShaderCode(AbstractResult):
    """One evaluation form of a polynomial (see `shader_code`).

    - `scheme`: `"Horner"` or `"Estrin"`; `square`: evaluated in `z^2`; `fma`: fused
      multiply-adds.
    - `glsl`, `c`: the code, one line each.
    - `multiplies`, `adds`, `fmas`, `divisions` (1 for a rational `p / q`): the operation
      count; `operations` their sum.
    - `depth`: operations on the longest dependency chain (latency).
    """

    scheme: str = eqx.field(static=True)
    square: bool = eqx.field(static=True)
    fma: bool = eqx.field(static=True)
    glsl: str = eqx.field(static=True)
    c: str = eqx.field(static=True)
    multiplies: int = eqx.field(static=True)
    adds: int = eqx.field(static=True)
    fmas: int = eqx.field(static=True)
    depth: int = eqx.field(static=True)
    divisions: int = eqx.field(static=True, default=0)

    @property
    def operations(self) -> int:
        return self.multiplies + self.adds + self.fmas + self.divisions


def shader_code(
    coefficients: ArrayLike,
    format: AbstractFloatingFormat,
    *,
    scheme: AbstractScheme = Horner(),
    fma: bool = False,
    variable: str = "z",
) -> ShaderCode:
    """The GLSL and C code of `p = sum_k c_k z^k` in `scheme` (default: Horner, in `z^2` for
    a polynomial of one parity), computing in `format` with or without fused multiply-adds,
    and its operation count. `fitting.format_error(..., scheme=scheme, fma=fma)` measures the
    error of this very code.

    **Example:**

    ```python
    code = fitting.shader_code([0, 1, 0, -1/6, 0, 1/120], fitting.Float32())
    code.glsl        # 'float w = z * z; float p = z * (1.0 + w * (-0.16666667 + w * ...));'
    code.multiplies  # 4
    ```
    """
    if not isinstance(scheme, AbstractScheme):
        raise ValueError(f"`scheme` must be fitting.Horner() or fitting.Estrin(); got {scheme!r}.")
    program = scheme.program(coefficients, fma)
    counts = program.counts
    square = ("mul", 0, 0) in program.instructions
    return ShaderCode(
        scheme=scheme.label,
        square=square,
        fma=bool(fma),
        glsl=source(program, format, "glsl", variable),
        c=source(program, format, "c", variable),
        multiplies=counts["mul"],
        adds=counts["add"],
        fmas=counts["fma"],
        divisions=counts.get("div", 0),
        depth=program.depth,
    )
