"""The shading stage: Phong and Blinn-Phong reflection with point and directional lights.

`shade` is elementwise over pixels: the renderer calls it once per pixel of the G-buffer
(visibility already resolved), never per fragment. All vectors are component-first
`(3, *batch)`; see `jaxnorm._numerics`.
"""

import abc
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._camera import look_at
from .._numerics import dot, normalize_exact
from .._validation import (
    as_array,
    as_host,
    check_at_least,
    check_coordinates,
    check_finite,
    is_traced,
)
from .._xla_cpu import scaled
from ._normal_map import NormalMap
from ._texture import Texture


class Light(eqx.Module):
    """A point light or a directional light (OpenGL's `w = 1` / `w = 0` light positions).

    **Arguments:**

    - `position`: shape `(3,)`, or `(n, 3)` for `n` lights of the same kind. For a point light,
      the light's world position; for a directional light, the direction **towards** the light
      (OpenGL's `GL_POSITION` with `w = 0`; it is normalized).
    - `colour`: RGB intensity, shape `(3,)` or `(n, 3)`; default white `(1, 1, 1)`.
    - `directional`: static; `False` (point light) or `True`.

    Array fields are leaves: `jax.grad` differentiates light position and colour, and
    `jax.vmap` batches lights (map over a leading axis added to both fields).

    **Errors:** concrete values are checked: the position must be finite (and representable
    in the working dtype), a directional light's direction non-zero, and the colour finite
    and `>= 0`; otherwise `ValueError`. Under `jit`/`vmap`/`grad` (traced values) nothing is
    checked: a NaN or inf makes the lit pixels NaN or inf, a negative colour subtracts light,
    and a zero direction lights nothing (the direction normalizes to zero, finitely).
    """

    position: Float[Array, "*n 3"]
    colour: Float[Array, "*n 3"]
    directional: bool = eqx.field(static=True)

    def __init__(
        self,
        position: Float[ArrayLike, "*n 3"],
        colour: Float[ArrayLike, "*n 3"] = (1.0, 1.0, 1.0),
        *,
        directional: bool = False,
    ):
        position, colour = as_host(position), as_host(colour)
        dtype = jnp.result_type(position, colour, float)
        if np.shape(position)[-1:] != (3,) or np.shape(colour)[-1:] != (3,):
            raise ValueError(
                f"Light position and colour must have shape (3,) or (n, 3); got "
                f"{np.shape(position)} and {np.shape(colour)}."
            )
        if not is_traced(position):
            name = "Light direction" if directional else "Light position"
            check_finite(name, position, dtype)
            if not directional:
                check_coordinates("Light position coordinates", position, dtype)
            if directional and np.any(np.all(np.asarray(position) == 0, axis=-1)):
                raise ValueError(
                    "Light direction is the zero vector; give the direction towards the light."
                )
        if not is_traced(colour):
            check_finite("Light colour", colour, dtype)
            check_at_least("Light colour", colour, 0)
        self.position = as_array(position, dtype)
        self.colour = as_array(colour, dtype)
        self.directional = bool(directional)


    @classmethod
    def following(cls, camera, *, directional: bool = False) -> "Light":
        """A white light that moves with `camera`: above and to the right of the eye, so
        that whatever the camera looks at is lit from the front.

        **Arguments:**

        - `camera`: a `jaxnorm.Camera` (one view; inside `jax.vmap` over cameras, each
          view's). Traced cameras work: `render_views(..., lights=Light.following)`.
        - `directional`: a directional light along the same line instead of a point light.

        **Returns:**

        With `s`, `u` the camera's right and up axes, `f` its forward axis and `d` the
        distance from eye to target: a point light at `eye + (2/3) d (s + u)` (for the camera
        `eye = (0, 0, 3)`, `target = 0`, `up = +y`: the point `(2, 2, 3)`), or a directional
        light towards `-f + (2/3) (s + u)`. Scale-free: a scene scaled by `k` with its camera
        gets its light scaled by `k`.
        """
        towards = _following(camera.eye, camera.target, camera.up, directional)
        return cls(towards, directional=directional)


