"""Safe formulas in one variable (`z`, `x`, ...): parsed with `ast`, checked against a
whitelist, never passed to `eval`.

A formula such as `1/sqrt(2+z)` becomes an `Expr`, which evaluates

- in JAX (`expr(z)`: traceable, differentiable, jit-able), and
- in outward-rounded interval arithmetic with a derivative (`expr.taylor1(x)`), which is what
  `fitting.certified_error_bound` needs for a bound that is rigorous over the reals.

Grammar: numbers, one free variable (any name that is not a function or a constant: `z`,
`x`, `theta`; `z` when there is none), the constants `pi` and `e`, `+ - * /`, powers written
`**` or `^` (unary `+ -`), parentheses, and calls of the functions in `FUNCTIONS` (one
argument, `min`, `max` and `pow` two) under their names or the `ALIASES` (`arcsin`, `ln`).
Subtrees of numeric literals fold exactly (`z**(4/2)` is the integer power `z**2`). Anything
else (attribute access, a second variable, keywords, strings, comprehensions, lambdas, ...) is
rejected with a message naming it.
"""

import ast
import dataclasses
import difflib
import fractions
import functools
import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import jax.scipy.special
import numpy as np

from ._interval import Interval, Taylor1


def _min(u, v):
    return jnp.minimum(u, v)


def _max(u, v):
    return jnp.maximum(u, v)


def _pow(u, v):
    return u**v


# name -> (JAX implementation, uses a libm function that is not correctly rounded, arity)
FUNCTIONS = {
    "sqrt": (jnp.sqrt, False, 1),
    "cbrt": (jnp.cbrt, True, 1),
    "exp": (jnp.exp, True, 1),
    "exp2": (jnp.exp2, True, 1),
    "expm1": (jnp.expm1, True, 1),
    "log": (jnp.log, True, 1),
    "log2": (jnp.log2, True, 1),
    "log10": (jnp.log10, True, 1),
    "log1p": (jnp.log1p, True, 1),
    "sin": (jnp.sin, True, 1),
    "cos": (jnp.cos, True, 1),
    "tan": (jnp.tan, True, 1),
    "asin": (jnp.arcsin, True, 1),
    "acos": (jnp.arccos, True, 1),
    "atan": (jnp.arctan, True, 1),
    "sinh": (jnp.sinh, True, 1),
    "cosh": (jnp.cosh, True, 1),
    "tanh": (jnp.tanh, True, 1),
    "asinh": (jnp.arcsinh, True, 1),
    "acosh": (jnp.arccosh, True, 1),
    "atanh": (jnp.arctanh, True, 1),
    "abs": (jnp.abs, False, 1),
    "erf": (jax.scipy.special.erf, True, 1),
    "erfc": (jax.scipy.special.erfc, True, 1),
    "min": (_min, False, 2),
    "max": (_max, False, 2),
    "pow": (_pow, True, 2),
}
# Other spellings of the same functions (numpy's, C's, Sollya's and the usual ones).
ALIASES = {
    "arcsin": "asin",
    "arccos": "acos",
    "arctan": "atan",
    "arcsinh": "asinh",
    "arccosh": "acosh",
    "arctanh": "atanh",
    "ln": "log",
    "fabs": "abs",
    "power": "pow",
    "minimum": "min",
    "maximum": "max",
    "fmin": "min",
    "fmax": "max",
}
CONSTANTS = {"pi": math.pi, "e": math.e}
_MAX_LENGTH = 1000
_MAX_INTEGER_POWER = 64
# Prefixes a user may paste from Python (`np.exp(x)`, `math.sin(x)`): refused, with the fix.
_MODULES = ("np", "numpy", "jnp", "math", "jax", "scipy", "torch")

_NOT_FINITE = ("inf", "infinity", "nan", "oo")

_BINARY = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow"}


def canonical_function(name: str) -> str | None:
    """The `FUNCTIONS` name of a function spelled `name` (an alias included), or None."""
    name = ALIASES.get(name, name)
    return name if name in FUNCTIONS else None


def _grammar() -> str:
    return (
        "Use numbers, one variable (z, x, ...), pi, e, + - * / ** ^ and the functions "
        f"{', '.join(sorted(FUNCTIONS))} (also {', '.join(sorted(ALIASES))})."
    )


