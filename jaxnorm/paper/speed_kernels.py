"""The timed kernels of the speed claims (C7-C10), as `experiments/speed_claims.py` times them
for the comparisons of `jaxnorm.paper.SPEED_COMPARISONS`.

Two readings of "the time to compute the normals":

- **compute-bound** (`shaded_span_sum`): every normal of a span is consumed at once by the
  diffuse term `max(N.L, 0)`, summed per span, so only one float per span is written; XLA fuses
  the method into the reduction and the normals never reach memory. The per-span set-up (the
  angle, the bisector, G, P, Q, ...) is inside the kernel. The components are separate
  `(S, m)` arrays (S spans of m pixels; the pixel axis is the minor, contiguous one). This is
  what a renderer does with a normal, and what the paper's counts of operations are about.
- **memory-bound** (`stored_span_normals`): the same method, the same spans, but every normal is
  written out, `(3, S, m)`. At a few hundred million normals per second this measures the
  output writes as much as the arithmetic.

Eq. 13's recurrence is a loop from pixel to pixel; `jaxnorm.SphericalRecurrence.along_span`
runs it as a `lax.scan` that stores every normal. Its compute-bound form
(`recurrence_shaded_span_sum`) is the scanline loop with the diffuse sum carried in the loop:
`N(0)`, `N(1)` from the public eq. 12 (`jaxnorm.Spherical`), `2 cos(phi) = 2 N(0).N(1)` (the two
are `phi` apart on the great circle), then `N(k+1) = 2 cos(phi) N(k) - N(k-1)` per pixel.

All kernels take the light direction as an argument (no constant folding) and run in the dtype
of their inputs (float32 in the experiments). The spans they run on are the experiments'
(`experiments/_speed_inputs.py`).
"""

import jax
import jax.numpy as jnp

# Pixels per step of the compute-bound scanline loops (XLA fuses them into one pass).
UNROLL = 8
# Spans per block of the blocked loops (`in_blocks`): 1024 spans of loop state fit in L1/L2.
BLOCK = 1024


def span_parameters(t0, dt, m: int):
    """`t = t0 + k dt` for `k = 0 .. m - 1`: shape `(S, m)` from `t0, dt` of shape `(S,)`."""
    k = jnp.arange(m, dtype=t0.dtype)
    return t0[:, None] + k[None, :] * dt[:, None]


def _diffuse(n, light):
    return jnp.maximum(n[0] * light[0] + n[1] * light[1] + n[2] * light[2], 0)


def shaded_span_sum(method, m: int):
    """Compute-bound kernel `(na, nb, t0, dt, light) -> (S,)`: per span, the sum over its m
    pixels of `max(N.L, 0)` with N from `method` (a pointwise `jaxnorm` interpolator), the
    components as `(S, m)` arrays reduced over the pixel axis."""

    def kernel(na, nb, t0, dt, light):
        n = method(na[:, :, None], nb[:, :, None], span_parameters(t0, dt, m))
        return jnp.sum(_diffuse(n, light), axis=1)

    return kernel


def looped_shaded_span_sum(method, m: int, unroll: int = UNROLL):
    """The same sum as `shaded_span_sum` as a scanline loop runs it: pixel k = 0 .. m - 1 in a
    `lax.scan` (unrolled `unroll` pixels per step), every span at once, the per-span sums
    carried. XLA's CPU reductions over a short pixel axis are slow (m = 10 is not a multiple
    of the vector width); this form has no reduction at all."""

    def kernel(na, nb, t0, dt, light):
        def pixel(total, k):
            return total + _diffuse(method(na, nb, t0 + k * dt), light), None

        pixels = jnp.arange(m, dtype=t0.dtype)
        total, _ = jax.lax.scan(pixel, jnp.zeros_like(t0), pixels, unroll=min(unroll, m))
        return total

    return kernel