@functools.partial(jax.jit, static_argnums=3)
def _following(eye, target, up, directional: bool) -> Float[Array, "3"]:
    """`Light.following`'s position (or direction) for a camera's `eye`, `target`, `up`: one
    program, as a command's light is made once."""
    view = look_at(eye, target, up)
    right, up, back = view[0, :3], view[1, :3], view[2, :3]
    offset = (2 / 3) * (right + up)
    if directional:
        return back + offset
    return eye + dot(-back, target - eye) * offset


class Material(eqx.Module):
    """Phong material: `colour = ka albedo + sum_lights c (kd max(N.L, 0) albedo + ks spec)`.

    **Arguments:**

    - `ka`, `kd`, `ks`: ambient, diffuse and specular coefficients (scalars, >= 0).
    - `shininess`: the specular exponent (> 0).
    - `albedo`: RGB surface colour, shape `(3,)`; default `(0.8, 0.8, 0.8)`, or `(1, 1, 1)`
      when an `albedo_map` is given (so that the map's colours are used as they are).

    Optional texture maps (keyword-only; each needs the mesh's `uvs`, and multiplies the
    matching factor as MTL's `map_Kd` multiplies `Kd` and glTF's textures their factors):

    - `albedo_map`: a `jaxnorm.Texture` with 3 channels (RGB) or 1 (grey): the diffuse
      colour is `albedo * map` (times the mesh's `colours` where it has them).
    - `specular_map`: a `Texture` with 3 or 1 channels: the specular colour, `ks * map`
      instead of white `ks`.
    - `shininess_map`: a `Texture` with 1 channel: the exponent is `shininess * map`.
    - `normal_map`: a `jaxnorm.NormalMap` (tangent space, MikkTSpace tangents from the UVs,
      the perturbed normal normalized by the map's chosen method).

    All fields are array leaves (differentiable, vmap-able), the maps' texels included.

    **Errors:** concrete values are checked: every field finite, `ka`, `kd`, `ks` and the
    albedo `>= 0`, `shininess > 0`; maps of the wrong type or channel count; otherwise
    `ValueError`. Under `jit`/`vmap`/`grad` (traced values) nothing is checked: NaN or inf
    give NaN or inf pixels, negative coefficients subtract light, and `shininess <= 0`
    gives a highlight that does not fall off (`s = 0`) or grows towards grazing angles
    (`s < 0`); `0^s` is taken as 0 throughout.
    """

    ka: Float[Array, ""]
    kd: Float[Array, ""]
    ks: Float[Array, ""]
    shininess: Float[Array, ""]
    albedo: Float[Array, "3"]
    albedo_map: Texture | None
    specular_map: Texture | None
    shininess_map: Texture | None
    normal_map: NormalMap | None

    def __init__(
        self,
        ka: Float[ArrayLike, ""] = 0.1,
        kd: Float[ArrayLike, ""] = 0.7,
        ks: Float[ArrayLike, ""] = 0.4,
        shininess: Float[ArrayLike, ""] = 32.0,
        albedo: Float[ArrayLike, "3"] | None = None,
        *,
        albedo_map: Texture | None = None,
        specular_map: Texture | None = None,
        shininess_map: Texture | None = None,
        normal_map: NormalMap | None = None,
    ):
        if albedo is None:
            albedo = (0.8, 0.8, 0.8) if albedo_map is None else (1.0, 1.0, 1.0)
        raw = dict(ka=ka, kd=kd, ks=ks, shininess=shininess, albedo=albedo)
        raw = {name: as_host(value) for name, value in raw.items()}
        dtype = jnp.result_type(*raw.values(), float)
        for name, value in raw.items():
            if is_traced(value):
                continue
            check_finite(f"Material `{name}`", value, dtype)
            check_at_least(f"Material `{name}`", value, 0, strict=name == "shininess")
        self.ka, self.kd, self.ks, self.shininess, self.albedo = (
            as_array(v, dtype) for v in raw.values()
        )
        if self.albedo.shape[-1:] != (3,):
            raise ValueError(f"Material `albedo` must have shape (3,); got {self.albedo.shape}.")
        for name, texture, channels in (
            ("albedo_map", albedo_map, (1, 3)),
            ("specular_map", specular_map, (1, 3)),
            ("shininess_map", shininess_map, (1,)),
        ):
            if texture is None:
                continue
            if not isinstance(texture, Texture):
                raise ValueError(
                    f"Material `{name}` must be a jaxnorm.Texture; got {type(texture).__name__}."
                )
            if texture.texels.shape[-1] not in channels:
                raise ValueError(
                    f"Material `{name}` must have {' or '.join(map(str, channels))} "
                    f"channel(s); got {texture.texels.shape[-1]}."
                )
        if normal_map is not None and not isinstance(normal_map, NormalMap):
            raise ValueError(
                "Material `normal_map` must be a jaxnorm.NormalMap (a 3-channel Texture "
                f"wrapped with its normalizer); got {type(normal_map).__name__}."
            )
        self.albedo_map = albedo_map
        self.specular_map = specular_map
        self.shininess_map = shininess_map
        self.normal_map = normal_map

    @property
    def maps(self) -> tuple[Texture | NormalMap | None, ...]:
        """`(albedo_map, specular_map, shininess_map, normal_map)`."""
        return (self.albedo_map, self.specular_map, self.shininess_map, self.normal_map)


