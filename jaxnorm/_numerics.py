"""Shared safe numerics: component-first vector algebra and guarded division, used by every
method, the normals and the renderer (one home for each piece of shared maths).

Every array of 3-vectors inside jaxnorm is stored **component-first**: shape `(3, *batch)`,
so that `v[0]`, `v[1]`, `v[2]` are contiguous planes and every method is plain elementwise
arithmetic on them. The public entry points (`jaxnorm.interpolate`, `jaxnorm.normalize`) accept
the usual `(..., 3)` layout and move the axis once at the boundary, inside the same jit.
`experiments/speed.py` measures the layouts side by side on XLA CPU: that boundary form is the
fastest of the three tried (0.4-0.8x the time of a kernel that also returns its stacked
`(3, N)` output, whose fusion XLA recomputes per component, and faster than `vmap` over rows).
Components are read with `unstack` and scaled with `scaled` (`jaxnorm._xla_cpu`: what each
works around in a backward pass on XLA's CPU backend).
"""

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._xla_cpu import scaled, unstack


def dot(a: Float[Array, "3 ..."], b: Float[Array, "3 ..."]) -> Float[Array, "..."]:
    """Dot product of component-first vectors: `a[0] b[0] + a[1] b[1] + a[2] b[2]`."""
    (a0, a1, a2), (b0, b1, b2) = unstack(a), unstack(b)
    return a0 * b0 + a1 * b1 + a2 * b2


def cross(a: Float[Array, "3 ..."], b: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
    """Cross product `a x b` of component-first vectors (the paper's eq. 1 and eq. 3)."""
    (a0, a1, a2), (b0, b1, b2) = unstack(a), unstack(b)
    return jnp.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def safe_divide(a: Array, b: Array) -> Array:
    """`a / b` where `b != 0`, else 0, with finite gradients (double where)."""
    ok = b != 0
    return jnp.where(ok, a / jnp.where(ok, b, 1), 0)


def tiny(dtype) -> float:
    """Smallest squared length treated as non-zero: the dtype's smallest normal number."""
    return float(jnp.finfo(dtype).tiny)


def _exponent_layout(dtype) -> tuple[jnp.dtype, int, int]:
    """`(integer dtype of the same width, mantissa bits, exponent bias)` of a float dtype."""
    info = jnp.finfo(dtype)
    return jnp.dtype(f"int{info.bits}"), int(info.nmant), int(info.maxexp) - 1


def power_of_two_scale(m: Float[Array, "..."]) -> tuple[Float[Array, "..."], Float[Array, "..."]]:
    """`(scale, inverse)`: powers of two with `m * scale` in `[1, 4)` for every finite `m > 0`.

    Multiplying by `scale` is exact (only the exponent changes), so `v * scale` keeps every
    bit of `v` while its squares can neither overflow nor underflow; `inverse = 1 / scale`
    exactly. Both are normal numbers of `m`'s dtype (the scale is clamped to the dtype's
    exponent range, hence `[1, 4)` rather than `[1, 2)` at the top binade). Read from the
    exponent bits (a few integer operations, no division); no gradient flows through them.
    `m = 0` gives `scale = inverse = 1`: a larger scale would carry a derivative of the zero
    vector into overflow (a tangent above 2 times `2^emax` is inf, and `inf * 0` a NaN in
    forward mode). `m = inf` or NaN gives a finite scale too, so non-finite input stays
    non-finite after scaling.
    """
    m = jax.lax.stop_gradient(m)
    integer, mantissa, bias = _exponent_layout(m.dtype)
    exponent = jax.lax.bitcast_convert_type(m, integer) >> mantissa  # biased, m >= 0
    # 2 bias - exponent is the biased exponent of 1 / 2^(exponent - bias); keep both normal.
    scaled = jnp.clip(2 * bias - exponent, 1, 2 * bias).astype(integer)
    scale = jax.lax.bitcast_convert_type(scaled << mantissa, m.dtype)
    inverse = jax.lax.bitcast_convert_type((2 * bias - scaled) << mantissa, m.dtype)
    zero = m == 0
    return jnp.where(zero, 1, scale).astype(m.dtype), jnp.where(zero, 1, inverse).astype(m.dtype)


def max_abs(v: Float[Array, "3 ..."]) -> Float[Array, "..."]:
    """Largest absolute component `max(|x|, |y|, |z|)` of component-first vectors."""
    x, y, z = unstack(v)
    return jnp.maximum(jnp.maximum(jnp.abs(x), jnp.abs(y)), jnp.abs(z))


def norm(v: Float[Array, "3 ..."]) -> Float[Array, "..."]:
    """Euclidean length `sqrt(x^2 + y^2 + z^2)` (eq. 2), computed like a robust `hypot`.

    The components are first scaled by the power of two that brings the largest to `[1, 4)`
    (exact), so no square overflows or underflows: every finite vector whose length is
    representable gets it to within a few ulps (`[1e30, 0, 0]` has length `1e30` and
    `[1e-19, 2e-19, 0]` length `2.236e-19` in float32). The derivative is `v / |v|`, and 0 at
    the zero vector (a "double where"). Subnormal components count as zero where the
    backend flushes them (XLA on CPU does). NaN or inf input gives NaN or inf.
    """
    scale, inverse = power_of_two_scale(max_abs(v))
    u = v * scale[None]
    squared = dot(u, u)  # 0 or at least 1: never subnormal
    nonzero = squared != 0
    return jnp.where(nonzero, jnp.sqrt(jnp.where(nonzero, squared, 1)), 0) * inverse


def normalize_exact(v: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
    """Exact unit vector `v / |v|` (eq. 2), scaled before squaring like a robust `hypot`.

    **Arguments:**

    - `v`: component-first vectors, shape `(3, *batch)`.

    **Returns:**

    Unit vectors of the same shape and dtype. Every finite non-zero vector becomes unit to
    within a few ulps in float32 and float64, however large or small (`[1e30, 0, 0]` and
    `[1e-19, 2e-19, 0]` in float32 included), with finite gradients: the vector is first
    multiplied by the power of two that brings its largest component to `[1, 4)`, which is
    exact and leaves the direction unchanged. The zero vector maps to the zero vector with a
    zero gradient, never NaN; subnormal components count as zero where the backend flushes
    them (XLA on CPU does). NaN or inf input gives NaN output.
    """
    scale, _ = power_of_two_scale(max_abs(v))
    u = v * scale[None]
    squared = dot(u, u)  # 0 or at least 1: never subnormal
    nonzero = squared != 0
    inverse = jnp.where(nonzero, 1 / jnp.sqrt(jnp.where(nonzero, squared, 1)), 0)
    return scaled(inverse, u)


def normalize_unscaled(v: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
    """`v / |v|` as eq. 2 writes it, without the scaling of `normalize_exact`: one reciprocal
    square root of `v.v` and three multiplications (the paper's operation count).

    Correct only while `v.v` lies in the dtype's normal range: in float32 a vector longer
    than about 1.8e19 comes back zero and one shorter than about 1e-19 too long or zero. The
    zero vector (squared length below the smallest normal number) maps to zero with a zero
    gradient."""
    squared = dot(v, v)
    positive = squared > tiny(squared.dtype)
    inverse = jnp.where(positive, 1 / jnp.sqrt(jnp.where(positive, squared, 1)), 0)
    return scaled(inverse, v)
