"""Checks of concrete input values, shared by the constructors (`Mesh`, `Camera`, `Light`,
`Material`).

A constructor called outside `jit`/`vmap`/`grad` sees the actual numbers and rejects bad ones
with a `ValueError` that names the argument and the problem. Under a transformation the values
are tracers: these checks are skipped (each constructor documents what then happens).
Values are checked in float64 **before** they are cast to the working dtype, so a coordinate
that the cast would turn into inf is reported as out of range, not as "not finite".
"""

import jax
import numpy as np


def is_traced(*values) -> bool:
    """Whether any leaf of `values` is a JAX tracer (inside `jit`/`vmap`/`grad`)."""
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(values))


def as_array(value, dtype) -> jax.Array:
    """`value` as a JAX array of `dtype` (uncommitted, as `jnp.asarray` makes it). A host
    value (numpy array, list, Python number) is cast on the host and copied to the device
    with `jax.device_put`, which runs no program: `jnp.asarray` of a host value compiles a
    small program for each new shape and dtype on first use, a cost that a command's or a
    session's first frame waits for. A JAX array or tracer is cast with `astype`."""
    if isinstance(value, jax.Array | jax.core.Tracer):
        return value.astype(dtype)
    return jax.device_put(np.asarray(value, dtype))


def as_host(value):
    """`value` itself if it is a JAX array or tracer or a Python scalar (which keeps its weak
    type in dtype promotion), else `np.asarray(value)`: float64 input stays float64 (no
    overflowing cast, no warning) until it has been checked."""
    if isinstance(value, jax.Array | jax.core.Tracer | int | float):
        return value
    return np.asarray(value)


def _show(value: float) -> str:
    return f"{value:.6g}"


def check_finite(name: str, value, dtype=None) -> None:
    """Raise `ValueError` if the concrete array `value` holds NaN or inf, or (with `dtype`) a
    magnitude larger than the largest finite number of `dtype` (the cast would make it inf).

    The message names `name` (e.g. "Material `ka`"), says NaN or inf, and gives the index of
    the first offending entry."""
    array = np.asarray(value, np.float64)
    for label, bad in (("NaN", np.isnan(array)), ("inf", np.isinf(array))):
        if np.any(bad):
            first = np.unravel_index(np.argmax(bad), array.shape) if array.ndim else ()
            where = f" at index {tuple(int(i) for i in first)}" if first else ""
            raise ValueError(f"{name} must be finite; it holds {label}{where}.")
    if dtype is not None:
        largest = float(np.finfo(dtype).max)
        if array.size and np.max(np.abs(array)) > largest:
            raise ValueError(
                f"{name} holds {_show(float(np.max(np.abs(array))))}, beyond the largest "
                f"{np.dtype(dtype).name} ({_show(largest)}); rescale the input."
            )


def check_at_least(name: str, value, lower: float, *, strict: bool = False) -> None:
    """Raise `ValueError` unless every entry of the concrete array `value` is `>= lower`
    (`> lower` with `strict`)."""
    array = np.asarray(value, np.float64)
    bad = array <= lower if strict else array < lower
    if np.any(bad):
        relation = ">" if strict else ">="
        worst = float(np.min(array))
        raise ValueError(f"{name} must be {relation} {lower:g}; got {_show(worst)}.")


def coordinate_limit(dtype) -> float:
    """The largest coordinate magnitude the renderer accepts in `dtype`: 1/64 of the largest
    finite number, so that differences of coordinates, camera-relative positions and the
    homogeneous transform (sums of a few products with matrix entries of order 1) stay
    finite. About 5.3e36 in float32 and 2.8e306 in float64."""
    return float(np.finfo(dtype).max) / 64


def check_coordinates(name: str, value, dtype) -> None:
    """Raise `ValueError` if the concrete positions `value` exceed `coordinate_limit(dtype)`
    in magnitude (after `check_finite`)."""
    array = np.asarray(value, np.float64)
    largest = float(np.max(np.abs(array), initial=0.0))
    limit = coordinate_limit(dtype)
    if largest > limit:
        raise ValueError(
            f"{name} reach {_show(largest)}, beyond {limit:.3g}, the largest coordinate the "
            f"renderer handles in {np.dtype(dtype).name} (differences and sums of such "
            "coordinates overflow); rescale the scene (or use float64)."
        )