def _safe_power(base: Array, exponent: Array) -> Array:
    """`base ** exponent` for `base >= 0`, with value and both derivatives finite at 0.

    At `base = 0` the value is 0 and the derivatives are 0 (the double-where trick: plain
    `0 ** s` has the NaN derivative `0 * log 0` with respect to `s`)."""
    positive = base > 0
    safe = jnp.where(positive, base, 1)
    return jnp.where(positive, jnp.exp(exponent * jnp.log(safe)), 0)


class AbstractShadingModel(eqx.Module):
    """The specular lobe of a reflection model: the cosine raised to `Material.shininess`.

    Subclasses implement `specular_cosine`; `shade` adds the ambient and Lambert diffuse terms
    shared by every model. A model is an option object (`render(..., shading=BlinnPhong())`).
    """

    @abc.abstractmethod
    def specular_cosine(
        self,
        normal: Float[Array, "3 ..."],
        to_light: Float[Array, "3 ..."],
        view: Float[Array, "3 ..."],
        n_dot_l: Float[Array, "..."],
    ) -> Float[Array, "..."]:
        """The cosine of the specular lobe (clamped at 0 and raised to the shininess by
        `shade`) for unit `to_light`, unit `view` and the surface normal `normal`."""
        raise NotImplementedError


class Phong(AbstractShadingModel):
    """Phong's specular term (Phong 1975): `R.V` with `R = 2 (N.L) N - L` the reflected light
    direction (OpenGL's fixed-function lighting with a local viewer uses the same lobe)."""

    def specular_cosine(self, normal, to_light, view, n_dot_l):
        reflected = scaled(2 * n_dot_l, normal) - to_light
        return dot(reflected, view)


class BlinnPhong(AbstractShadingModel):
    """Blinn's specular term (Blinn 1977): `N.H` with the half vector `H = normalize(L + V)`."""

    def specular_cosine(self, normal, to_light, view, n_dot_l):
        del n_dot_l
        return dot(normal, normalize_exact(to_light + view))