def _reject(what: str, text: str, name: str | None = None) -> ValueError:
    hint = ""
    if name is not None:
        close = difflib.get_close_matches(
            name, [*FUNCTIONS, *ALIASES, *CONSTANTS], n=1, cutoff=0.75
        )
        hint = f" Did you mean {close[0]!r}?" if close and close[0] != name else ""
    return ValueError(f"Formula {text!r}: {what} is not allowed.{hint} {_grammar()}")


def _called_names(tree: ast.AST) -> set[int]:
    """Ids of the names that are not variables: called functions and module prefixes."""
    called = {id(node.func) for node in ast.walk(tree) if isinstance(node, ast.Call)}
    return called | {id(node.value) for node in ast.walk(tree) if isinstance(node, ast.Attribute)}


def free_variable(tree: ast.AST, text: str) -> str | None:
    """The one name of the formula that is neither a function nor a constant (None if there
    is none); two such names are refused."""
    called = _called_names(tree)
    names = sorted(
        {
            node.id
            for node in ast.walk(tree)
            if isinstance(node, ast.Name) and id(node) not in called and node.id not in CONSTANTS
        }
    )
    if len(names) > 1:
        raise ValueError(
            f"Formula {text!r} has {len(names)} free variables ({', '.join(names)}); a "
            "formula of one variable is fitted: write the others as numbers."
        )
    if names and canonical_function(names[0]) is not None:
        raise ValueError(
            f"Formula {text!r}: {names[0]!r} is a function; call it, as in {names[0]}(z)."
        )
    return names[0] if names else None


def _rational_values(tree: ast.AST) -> dict[int, fractions.Fraction | None]:
    """The exact value of each subtree built from numeric literals with `+ - * /`, unary
    signs and small integer powers (`1/3`, `-(2**-3)`), by node id (None for the others):
    folded into one constant, its only rounding is the final conversion to float64 (within
    half an ulp, which `Interval.real` covers). Iterative (post-order), as `_compile` is."""
    values: dict[int, fractions.Fraction | None] = {}
    pending: list[tuple[ast.AST, bool]] = [(tree, False)]
    while pending:
        node, done = pending.pop()
        children = [c for c in ast.iter_child_nodes(node) if isinstance(c, ast.expr)]
        if not done:
            pending.append((node, True))
            pending.extend((c, False) for c in children)
            continue
        values[id(node)] = _fold(node, values)
    return values


def _fold(node: ast.AST, values: dict) -> fractions.Fraction | None:
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        return fractions.Fraction(value) if math.isfinite(float(value)) else None
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        inner = values.get(id(node.operand))
        if inner is None:
            return None
        return -inner if isinstance(node.op, ast.USub) else inner
    if not (isinstance(node, ast.BinOp) and type(node.op) in _BINARY):
        return None
    left, right = values.get(id(node.left)), values.get(id(node.right))
    if left is None or right is None:
        return None
    if isinstance(node.op, ast.Add):
        return left + right
    if isinstance(node.op, ast.Sub):
        return left - right
    if isinstance(node.op, ast.Mult):
        return left * right
    if isinstance(node.op, ast.Div):
        return None if right == 0 else left / right
    if right.denominator == 1 and abs(right) <= _MAX_INTEGER_POWER and left != 0:
        return left ** int(right)
    return None


def _leaf(node: ast.AST, text: str, variable: str | None) -> tuple:
    """The instruction of a leaf node (a number or a name)."""
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _reject(f"the constant {value!r}", text)
        if not math.isfinite(float(value)):
            raise _reject(f"the non-finite constant {value!r}", text)
        return ("const", float(value))
    if variable is not None and node.id == variable:
        return ("var",)
    if node.id in CONSTANTS:
        return ("const", CONSTANTS[node.id])
    if variable is None:
        if node.id.lower() in _NOT_FINITE:
            raise ValueError(
                f"Constant formula {text!r} is not finite: give a finite number (a domain is a "
                "closed, bounded interval; coefficients are finite)."
            )
        if canonical_function(node.id) is not None:
            raise ValueError(
                f"Constant formula {text!r}: {node.id!r} is a function; call it, as in "
                f"{node.id}(1)."
            )
        raise _reject(f"the name {node.id!r} (this formula must be a constant)", text, node.id)
    raise _reject(f"the name {node.id!r}", text, node.id)


