"""Textures: texel arrays sampled with OpenGL's filters (nearest, bilinear, trilinear
mip-mapped) and boundaries (repeat, clamp to edge), differentiably: nvdiffrast's `texture`.

The sampling follows the OpenGL 4.6 core specification, sec. 8.14 ("Texture
minification") and 8.15 ("Texture magnification"): a texture coordinate `u` addresses the
texel grid at `u w - 1/2` (texel centres at `(i + 1/2) / w`); `GL_LINEAR` blends the four
nearest texel centres; `GL_LINEAR_MIPMAP_LINEAR` picks the level of detail
`lambda = log2(rho)`, `rho` the larger of the lengths of the two screen-space derivative
vectors of `(u w, v h)` (eq. 8.7-8.9, the exact form, not the max-of-components
approximation the specification also allows), blends the bilinear samples of levels
`floor(lambda)` and `floor(lambda) + 1` by the fraction of `lambda`, and magnifies
(`lambda <= 0`) with `GL_LINEAR` on level 0.
"""

import abc
import math
from functools import partial

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float, Int

from .._validation import as_host, check_finite, is_traced


class AbstractFilter(eqx.Module):
    """How a texture is filtered: `Nearest()`, `Bilinear()` or `Trilinear()`."""

    @property
    @abc.abstractmethod
    def needs_derivatives(self) -> bool:
        """Whether sampling needs the texture coordinates' screen-space derivatives."""


class Nearest(AbstractFilter):
    """The texel whose cell holds the coordinate (`GL_NEAREST`). Piecewise constant in the
    texture coordinates: no gradient with respect to them (gradients reach the texels)."""

    @property
    def needs_derivatives(self) -> bool:
        return False


class Bilinear(AbstractFilter):
    """The four nearest texel centres blended bilinearly on level 0 (`GL_LINEAR`)."""

    @property
    def needs_derivatives(self) -> bool:
        return False


class Trilinear(AbstractFilter):
    """Mip-mapped filtering (`GL_LINEAR_MIPMAP_LINEAR` for minification, `GL_LINEAR` for
    magnification): the level of detail from the texture coordinates' screen-space
    derivatives, two levels sampled bilinearly and blended. The mip levels are box filtered
    from level 0 (see `Texture.mip_levels`); sampling needs `uv_derivatives`."""

    @property
    def needs_derivatives(self) -> bool:
        return True


class AbstractBoundary(eqx.Module):
    """What lies outside `[0, 1]` in texture coordinates: `Wrap()` or `Clamp()`."""


class Wrap(AbstractBoundary):
    """The texture repeats (`GL_REPEAT`): `u` and `u + 1` sample the same point, and the
    bilinear filter blends across the edges."""


class Clamp(AbstractBoundary):
    """Coordinates are clamped to the edge texels (`GL_CLAMP_TO_EDGE`)."""


def _level_sizes(height: int, width: int) -> list[tuple[int, int]]:
    """OpenGL's mip chain: level `k` is `max(1, floor(h / 2^k)) x max(1, floor(w / 2^k))`,
    down to `1 x 1` (`floor(log2(max(h, w))) + 1` levels)."""
    count = int(math.floor(math.log2(max(height, width)))) + 1
    return [(max(1, height >> k), max(1, width >> k)) for k in range(count)]


def _box_weights(n: int, m: int) -> np.ndarray:
    """`(m, n)` box filter from `n` cells to `m`: target cell `i` averages the source cells
    over `[i n / m, (i + 1) n / m)`, each weighted by the length of its overlap."""
    edges = np.arange(m + 1) * (n / m)
    weights = np.zeros((m, n))
    for i in range(m):
        lo, hi = edges[i], edges[i + 1]
        for j in range(int(math.floor(lo)), min(n, int(math.ceil(hi)))):
            weights[i, j] = max(0.0, min(hi, j + 1) - max(lo, j))
    return weights / weights.sum(axis=1, keepdims=True)


def _downsample(texels: Float[Array, "H W C"], axis: int, m: int) -> Float[Array, "h w C"]:
    n = texels.shape[axis]
    if m == n:
        return texels
    if n == 2 * m:  # the usual case: the mean of each pair
        shape = texels.shape[:axis] + (m, 2) + texels.shape[axis + 1 :]
        pairs = texels.reshape(shape)
        return 0.5 * (jnp.take(pairs, 0, axis=axis + 1) + jnp.take(pairs, 1, axis=axis + 1))
    weights = jnp.asarray(_box_weights(n, m), texels.dtype)
    return jnp.moveaxis(jnp.tensordot(weights, texels, axes=([1], [axis])), 0, axis)