def unrolled_shaded_span_sum(method, m: int):
    """The same sum with the pixel loop unrolled in Python: one fused pass over the spans with
    all m pixels in its body, nothing carried through memory. The truest compute-bound form
    where XLA fuses it (measured to m = 64 here; compile time grows with m: 50 s for `linear` at
    m = 256), and the loop form (`looped_shaded_span_sum`) is slow at m >= 32."""

    def kernel(na, nb, t0, dt, light):
        total = jnp.zeros_like(t0)
        for k in range(m):
            total = total + _diffuse(method(na, nb, t0 + k * dt), light)
        return total

    return kernel


def stored_span_normals(method, m: int):
    """Memory-bound kernel `(na, nb, t0, dt, light) -> (3, S, m)`: the same normals as
    `shaded_span_sum`, all written out."""

    def kernel(na, nb, t0, dt, light):
        del light
        return method(na[:, :, None], nb[:, :, None], span_parameters(t0, dt, m))

    return kernel


def lerp_alone(na, nb, t):
    """`na + t (nb - na)` without normalization: not unit, so not a method, but the ceiling
    of every method that removes the normalization (consume it like a method)."""
    return na + t[None] * (nb - na)


def recurrence_shaded_span_sum(spherical, m: int, unroll: int = 1):
    """Compute-bound eq. 13: the scanline loop with the diffuse sum carried, set up from eq. 12
    (`spherical`, a `jaxnorm.Spherical`), every span at once, one pixel per step: unrolled,
    XLA fuses the chain `N(k+1) = 2 cos(phi) N(k) - N(k-1)` without keeping the intermediate
    normals and recomputes them (the work grows like the Fibonacci numbers; measured 2.4x
    slower at 8 pixels per step)."""

    def kernel(na, nb, t0, dt, light):
        first = spherical(na, nb, t0)
        second = spherical(na, nb, t0 + dt)
        two_cos = 2 * (first[0] * second[0] + first[1] * second[1] + first[2] * second[2])

        def step(carry, _):
            previous, current, total = carry
            total = total + _diffuse(previous, light)
            return (current, two_cos[None] * current - previous, total), None

        init = (first, second, jnp.zeros_like(t0))
        (_, _, total), _ = jax.lax.scan(step, init, None, length=m, unroll=min(unroll, m))
        return total

    return kernel


def in_blocks(kernel, block: int):
    """`kernel` run on blocks of `block` spans one after another (`lax.map`), so the loop
    state of a block (end normals, sums, the recurrence's two normals) stays in the L1/L2
    cache instead of streaming through memory at every pixel step. S must be a multiple of
    `block`."""

    def blocked(na, nb, t0, dt, light):
        s = t0.shape[0]
        if s % block:
            raise ValueError(f"{s} spans do not split into blocks of {block}.")

        def split(x):  # (..., S) -> (S / block, ..., block)
            return jnp.moveaxis(x.reshape(x.shape[:-1] + (s // block, block)), -2, 0)

        sums = jax.lax.map(lambda xs: kernel(*xs, light), tuple(map(split, (na, nb, t0, dt))))
        return sums.reshape(s)

    return blocked


def recurrence_stored_span_normals(recurrence, m: int):
    """Memory-bound eq. 13: the library's own loop (`along_span`, a `lax.scan` storing every
    normal), `(3, m, S)`."""

    def kernel(na, nb, t0, dt, light):
        del light
        return recurrence.along_span(na, nb, t0, dt, m)

    return kernel


def point_shaded_sum(normal):
    """Compute-bound single normals (claims C7-C8): one normal per span, `normal(na, nb)` (e.g.
    the midpoint, or the dichotomy's n-th halving normal), its diffuse terms summed over all
    spans (the kernel reads 6 floats per normal and writes one float)."""

    def kernel(na, nb, light):
        return jnp.sum(_diffuse(normal(na, nb), light))

    return kernel


def point_stored(normal):
    """Memory-bound single normals: the normals `(3, S)` written out."""

    def kernel(na, nb, light):
        del light
        return normal(na, nb)

    return kernel