def _check_inner(node: ast.AST, text: str) -> None:
    """Reject an operator or call node that is not in the grammar."""
    if isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, ast.USub | ast.UAdd):
            raise _reject(f"the operator {type(node.op).__name__}", text)
    elif isinstance(node, ast.BinOp):
        if type(node.op) not in _BINARY:
            raise _reject(f"the operator {type(node.op).__name__}", text)
    elif isinstance(node, ast.Call):
        func = node.func
        if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name):
            if func.value.id in _MODULES and canonical_function(func.attr) is not None:
                raise ValueError(
                    f"Formula {text!r}: write {canonical_function(func.attr)}(...), not "
                    f"{func.value.id}.{func.attr}(...) (formulas name functions without a "
                    "module)."
                )
        if not isinstance(func, ast.Name) or canonical_function(func.id) is None:
            if isinstance(func, ast.Name):
                raise _reject(f"the function {func.id!r}", text, func.id)
            raise _reject(f"the function {type(func).__name__!r}", text)
        name = canonical_function(func.id)
        arity = FUNCTIONS[name][2]
        if node.keywords or len(node.args) != arity:
            count = "one positional argument" if arity == 1 else f"{arity} positional arguments"
            raise _reject(f"calling {func.id} with other than {count}", text)
    else:
        raise _reject(f"the syntax {type(node).__name__}", text)


def _operands(node: ast.AST) -> list[ast.AST]:
    if isinstance(node, ast.UnaryOp):
        return [node.operand]
    if isinstance(node, ast.BinOp):
        return [node.left, node.right]
    return list(node.args)


def _is_power(node: ast.AST) -> bool:
    if isinstance(node, ast.BinOp):
        return isinstance(node.op, ast.Pow)
    return isinstance(node, ast.Call) and canonical_function(node.func.id) == "pow"


def _constant_instruction(value: fractions.Fraction, text: str) -> tuple:
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise _reject(f"the non-finite constant {value}", text)
    return ("const", number)


def _compile(root: ast.AST, text: str, variable: str | None) -> tuple:
    """The formula as a postfix program (a tuple of instructions for a stack machine).

    Iterative, so that nesting depth is limited by the formula's length only (a recursive
    compiler or evaluator hits Python's recursion limit on, e.g., 999 unary minus signs).
    Chains of unary signs fold (`--z` is `z`), a subtree of numeric literals folds exactly
    into one number (`1/3`, `-2**-3`), and an integer constant exponent (`z**2`, `z^-1`,
    `pow(z, 4/2)`) becomes `ipow` (exact for negative bases, tight intervals); another
    constant exponent (`z**(1/3)`, `pow(z, 1.5)`) is a real power of a base `>= 0`.
    """
    program: list[tuple] = []
    rational = _rational_values(root)
    pending: list[tuple[ast.AST, bool]] = [(root, False)]
    while pending:
        node, operands_done = pending.pop()
        if isinstance(node, ast.Expression):
            pending.append((node.body, False))
            continue
        if isinstance(node, ast.Constant | ast.Name):
            program.append(_leaf(node, text, variable))
            continue
        if not operands_done:
            _check_inner(node, text)
            folded = rational.get(id(node)) if not isinstance(node, ast.Call) else None
            if folded is not None:
                program.append(_constant_instruction(folded, text))
                continue
            operands = _operands(node)
            if _is_power(node):
                exponent = rational.get(id(operands[1]))
                if exponent is not None and exponent.denominator == 1:
                    n = int(exponent)
                    if abs(n) > _MAX_INTEGER_POWER:
                        raise _reject(f"the power {n} (|n| <= {_MAX_INTEGER_POWER})", text)
                    pending.append((("ipow", n), True))
                    pending.append((operands[0], False))
                    continue
            pending.append((node, True))
            for operand in reversed(operands):
                pending.append((operand, False))
            continue
        if isinstance(node, tuple):
            program.append(node)
        elif isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.UAdd):
                continue
            if program[-1] == ("neg",):
                program.pop()
            elif program[-1][0] == "const":
                program[-1] = ("const", -program[-1][1])
            else:
                program.append(("neg",))
        elif isinstance(node, ast.BinOp):
            program.append((_BINARY[type(node.op)],))
        else:
            name = canonical_function(node.func.id)
            if name == "pow":
                program.append(("pow",))
            elif FUNCTIONS[name][2] == 2:
                program.append(("call2", name))
            else:
                program.append(("call", name))
    return tuple(program)


