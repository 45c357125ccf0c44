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
import math

import jax.numpy as jnp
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
}
CONSTANTS = {"pi": math.pi, "e": math.e}
_MAX_LENGTH = 1000
_MAX_INTEGER_POWER = 64

_BINARY = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow"}


def _reject(what: str, text: str) -> ValueError:
    return ValueError(
        f"Formula {text!r}: {what} is not allowed. Use numbers, the variable z, pi, e, "
        f"+ - * / ** and the functions {', '.join(sorted(FUNCTIONS))}."
    )


def _compile(node: ast.AST, text: str, variable: str | None) -> tuple:
    if isinstance(node, ast.Expression):
        return _compile(node.body, text, variable)
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _reject(f"the constant {value!r}", text)
        if not math.isfinite(float(value)):
            raise _reject(f"the non-finite constant {value!r}", text)
        return ("const", float(value))
    if isinstance(node, ast.Name):
        if variable is not None and node.id == variable:
            return ("var",)
        if node.id in CONSTANTS:
            return ("const", CONSTANTS[node.id])
        if variable is None:
            raise _reject(f"the name {node.id!r} (this formula must be a constant)", text)
        raise _reject(f"the name {node.id!r}", text)
    if isinstance(node, ast.UnaryOp):
        if isinstance(node.op, ast.USub):
            return ("neg", _compile(node.operand, text, variable))
        if isinstance(node.op, ast.UAdd):
            return _compile(node.operand, text, variable)
        raise _reject(f"the operator {type(node.op).__name__}", text)
    if isinstance(node, ast.BinOp):
        if isinstance(node.op, ast.BitXor):
            raise _reject("'^' (write powers as '**')", text)
        op = _BINARY.get(type(node.op))
        if op is None:
            raise _reject(f"the operator {type(node.op).__name__}", text)
        left = _compile(node.left, text, variable)
        right = _compile(node.right, text, variable)
        if op == "pow" and right[0] == "const" and float(right[1]).is_integer():
            n = int(right[1])
            if abs(n) > _MAX_INTEGER_POWER:
                raise _reject(f"the power {n} (|n| <= {_MAX_INTEGER_POWER})", text)
            return ("ipow", left, n)
        return (op, left, right)
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            name = node.func.id if isinstance(node.func, ast.Name) else type(node.func).__name__
            raise _reject(f"the function {name!r}", text)
        if node.keywords or len(node.args) != 1:
            raise _reject(f"calling {node.func.id} with other than one positional argument", text)
        return ("call", node.func.id, _compile(node.args[0], text, variable))
    raise _reject(f"the syntax {type(node).__name__}", text)


def _parse(text: str, variable: str | None) -> tuple:
    if not isinstance(text, str):
        raise ValueError(f"A formula must be a string; got {type(text).__name__}.")
    if len(text) > _MAX_LENGTH:
        raise ValueError(f"Formula is {len(text)} characters long; the limit is {_MAX_LENGTH}.")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as error:
        raise ValueError(f"Formula {text!r} is not valid syntax: {error.msg}.") from None
    return _compile(tree, text, variable)


def _evaluate(node: tuple, x, ops):
    kind = node[0]
    if kind == "const":
        return ops.constant(node[1], x)
    if kind == "var":
        return ops.variable(x)
    if kind == "neg":
        return -_evaluate(node[1], x, ops)
    if kind == "ipow":
        return ops.integer_power(_evaluate(node[1], x, ops), node[2])
    if kind == "call":
        return ops.call(node[1], _evaluate(node[2], x, ops))
    left = _evaluate(node[1], x, ops)
    right = _evaluate(node[2], x, ops)
    if kind == "add":
        return left + right
    if kind == "sub":
        return left - right
    if kind == "mul":
        return left * right
    if kind == "div":
        return left / right
    if kind == "pow":
        return ops.power(left, right)
    raise AssertionError(kind)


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


def _walk(node: tuple):
    yield node
    for child in node[1:]:
        if isinstance(child, tuple):
            yield from _walk(child)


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
    tree: tuple = dataclasses.field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self):
        object.__setattr__(self, "tree", _parse(self.text, "z"))

    def __call__(self, z):
        """Evaluate in JAX at `z` (any shape, floating dtype); returns the shape of `z`."""
        z = jnp.asarray(z)
        if not jnp.issubdtype(z.dtype, jnp.floating):
            z = z.astype(jnp.result_type(float))
        return jnp.broadcast_to(_evaluate(self.tree, z, _JaxOps), z.shape).astype(z.dtype)

    def taylor1(self, x: Taylor1) -> Taylor1:
        """Enclosures of the value and the derivative over the intervals of `x`."""
        return _evaluate(self.tree, x, _TaylorOps)

    @property
    def uses_libm(self) -> tuple[str, ...]:
        """Functions used whose floating-point implementation is not correctly rounded."""
        names = {
            node[1] for node in _walk(self.tree) if node[0] == "call" and FUNCTIONS[node[1]][1]
        }
        if any(node[0] in ("ipow", "pow") for node in _walk(self.tree)):
            names.add("pow")
        return tuple(sorted(names))


def parse_constant(text: str) -> float:
    """Value of a constant formula such as `"sqrt(2)"` or `"2*cos(pi/4)"`, as a float64.

    Same whitelist as `Expr`, without the variable; evaluated by the same evaluator.
    """
    if isinstance(text, int | float) and not isinstance(text, bool):
        return float(text)
    tree = _parse(text, None)
    value = float(_evaluate(tree, np.float64(0.0), _NumpyOps))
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
        numpy_name = {"atan": "arctan"}.get(name, name)
        with np.errstate(all="ignore"):
            return getattr(np, numpy_name)(np.float64(u))