class Texture(eqx.Module):
    """A 2D texture: texels, a filter and a boundary rule (sampled by `sample_texture`).

    **Arguments:**

    - `texels`: `(H, W, C)` floating texel values (for example RGB reflectances in `[0, 1]`:
      divide 8-bit images by 255). OpenGL's orientation: `texels[0]`, the first row, is the
      row at `v = 0`, and `v` grows with the row index; an image file stores its top row
      first, so flip it vertically (`image[::-1]`) as OpenGL's upload of an OBJ or glTF
      texture does (jaxnorm's loaders do this). `1 x 1` textures work: every coordinate
      samples the one texel, with every filter.
    - `filter`: static, `Nearest()`, `Bilinear()` (default) or `Trilinear()`.
    - `boundary`: static, `Wrap()` (default) or `Clamp()`.

    `texels` is an array leaf (differentiable, as in recovering a texture from images).

    **Errors:** `ValueError` for a shape other than `(H, W, C)` with `H, W, C >= 1`, integer
    texels, unknown filter or boundary objects, and (concrete values) NaN or inf texels.

    **Example:**

    ```python
    image = np.asarray(PIL.Image.open("albedo.png").convert("RGB")) / 255.0
    texture = jaxnorm.Texture(image[::-1], jaxnorm.Trilinear(), jaxnorm.Wrap())
    ```
    """

    texels: Float[Array, "H W C"]
    filter: AbstractFilter = eqx.field(static=True)
    boundary: AbstractBoundary = eqx.field(static=True)

    def __init__(
        self,
        texels: Float[ArrayLike, "H W C"],
        filter: AbstractFilter | None = None,
        boundary: AbstractBoundary | None = None,
    ):
        texels = as_host(texels)
        shape = np.shape(texels)
        if len(shape) != 3 or min(shape) < 1:
            raise ValueError(
                f"Texture `texels` must have shape (H, W, C) with H, W, C >= 1 (add a channel "
                f"axis to a greyscale image: texels[..., None]); got {shape}."
            )
        dtype = jnp.result_type(texels)
        if not jnp.issubdtype(dtype, jnp.floating):
            raise ValueError(
                f"Texture `texels` must be floating point; got {dtype} (divide 8-bit images "
                "by 255)."
            )
        if not is_traced(texels):
            check_finite("Texture `texels`", texels, dtype)
        filter = Bilinear() if filter is None else filter
        boundary = Wrap() if boundary is None else boundary
        if not isinstance(filter, AbstractFilter):
            raise ValueError(
                "Texture `filter` must be jaxnorm.Nearest(), jaxnorm.Bilinear() or "
                f"jaxnorm.Trilinear(); got {filter!r}."
            )
        if not isinstance(boundary, AbstractBoundary):
            raise ValueError(
                f"Texture `boundary` must be jaxnorm.Wrap() or jaxnorm.Clamp(); got {boundary!r}."
            )
        self.texels = jnp.asarray(texels)
        self.filter = filter
        self.boundary = boundary

    @property
    def num_levels(self) -> int:
        """Mip levels `Trilinear` uses: `floor(log2(max(H, W))) + 1`."""
        return len(_level_sizes(*self.texels.shape[:2]))

    def mip_levels(self) -> list[Float[Array, "h w C"]]:
        """The mip chain, level 0 (the texels) first, down to `1 x 1`.

        Level `k + 1` has OpenGL's size `max(1, floor(n / 2))` per axis and is the box filter
        of level `k`: the mean of each `2 x 2` block where both sides halve (power-of-two
        textures: exactly what `glGenerateMipmap` computes), along an odd side the average
        over each target cell's footprint, source texels weighted by their overlap.
        Differentiable with respect to the texels."""
        levels = [self.texels]
        for h, w in _level_sizes(*self.texels.shape[:2])[1:]:
            levels.append(_downsample(_downsample(levels[-1], 0, h), 1, w))
        return levels