def _tree(text: str) -> ast.AST:
    if not isinstance(text, str):
        raise ValueError(f"A formula must be a string; got {type(text).__name__}.")
    if len(text) > _MAX_LENGTH:
        raise ValueError(f"Formula is {len(text)} characters long; the limit is {_MAX_LENGTH}.")
    # `^` is a power, as in Sollya, GLSL's pow-less notation and most numerics text (Python's
    # `^` is an exclusive or, with a lower precedence than `+`).
    source = text.strip().replace("^", "**")
    try:
        return ast.parse(source, mode="eval")
    except SyntaxError as error:
        raise ValueError(f"Formula {text!r} is not valid syntax: {error.msg}.") from None
    except (RecursionError, MemoryError):
        raise ValueError(
            f"Formula of {len(text)} characters is nested too deeply for Python's parser; "
            "simplify it."
        ) from None


def _parse(text: str, variable: str | None) -> tuple:
    return _compile(_tree(text), text, variable)


def _evaluate(program: tuple, x, ops):
    """Run a postfix program on a stack (no recursion, whatever the nesting depth)."""
    stack = []
    for instruction in program:
        kind = instruction[0]
        if kind == "const":
            stack.append(ops.constant(instruction[1], x))
        elif kind == "var":
            stack.append(ops.variable(x))
        elif kind == "neg":
            stack[-1] = -stack[-1]
        elif kind == "ipow":
            stack[-1] = ops.integer_power(stack[-1], instruction[1])
        elif kind == "call":
            stack[-1] = ops.call(instruction[1], stack[-1])
        elif kind == "call2":
            right = stack.pop()
            stack[-1] = ops.call2(instruction[1], stack[-1], right)
        else:
            right = stack.pop()
            left = stack.pop()
            if kind == "add":
                stack.append(left + right)
            elif kind == "sub":
                stack.append(left - right)
            elif kind == "mul":
                stack.append(left * right)
            elif kind == "div":
                stack.append(left / right)
            elif kind == "pow":
                stack.append(ops.power(left, right))
            else:
                raise AssertionError(kind)
    (value,) = stack
    return value


class _JaxOps:
    @staticmethod
    def constant(c, x):
        return jnp.asarray(c, dtype=jnp.result_type(x, float))

    @staticmethod
    def variable(x):
        return x

    @staticmethod
    def integer_power(u, n):
        return u**n

    @staticmethod
    def power(u, v):
        return u**v

    @staticmethod
    def call(name, u):
        return FUNCTIONS[name][0](u)

    @staticmethod
    def call2(name, u, v):
        return FUNCTIONS[name][0](u, v)


class _IntervalOps:
    @staticmethod
    def constant(c, x):
        return Interval.real(np.full_like(x.lo, c))

    @staticmethod
    def variable(x):
        return x

    @staticmethod
    def integer_power(u, n):
        return u.integer_power(n)

    @staticmethod
    def power(u, v):
        return u.power(v)

    @staticmethod
    def call(name, u):
        return getattr(u, name)()

    @staticmethod
    def call2(name, u, v):
        return getattr(u, name)(v)


class _TaylorOps:
    @staticmethod
    def constant(c, x):
        return Taylor1.constant(Interval.real(np.full_like(x.value.lo, c)))

    @staticmethod
    def variable(x):
        return x

    @staticmethod
    def integer_power(u, n):
        return u.integer_power(n)

    @staticmethod
    def power(u, v):
        return u.power(v)

    @staticmethod
    def call(name, u):
        return getattr(u, name)()

    @staticmethod
    def call2(name, u, v):
        return getattr(u, name)(v)


@functools.lru_cache(maxsize=256)
def _compiled(program: tuple, limits: tuple = ()) -> Callable:
    def value(z):
        return jnp.broadcast_to(_evaluate(program, z, _JaxOps), z.shape).astype(z.dtype)

    def run(z):
        if not limits:
            return value(z)
        # At a removable singularity z0 the limit; `f` itself is evaluated at a point away
        # from z0 there (the "double where"), so that neither its value nor its derivative
        # is NaN.
        at = [z == z0 for z0, _, _ in limits]
        safe = z
        for hit, (_, _, away) in zip(at, limits):
            safe = jnp.where(hit, jnp.asarray(away, z.dtype), safe)
        out = value(safe)
        for hit, (_, limit, _) in zip(at, limits):
            out = jnp.where(hit, jnp.asarray(limit, z.dtype), out)
        return out

    return jax.jit(run)


