"""Safe formulas in one variable `z`: parsed with `ast`, checked against a whitelist, never
passed to `eval`.

A formula such as `1/sqrt(2+z)` becomes an `Expr`, which evaluates

- in JAX (`expr(z)`: traceable, differentiable, jit-able), and
- in outward-rounded interval arithmetic with a derivative (`expr.taylor1(x)`), which is what
  `fitting.certified_error_bound` needs for a bound that is rigorous over the reals.

Grammar: numbers, the variable `z`, the constants `pi` and `e`, `+ - * / **` (unary `+ -`),
parentheses, and calls of the functions in `FUNCTIONS`. Anything else (attribute access, names,
keywords, strings, comprehensions, lambdas, `^`, ...) is rejected with a message naming it.
"""

import ast
import dataclasses
import difflib
import functools
import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import jax.scipy.special
import numpy as np

from ._interval import Interval, Taylor1

# name -> (JAX implementation, uses a libm function that is not correctly rounded)
FUNCTIONS = {
    "sqrt": (jnp.sqrt, False),
    "exp": (jnp.exp, True),
    "log": (jnp.log, True),
    "sin": (jnp.sin, True),
    "cos": (jnp.cos, True),
    "tan": (jnp.tan, True),
    "atan": (jnp.arctan, True),
    "arctan": (jnp.arctan, True),
    "abs": (jnp.abs, False),
    "erf": (jax.scipy.special.erf, True),
}
CONSTANTS = {"pi": math.pi, "e": math.e}
_MAX_LENGTH = 1000
_MAX_INTEGER_POWER = 64

_BINARY = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow"}


def _reject(what: str, text: str, name: str | None = None) -> ValueError:
    hint = ""
    if name is not None:
        close = difflib.get_close_matches(name, [*FUNCTIONS, *CONSTANTS, "z"], n=1, cutoff=0.6)
        hint = f" Did you mean {close[0]!r}?" if close else ""
    return ValueError(
        f"Formula {text!r}: {what} is not allowed.{hint} Use numbers, the variable z, pi, e, "
        f"+ - * / ** and the functions {', '.join(sorted(FUNCTIONS))}."
    )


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
        raise _reject(f"the name {node.id!r} (this formula must be a constant)", text, node.id)
    raise _reject(f"the name {node.id!r}", text, node.id)


def _check_inner(node: ast.AST, text: str) -> None:
    """Reject an operator or call node that is not in the grammar."""
    if isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, ast.USub | ast.UAdd):
            raise _reject(f"the operator {type(node.op).__name__}", text)
    elif isinstance(node, ast.BinOp):
        if isinstance(node.op, ast.BitXor):
            raise _reject("'^' (write powers as '**')", text)
        if type(node.op) not in _BINARY:
            raise _reject(f"the operator {type(node.op).__name__}", text)
    elif isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            if isinstance(node.func, ast.Name):
                raise _reject(f"the function {node.func.id!r}", text, node.func.id)
            raise _reject(f"the function {type(node.func).__name__!r}", text)
        if node.keywords or len(node.args) != 1:
            raise _reject(f"calling {node.func.id} with other than one positional argument", text)
    else:
        raise _reject(f"the syntax {type(node).__name__}", text)


def _compile(root: ast.AST, text: str, variable: str | None) -> tuple:
    """The formula as a postfix program (a tuple of instructions for a stack machine).

    Iterative, so that nesting depth is limited by the formula's length only (a recursive
    compiler or evaluator hits Python's recursion limit on, e.g., 999 unary minus signs).
    Chains of unary signs fold (`--z` is `z`), a negated number folds into the number, and an
    integer constant exponent becomes `ipow` (exact for negative bases, tight intervals).
    """
    program: list[tuple] = []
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
            pending.append((node, True))
            if isinstance(node, ast.UnaryOp):
                pending.append((node.operand, False))
            elif isinstance(node, ast.BinOp):
                pending.append((node.right, False))
                pending.append((node.left, False))
            else:
                pending.append((node.args[0], False))
            continue
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.UAdd):
                continue
            if program[-1] == ("neg",):
                program.pop()
            elif program[-1][0] == "const":
                program[-1] = ("const", -program[-1][1])
            else:
                program.append(("neg",))
        elif isinstance(node, ast.BinOp):
            op = _BINARY[type(node.op)]
            last = program[-1]
            if op == "pow" and last[0] == "const" and float(last[1]).is_integer():
                n = int(last[1])
                if abs(n) > _MAX_INTEGER_POWER:
                    raise _reject(f"the power {n} (|n| <= {_MAX_INTEGER_POWER})", text)
                program[-1] = ("ipow", n)
            else:
                program.append((op,))
        else:
            program.append(("call", node.func.id))
    return tuple(program)


def _parse(text: str, variable: str | None) -> tuple:
    if not isinstance(text, str):
        raise ValueError(f"A formula must be a string; got {type(text).__name__}.")
    if len(text) > _MAX_LENGTH:
        raise ValueError(f"Formula is {len(text)} characters long; the limit is {_MAX_LENGTH}.")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as error:
        raise ValueError(f"Formula {text!r} is not valid syntax: {error.msg}.") from None
    except (RecursionError, MemoryError):
        raise ValueError(
            f"Formula of {len(text)} characters is nested too deeply for Python's parser; "
            "simplify it."
        ) from None
    return _compile(tree, text, variable)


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
        return getattr(u, {"atan": "arctan"}.get(name, name))()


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
        return getattr(u, {"atan": "arctan"}.get(name, name))()


@functools.lru_cache(maxsize=256)
def _compiled(program: tuple) -> Callable:
    def run(z):
        return jnp.broadcast_to(_evaluate(program, z, _JaxOps), z.shape).astype(z.dtype)

    return jax.jit(run)


@dataclasses.dataclass(frozen=True)
class Expr:
    """A parsed, whitelisted formula in `z`; hashable, so `jit` caches on it.

    **Arguments:**

    - `text`: the formula, for example `"1/sqrt(2+z)"`.

    **Example:**

    ```python
    f = fitting.Expr("1/sqrt(2+z)")
    f(jnp.array([1.0, 2.0]))  # JAX evaluation
    ```
    """

    text: str
    program: tuple = dataclasses.field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self):
        object.__setattr__(self, "program", _parse(self.text, "z"))

    def __call__(self, z):
        """Evaluate in JAX at `z` (any shape, floating dtype); returns the shape of `z`.

        One compiled program per formula and shape (cached): evaluated eagerly, every
        operation of the formula would be compiled on its own."""
        z = jnp.asarray(z)
        if not jnp.issubdtype(z.dtype, jnp.floating):
            z = z.astype(jnp.result_type(float))
        return _compiled(self.program)(z)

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
        names = {op[1] for op in self.program if op[0] == "call" and FUNCTIONS[op[1]][1]}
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
        if name == "erf":
            return math.erf(float(u))
        numpy_name = {"atan": "arctan"}.get(name, name)
        with np.errstate(all="ignore"):
            return getattr(np, numpy_name)(np.float64(u))