def _bounded(t: Array, boundary: AbstractBoundary) -> Array:
    """Texture coordinate brought into `[0, 1]` (`Wrap`: the fractional part, `Clamp`:
    clipped), so that texel indices stay small whatever the coordinate's magnitude."""
    if isinstance(boundary, Wrap):
        return t - jnp.floor(t)
    return jnp.clip(t, 0, 1)


def _index(i: Int[Array, "..."], n: Int[Array, "..."], boundary: AbstractBoundary):
    if isinstance(boundary, Wrap):
        return jnp.mod(i, n)
    return jnp.clip(i, 0, n - 1)


class _Pyramid(eqx.Module):
    """The mip levels flattened into one `(N, C)` array, with each level's row offset and
    size as small tables, so that a per-pixel level index can gather from any level."""

    flat: Float[Array, "N C"]
    offsets: Int[Array, " L"]
    heights: Int[Array, " L"]
    widths: Int[Array, " L"]


def _pyramid(texture: Texture, levels: int | None) -> _Pyramid:
    arrays = texture.mip_levels() if levels is None else [texture.texels]
    channels = texture.texels.shape[-1]
    sizes = [a.shape[:2] for a in arrays]
    offsets = np.cumsum([0] + [h * w for h, w in sizes[:-1]])
    return _Pyramid(
        jnp.concatenate([a.reshape(-1, channels) for a in arrays]),
        jnp.asarray(offsets, jnp.int32),
        jnp.asarray([h for h, _ in sizes], jnp.int32),
        jnp.asarray([w for _, w in sizes], jnp.int32),
    )


def _fetch(pyramid: _Pyramid, level, row, column) -> Float[Array, "C ..."]:
    index = pyramid.offsets[level] + row * pyramid.widths[level] + column
    return jnp.moveaxis(pyramid.flat[index], -1, 0)


def _nearest(pyramid, level, u, v, boundary):
    h, w = pyramid.heights[level], pyramid.widths[level]
    column = _index(jnp.floor(u * w).astype(jnp.int32), w, boundary)
    row = _index(jnp.floor(v * h).astype(jnp.int32), h, boundary)
    return _fetch(pyramid, level, row, column)


def _bilinear(pyramid, level, u, v, boundary):
    h, w = pyramid.heights[level], pyramid.widths[level]
    x = u * w.astype(u.dtype) - 0.5
    y = v * h.astype(v.dtype) - 0.5
    x0, y0 = jnp.floor(x), jnp.floor(y)
    fx, fy = x - x0, y - y0
    x0, y0 = x0.astype(jnp.int32), y0.astype(jnp.int32)
    c0, c1 = _index(x0, w, boundary), _index(x0 + 1, w, boundary)
    r0, r1 = _index(y0, h, boundary), _index(y0 + 1, h, boundary)
    fetch = partial(_fetch, pyramid, level)
    top = (1 - fx)[None] * fetch(r0, c0) + fx[None] * fetch(r0, c1)
    bottom = (1 - fx)[None] * fetch(r1, c0) + fx[None] * fetch(r1, c1)
    return (1 - fy)[None] * top + fy[None] * bottom


def level_of_detail(
    texture: Texture, uv_derivatives: Float[Array, "2 2 ..."]
) -> Float[Array, "..."]:
    """OpenGL's level of detail `lambda = log2(rho)` (sec. 8.14, eq. 8.7-8.9, exact form):
    `rho = max(|d(u w, v h)/dx|, |d(u w, v h)/dy|)` in level-0 texels per pixel.

    **Arguments:** `texture`; `uv_derivatives` `(2, 2, *batch)`: `[d/dx, d/dy]` of `(u, v)`.

    **Returns:** `lambda` `(*batch)`; `-inf` where both derivatives are zero (magnified
    infinitely), with a zero gradient there. Non-finite derivatives count as zero.
    """
    height, width = texture.texels.shape[:2]
    d = jnp.where(jnp.isfinite(uv_derivatives), uv_derivatives, 0)
    scale = jnp.asarray([width, height], d.dtype).reshape((1, 2) + (1,) * (d.ndim - 2))
    d = d * scale
    squared = jnp.maximum(d[0, 0] ** 2 + d[0, 1] ** 2, d[1, 0] ** 2 + d[1, 1] ** 2)
    positive = squared > 0
    return jnp.where(positive, 0.5 * jnp.log2(jnp.where(positive, squared, 1)), -jnp.inf)