@dataclasses.dataclass(frozen=True)
class Expr:
    """A parsed, whitelisted formula in one variable (`variable`: its name, `z` when it has
    none); hashable, so `jit` caches on it.

    **Arguments:**

    - `text`: the formula, for example `"1/sqrt(2+z)"`.
    - `limits`: `(z0, value, away)` triples: removable singularities evaluated by their limit
      (set by `with_limit`; the fitting functions find them, `notes` says where).

    **Example:**

    ```python
    f = fitting.Expr("1/sqrt(2+z)")
    f(jnp.array([1.0, 2.0]))  # JAX evaluation
    ```
    """

    text: str
    limits: tuple[tuple[float, float, float], ...] = ()
    program: tuple = dataclasses.field(init=False, repr=False, compare=False, hash=False)
    variable: str = dataclasses.field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self):
        tree = _tree(self.text)
        variable = free_variable(tree, self.text) or "z"
        object.__setattr__(self, "variable", variable)
        object.__setattr__(self, "program", _compile(tree, self.text, variable))

    def __call__(self, z):
        """Evaluate in JAX at `z` (any shape, floating dtype); returns the shape of `z`.

        One compiled program per formula and shape (cached): evaluated eagerly, every
        operation of the formula would be compiled on its own."""
        z = jnp.asarray(z)
        if not jnp.issubdtype(z.dtype, jnp.floating):
            z = z.astype(jnp.result_type(float))
        return _compiled(self.program, self.limits)(z)

    def with_limit(self, z0: float, limit: float, away: float) -> "Expr":
        """This formula, with the value `limit` at the removable singularity `z0` (where the
        formula itself is 0/0); `away` is a point near `z0` where it is finite (`z0` is
        replaced by it inside, for a derivative that is not NaN). What
        `fitting.find_singularity`'s callers do for `sin(z)/z` at 0."""
        return dataclasses.replace(
            self, limits=(*self.limits, (float(z0), float(limit), float(away)))
        )

    @property
    def notes(self) -> tuple[str, ...]:
        """One sentence per removable singularity evaluated by its limit."""
        return tuple(
            f"f = {self.text} is 0/0 at {self.variable} = {z0!r} (a removable singularity); "
            f"evaluated there by its limit {limit:.17g}"
            for z0, limit, _ in self.limits
        )

    def enclose(self, x: Interval) -> Interval:
        """An outward-rounded enclosure of `f` over each interval of `x` (`[-inf, inf]` where
        `f` may be undefined or unbounded on it)."""
        with np.errstate(all="ignore"):
            return _evaluate(self.program, x, _IntervalOps)

    def taylor1(self, x: Taylor1) -> Taylor1:
        """Enclosures of the value and the derivative over the intervals of `x`."""
        return _evaluate(self.program, x, _TaylorOps)

    @property
    def uses_libm(self) -> tuple[str, ...]:
        """Functions used whose floating-point implementation is not correctly rounded."""
        names = {op[1] for op in self.program if op[0] in ("call", "call2") and FUNCTIONS[op[1]][1]}
        if any(op[0] in ("ipow", "pow") for op in self.program):
            names.add("pow")
        return tuple(sorted(names))


def parse_constant(text: str) -> float:
    """Value of a constant formula such as `"sqrt(2)"` or `"2*cos(pi/4)"`, as a float64.

    Same whitelist as `Expr`, without the variable; evaluated by the same evaluator.
    """
    if isinstance(text, int | float) and not isinstance(text, bool):
        return float(text)
    program = _parse(text, None)
    value = float(_evaluate(program, np.float64(0.0), _NumpyOps))
    if not math.isfinite(value):
        raise ValueError(f"Constant formula {text!r} is not finite ({value}).")
    return value


class _NumpyOps:
    @staticmethod
    def constant(c, x):
        return np.float64(c)

    @staticmethod
    def variable(x):
        raise AssertionError("constant formulas have no variable")

    @staticmethod
    def integer_power(u, n):
        with np.errstate(all="ignore"):
            return np.float64(u) ** n

    @staticmethod
    def power(u, v):
        with np.errstate(all="ignore"):
            return np.float64(u) ** v

    @staticmethod
    def call(name, u):
        if name in ("erf", "erfc"):
            return getattr(math, name)(float(u))
        with np.errstate(all="ignore"):
            return getattr(np, _NUMPY_NAMES.get(name, name))(np.float64(u))

    @staticmethod
    def call2(name, u, v):
        return np.float64(min(u, v) if name == "min" else max(u, v))


_NUMPY_NAMES = {
    "asin": "arcsin",
    "acos": "arccos",
    "atan": "arctan",
    "asinh": "arcsinh",
    "acosh": "arccosh",
    "atanh": "arctanh",
}