def shade(
    normal: Float[Array, "3 ..."],
    position: Float[Array, "3 ..."],
    eye: Float[Array, "3"],
    lights: Light | tuple[Light, ...],
    material: Material,
    model: AbstractShadingModel | None = None,
    *,
    albedo: Float[Array, "3 ..."] | None = None,
    specular: Float[Array, "3 ..."] | None = None,
    shininess: Float[Array, "..."] | None = None,
) -> Float[Array, "3 ..."]:
    """Phong-style colour of surface points (the shading stage of `jaxnorm.render`).

    With `L = normalize(light - P)` (point) or `normalize(direction)` (directional) and
    `V = normalize(eye - P)`:

    `colour = ka albedo + sum_lights c (kd max(N.L, 0) albedo + ks max(cos, 0)^shininess)`,

    where `cos` is the model's specular cosine (`Phong`: `R.V`, `BlinnPhong`: `N.H`), counted
    only where `N.L > 0`. Specular light is white times the light colour.

    **Arguments:**

    - `normal`: normals `(3, *batch)` (the normal stage's output; not renormalized here, so an
      approximate method's length error shows in the image as the paper intends).
    - `position`: world positions `(3, *batch)`.
    - `eye`: camera position `(3,)`, world units.
    - `lights`: a `Light` or a tuple of them (each may hold several lights of one kind).
    - `material`: a `Material`.
    - `model`: an `AbstractShadingModel`; default `Phong()`.
    - `albedo`: per-point RGB `(3, *batch)` used instead of `material.albedo` (the mesh's
      vertex colours at the pixels, from `jaxnorm.renderer.pixel_colours`, or an albedo
      map sampled there).
    - `specular`: per-point RGB specular colour `(3, *batch)`, multiplying the white
      specular light (a specular map); default white.
    - `shininess`: per-point exponent `(*batch)` used instead of `material.shininess` (a
      shininess map).

    **Returns:**

    Linear RGB `(3, *batch)`. Finite with finite gradients for zero normals, points at the
    light or the eye, and `N.L`, the specular cosine exactly 0.
    """
    model = Phong() if model is None else model
    if not isinstance(model, AbstractShadingModel):
        raise ValueError(
            f"The shading model must be an AbstractShadingModel such as jaxnorm.Phong() or "
            f"jaxnorm.BlinnPhong(); got {model!r}."
        )
    if isinstance(lights, Light):
        lights = (lights,)
    extra = (1,) * (normal.ndim - 1)
    view = normalize_exact(eye.reshape((3,) + extra) - position)
    if albedo is None:
        channel_albedo = [material.albedo[i] for i in range(3)]
        albedo = material.albedo.reshape((3,) + extra)
    else:
        channel_albedo = [albedo[i] for i in range(3)]
    colour = material.ka * albedo
    # Per-pixel scalars scale each channel separately (not `s[None] * rgb`): the backward
    # pass of a broadcast over the channel axis is a reduction over it, which XLA's CPU
    # backend runs an order of magnitude slower than the three adds it amounts to.
    channels = range(3)
    for light in lights:
        positions = light.position.reshape(-1, 3)
        colours = light.colour.reshape(-1, 3)
        positions, colours = jnp.broadcast_arrays(positions, colours)
        for k in range(positions.shape[0]):
            p = positions[k].reshape((3,) + extra)
            if light.directional:
                to_light = jnp.broadcast_to(normalize_exact(p), normal.shape)
            else:
                to_light = normalize_exact(p - position)
            n_dot_l = dot(normal, to_light)
            lit = n_dot_l > 0
            cosine = model.specular_cosine(normal, to_light, view, n_dot_l)
            exponent = material.shininess if shininess is None else shininess
            lobe = jnp.where(lit, _safe_power(jnp.maximum(cosine, 0), exponent), 0)
            diffuse = jnp.maximum(n_dot_l, 0)
            diffuse = material.kd * diffuse
            lobe = material.ks * lobe
            if specular is None:
                channel_lobe = [lobe] * 3
            else:
                channel_lobe = [lobe * specular[i] for i in channels]
            colour = colour + jnp.stack(
                [
                    colours[k, i] * (diffuse * channel_albedo[i] + channel_lobe[i])
                    for i in channels
                ]
            )
    return colour