@eqx.filter_jit
def sample_texture(
    texture: Texture,
    uv: Float[Array, "2 ..."],
    uv_derivatives: Float[Array, "2 2 ..."] | None = None,
) -> Float[Array, "C ..."]:
    """Sample `texture` at texture coordinates `uv` (nvdiffrast's `texture`).

    **Arguments:**

    - `texture`: a `Texture` (its filter and boundary decide how).
    - `uv`: `(2, *batch)` texture coordinates `(u, v)`, channels first (for an image, the
      `value` of `interpolate_attributes(mesh.uvs, ...)`, `(2, H, W)`); `(0, 0)` is the
      outer corner of `texture.texels[0, 0]` and `(1, 1)` that of `texels[-1, -1]`.
    - `uv_derivatives`: `(2, 2, *batch)`, `[d/dx, d/dy]` of `(u, v)` in window units (the
      `derivatives` of `interpolate_attributes(..., derivatives=True)`); needed by
      `Trilinear()`, ignored by the other filters.

    **Returns:**

    `(C, *batch)`, the filtered texel values. A texture coordinate that is NaN or inf gives
    0 in every channel (with zero gradients), not a texel chosen by an undefined integer
    conversion; non-finite derivatives count as zero (level 0).

    **Gradients** flow to `texture.texels` (with `Trilinear`, through the box-filtered mip
    levels) and to `uv` (bilinear weights; `Nearest` is piecewise constant and has none),
    and with `Trilinear` to `uv_derivatives` through the level blend. (A trilinear image
    is not continuous in the geometry where the UV derivatives jump, at triangle edges, as
    in OpenGL: a finite difference that moves an edge across a pixel centre sees a step.)

    **Example:**

    ```python
    texture = jaxnorm.Texture(texels, jaxnorm.Trilinear(), jaxnorm.Wrap())
    uv = jaxnorm.interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=True)
    albedo = jaxnorm.sample_texture(texture, uv.value, uv.derivatives)  # (C, H, W)
    ```
    """
    if not isinstance(texture, Texture):
        raise ValueError(f"`texture` must be a jaxnorm.Texture; got {type(texture).__name__}.")
    uv = jnp.asarray(uv)
    if uv.ndim < 1 or uv.shape[0] != 2:
        raise ValueError(f"`uv` must have shape (2, *batch) (channels first); got {uv.shape}.")
    trilinear = texture.filter.needs_derivatives
    if trilinear:
        if uv_derivatives is None:
            raise ValueError(
                "Trilinear() filtering needs `uv_derivatives` (2, 2, *batch); get them from "
                "interpolate_attributes(..., derivatives=True).derivatives."
            )
        uv_derivatives = jnp.asarray(uv_derivatives)
        if uv_derivatives.shape != (2,) + uv.shape:
            raise ValueError(
                f"`uv_derivatives` must have shape (2, 2, *batch) = {(2,) + uv.shape}; got "
                f"{uv_derivatives.shape}."
            )
    dtype = jnp.result_type(uv.dtype, texture.texels.dtype)
    finite = jnp.isfinite(uv[0]) & jnp.isfinite(uv[1])
    u = _bounded(jnp.where(finite, uv[0], 0).astype(dtype), texture.boundary)
    v = _bounded(jnp.where(finite, uv[1], 0).astype(dtype), texture.boundary)
    boundary = texture.boundary
    if isinstance(texture.filter, Nearest):
        pyramid = _pyramid(texture, levels=1)
        level = jnp.zeros(u.shape, jnp.int32)
        out = _nearest(pyramid, level, u, v, boundary)
    elif not trilinear:
        pyramid = _pyramid(texture, levels=1)
        level = jnp.zeros(u.shape, jnp.int32)
        out = _bilinear(pyramid, level, u, v, boundary)
    else:
        pyramid = _pyramid(texture, levels=None)
        top = texture.num_levels - 1
        lod = level_of_detail(texture, uv_derivatives.astype(dtype))
        lod = jnp.clip(jnp.where(finite, lod, 0), 0, top)
        lower = jnp.floor(lod)
        fraction = lod - lower
        lower = lower.astype(jnp.int32)
        upper = jnp.minimum(lower + 1, top)
        out = (1 - fraction)[None] * _bilinear(pyramid, lower, u, v, boundary)
        out = out + fraction[None] * _bilinear(pyramid, upper, u, v, boundary)
    return jnp.where(finite[None], out.astype(dtype), 0)
