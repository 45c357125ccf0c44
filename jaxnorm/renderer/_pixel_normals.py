"""The normal stage: each visible pixel's unit normal by one of the paper's span methods.

A scanline Phong renderer fills a span between two end normals `na`, `nb`, found on the
triangle's edges at the row centre and normalized exactly; the pixel at span parameter `t`
gets `method(na, nb, t)`. Here visibility is already resolved (`rasterize`), so a method is
evaluated once per pixel of the G-buffer, from the pixel's span ends (`GBuffer.normal_left`,
`normal_right`, recomputed per pixel by the rasterizer) and its `t`:

- pointwise methods (eqs. 6, 7, 10-12, lerp + normalize) evaluate `method(na, nb, t)` at the
  pixel: the value a scanline loop would compute there, without visiting hidden pixels;
- recurrent methods (eq. 13, `SphericalRecurrence`) are incremental: the normal at pixel `k`
  of a span comes from `k` recurrence steps started at the span's first covered pixel, with
  the rounding drift that accumulates along the way. To stay faithful the stage runs the
  recurrence (`method.along_span`, `GBuffer.span_length` steps) from each visible pixel's
  span start with its span's step (`t_first`, `t_step`), exactly as a scanline renderer
  steps that span, and takes step `local`. Its cost is pixels x `span_length`.

The method is a per-span choice: a tuple of methods with a per-triangle index, or one method
with a `fallback` used on the spans whose end normals leave the method's fitted domain.
"""

from collections.abc import Sequence

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._methods.api import check_interpolator
from .._methods.base import AbstractInterpolator
from .._methods.linear import Linear
from .._numerics import normalize_exact
from .._xla_cpu import gather
from ._rasterize import GBuffer, is_traced

MethodLike = AbstractInterpolator


def resolve_methods(method, triangle_method, fallback, num_faces):
    """`(candidates, triangle_method)`: the methods as objects, and the per-face index (int32)
    or `None`; with a `fallback`, candidate 1 is the fallback."""
    if isinstance(method, AbstractInterpolator):
        candidates = (method,)
    elif isinstance(method, Sequence) and not isinstance(method, str) and len(method) > 0:
        candidates = tuple(check_interpolator(m) for m in method)
    else:
        raise ValueError(
            "`method` must be an interpolator object (e.g. jaxnorm.Slerp()) or a non-empty "
            f"tuple of them (with `triangle_method` choosing one per triangle); got {method!r}."
        )
    if len(candidates) > 1 and triangle_method is None:
        raise ValueError(
            "Several methods were given; pass `triangle_method`, an (F,) integer array of "
            "indices into `method`, to say which triangle uses which."
        )
    if triangle_method is not None:
        if len(candidates) == 1 and fallback is None:
            raise ValueError("`triangle_method` needs a tuple of methods in `method`.")
        triangle_method = jnp.asarray(triangle_method)
        if triangle_method.shape != (num_faces,) or not jnp.issubdtype(
            triangle_method.dtype, jnp.integer
        ):
            raise ValueError(
                f"`triangle_method` must be an integer array of shape ({num_faces},); got "
                f"{triangle_method.shape} {triangle_method.dtype}."
            )
        if not is_traced(triangle_method):
            values = np.asarray(triangle_method)
            if values.size and (values.min() < 0 or values.max() >= len(candidates)):
                raise ValueError(
                    f"`triangle_method` values must lie in [0, {len(candidates)}); got "
                    f"[{values.min()}, {values.max()}]."
                )
        triangle_method = triangle_method.astype(jnp.int32)
    if fallback is not None:
        if len(candidates) != 1:
            raise ValueError("`fallback` works with a single `method`, not a tuple of methods.")
        candidates = candidates + (check_interpolator(fallback),)
    return candidates, triangle_method


def pixel_normals(
    gbuffer: GBuffer,
    method: MethodLike | Sequence[MethodLike] = Linear(),
    *,
    triangle_method: Int[Array, " F"] | None = None,
    fallback: MethodLike | None = None,
) -> Float[Array, "3 H W"]:
    """Unit normals of the visible pixels by one of the paper's span methods.

    **Arguments:**

    - `gbuffer`: from `rasterize`.
    - `method`: an interpolator object (default `jaxnorm.Linear()`; for example
      `jaxnorm.Dichotomy(jaxnorm.EQ9)`, or one with trainable coefficients), or a tuple of
      them with `triangle_method` choosing one per triangle.
    - `triangle_method`: `(F,)` integer index into the `method` tuple for each face.
    - `fallback`: a method used on the spans whose end normals lie outside the domain of a
      single `method` (`method.out_of_domain`), e.g. `jaxnorm.Linear()` for a polynomial
      method.

    **Returns:**

    `(3, H, W)` normals (channels first), 0 where no triangle covers the pixel. Approximate
    methods return approximately unit vectors, as the paper's formulas do.

    **Example:**

    ```python
    normals = jaxnorm.pixel_normals(gbuffer, jaxnorm.Dichotomy())
    ```
    """
    if not isinstance(gbuffer, GBuffer):
        raise ValueError(f"`gbuffer` must be a jaxnorm.GBuffer; got {type(gbuffer).__name__}.")
    num_faces = None if triangle_method is None else np.shape(triangle_method)[0]
    methods, triangle_method = resolve_methods(method, triangle_method, fallback, num_faces)
    return span_method_normals(gbuffer, methods, triangle_method)


def span_method_normals(
    gbuffer: GBuffer,
    methods: tuple[AbstractInterpolator, ...],
    triangle_method: Int[Array, " F"] | None,
) -> Float[Array, "3 H W"]:
    """`pixel_normals` for resolved methods (see `resolve_methods`), traceable."""
    height, width = gbuffer.triangle.shape
    dtype = gbuffer.t.dtype
    na = normalize_exact(gbuffer.normal_left.reshape(3, -1).astype(dtype))  # (3, H W)
    nb = normalize_exact(gbuffer.normal_right.reshape(3, -1).astype(dtype))
    face = jnp.maximum(gbuffer.triangle.reshape(-1), 0)
    if len(methods) == 1:
        choice = None
    elif triangle_method is not None:
        choice = triangle_method[face]
    else:  # single method plus a fallback outside its domain
        choice = methods[0].out_of_domain(na, nb).astype(jnp.int32)

    covered = gbuffer.triangle.reshape(-1) >= 0
    t = gbuffer.t.reshape(-1)
    normal = None
    for index, method in enumerate(methods):
        if method.recurrent:
            candidate = _recurrent(method, gbuffer, na, nb)
        else:
            candidate = method(na, nb, t)
        if normal is None:
            normal = candidate
        else:
            normal = jnp.where((choice == index)[None], candidate, normal)
    normal = jnp.where(covered[None], normal.astype(dtype), 0)
    return normal.reshape(3, height, width)


def _recurrent(method, gbuffer: GBuffer, na, nb) -> Float[Array, "3 N"]:
    """A recurrent method's faithful scanline loop, run from each pixel's span start with its
    span's step, read at the pixel's own step `local` (the value the scanline loop over the
    pixel's span computes there)."""
    length = gbuffer.span_length
    t0 = gbuffer.t_first.reshape(-1)
    dt = gbuffer.t_step.reshape(-1)
    along = method.along_span(na, nb, t0, dt, length)  # (3, L, N)
    local = jnp.clip(gbuffer.local.reshape(-1), 0, length - 1)
    flat = along.reshape(3, -1)
    return gather(flat, local * na.shape[1] + jnp.arange(na.shape[1]))
