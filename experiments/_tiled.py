"""A candidate coarse-to-fine tiled rasterizer (issue 20), measured by `bench_tiled.py`.

It returns the same G-buffer as `jaxnorm.rasterize`, bit for bit (`bench_tiled.py` checks
every field): triangle setup and the span table are today's; the fragment list and the
scatter-min z-buffer are replaced by

1. binning: each half-primitive (the part of a triangle above or below its middle corner, as
   the scanline walk splits it) goes to every screen tile its bounding box touches; the
   `(tile, half)` pairs are enumerated into a static capacity and sorted by tile (stable, so
   each tile's candidates stay in submission order);
2. the tiles sorted by their candidate count (most first) and tested in levels: level
   `(tiles, k_start, k_stop)` tests candidates `k_start..k_stop - 1` of the first `tiles`
   tiles, so the dense work follows each tile's own count, not the busiest tile's, and empty
   tiles cost nothing;
3. dense: every pixel of a tile against each candidate in turn (a `fori_loop` over candidate
   slots, each step dense over all tiles of the level): the candidate's span ends on the
   pixel's row (the same edge crossings, `_raster.edge_point`, the span table holds),
   coverage by the same top-left rule, depth by the same formula; the nearest is kept, a tie
   keeps the earlier half (`GL_LESS` in submission order), so visibility is a reduction over
   the candidates with no scatter;
4. per pixel, the winning half's span slot (its first span plus `row - row_start`), from
   which `t`, `depth`, `local` and `position` are gathered from the span table as today:
   they keep their meaning and their gradients.

Static shapes throughout, no host round trip inside a frame; the capacities (pairs, levels)
come from a counting pass (`count_tiles`, `plan_levels`), as `jaxnorm.capacities` does for
spans and fragments.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxnorm._numerics import safe_divide
from jaxnorm.renderer import _raster
from jaxnorm.renderer._buckets import round_up
from jaxnorm.renderer._rasterize import GBuffer, float_dtype, setup, span_table

# Stages after which `rasterize_tiled` can stop (for per-stage timing): the span table and
# the binning; the edge crossings of every level; the dense test; everything.
BINNED, CROSSINGS, TESTED, ALL = 1, 2, 3, 0


class TileCaps(eqx.Module):
    """Static sizes of the tiled rasterizer.

    - `spans`: as `jaxnorm.Capacities.spans`; `pairs`: (tile, half) pairs.
    - `tile_h`, `tile_w`: tile size in pixels.
    - `levels`: `((tiles, k_start, k_stop), ...)`, see the module docstring.
    - `span_length`, `near_clipping`: as in `jaxnorm.Capacities`.
    - `stage`: stop after this stage (`BINNED`, `CROSSINGS`, `TESTED`; `ALL`: the G-buffer).
    """

    spans: int = eqx.field(static=True)
    pairs: int = eqx.field(static=True)
    tile_h: int = eqx.field(static=True)
    tile_w: int = eqx.field(static=True)
    levels: tuple = eqx.field(static=True)
    span_length: int = eqx.field(static=True, default=8)
    near_clipping: bool = eqx.field(static=True, default=True)
    stage: int = eqx.field(static=True, default=ALL)


def plan_levels(per_tile: np.ndarray, first: int = 8) -> tuple:
    """Levels for the candidate counts `per_tile` (host numpy): candidate ranges doubling
    from `first`, each over the tiles with more candidates than its start (rounded up)."""
    most = int(per_tile.max(initial=0))
    levels, start, stop = [], 0, first
    while start < max(most, 1):
        busy = int(np.sum(per_tile > start))
        levels.append((min(round_up(busy, 16), per_tile.size), start, stop))
        start, stop = stop, 2 * stop
    return tuple(levels)


def _grid(width: int, height: int, tile_h: int, tile_w: int) -> tuple[int, int]:
    return -(-width // tile_w), -(-height // tile_h)


def _pairs(
    prims: _raster.Primitives, width: int, height: int, tile_h: int, tile_w: int, capacity: int
):
    """`(tile, half, num_pairs)`: the (tile, half) pairs in `capacity` slots, in half order;
    `tile` is the tile count past the end in unused slots."""
    tiles_x, tiles_y = _grid(width, height, tile_h, tile_w)
    channels = prims.edges.shape[0] // 4
    rows = _raster.unstack(jax.lax.stop_gradient(prims.edges))
    xs = jnp.stack([rows[k * channels + _raster.X] for k in range(4)])
    limit = width + 1.0
    # One column of slack on each side: an edge crossing may round past the corners' x.
    lo = jnp.floor(jnp.clip(jnp.min(xs, axis=0), -1.0, limit) - 0.5).astype(jnp.int32)
    hi = jnp.ceil(jnp.clip(jnp.max(xs, axis=0), -1.0, limit) - 0.5).astype(jnp.int32) + 1
    lo, hi = jnp.clip(lo, 0, width), jnp.clip(hi, 0, width)
    r0 = prims.row_start
    r1 = r0 + prims.num_rows
    nonempty = (prims.num_rows > 0) & (hi > lo)
    tx0, ty0 = lo // tile_w, r0 // tile_h
    across = jnp.where(nonempty, (hi - 1) // tile_w + 1 - tx0, 0)
    down = jnp.where(nonempty, (r1 - 1) // tile_h + 1 - ty0, 0)
    half, local, valid, num_pairs = _raster.enumerate_segments(across * down, capacity)
    step = jnp.maximum(across[half], 1)
    tile = (ty0[half] + local // step) * tiles_x + tx0[half] + local % step
    return jnp.where(valid, tile, tiles_x * tiles_y), half, num_pairs


@eqx.filter_jit
def count_tiles(mesh, camera, cull: str, tile_h: int, tile_w: int, capacity: int):
    """`(pairs needed, (T,) candidates of every tile)`; the counts are exact when the pairs
    fit `capacity`."""
    prims, _, _, _ = setup(mesh, camera, cull, float_dtype(mesh, camera))
    tiles_x, tiles_y = _grid(camera.width, camera.height, tile_h, tile_w)
    tile, _, total = _pairs(prims, camera.width, camera.height, tile_h, tile_w, capacity)
    per_tile = jnp.zeros(tiles_x * tiles_y + 1, jnp.int32).at[tile].add(1)
    return total, per_tile[:-1]


@eqx.filter_jit
def rasterize_tiled(mesh, camera, caps: TileCaps, cull: str = "none"):
    """`(gbuffer, num_pairs, needed)`: the G-buffer of `jaxnorm.rasterize` (for a padded mesh),
    the pairs the scene needs and, per level, the tiles it needs, then the most candidates
    of a tile (all to compare with `caps`: slots beyond a capacity do not exist)."""
    dtype = float_dtype(mesh, camera)
    width, height = camera.width, camera.height
    th, tw = caps.tile_h, caps.tile_w
    tiles_x, tiles_y = _grid(width, height, th, tw)
    num_tiles = tiles_x * tiles_y
    prims, face, num_crossing, vertex_clip = setup(mesh, camera, cull, dtype, caps.near_clipping)
    num_halves = prims.num_rows.shape[0]
    spans, num_spans, table, depth_rows, position_rows = span_table(prims, face, caps.spans, width)

    # 1. Binning: the pairs sorted by tile, then the tiles by their candidate count.
    tile, owner, num_pairs = _pairs(prims, width, height, th, tw, caps.pairs)
    tile, owner = jax.lax.sort((tile, owner), num_keys=1, is_stable=True)
    start = jnp.searchsorted(tile, jnp.arange(num_tiles + 1, dtype=jnp.int32), side="left")
    start = start.astype(jnp.int32)
    per_tile = start[1:] - start[:-1]
    order = jnp.argsort(-per_tile, stable=True).astype(jnp.int32)
    sorted_start, sorted_count = start[order], per_tile[order]
    needed = jnp.stack([jnp.sum(per_tile > k0) for _, k0, _ in caps.levels] + [jnp.max(per_tile)])
    if caps.stage == BINNED:
        return (order, table, depth_rows), num_pairs, needed

    # 2-3. Per level: the candidates' span ends on each row of their tiles, then the test.
    channels = prims.edges.shape[0] // 4
    edges = _raster.unstack(jax.lax.stop_gradient(prims.edges))
    xyz = [c * channels + ch for c in range(4) for ch in (_raster.X, _raster.Y, _raster.Z)]
    # One zero column past the end: the empty candidate slot (`num_halves`) reads it.
    corners = jnp.concatenate(
        [jnp.stack([edges[n] for n in xyz]), jnp.zeros((len(xyz), 1), dtype)], axis=1
    )
    row_start = jnp.append(prims.row_start, 0)
    num_rows = jnp.append(prims.num_rows, 0)
    nearest = jnp.full((num_tiles, th, tw), jnp.inf, dtype)
    winner = jnp.full((num_tiles, th, tw), num_halves, jnp.int32)
    limit = width + 1.0
    prepared = []
    for tiles, k0, k1 in caps.levels:  # a few static levels
        k = jnp.arange(k0, k1, dtype=jnp.int32)
        slot = jnp.minimum(sorted_start[:tiles, None] + k[None], caps.pairs - 1)
        cand = jnp.where(k[None] < sorted_count[:tiles, None], owner[slot], num_halves).T
        e = [g[:, :, None] for g in _raster.unstack(_raster.gather(corners, cand))]
        which = order[:tiles]
        row = (which // tiles_x)[:, None] * th + jnp.arange(th, dtype=jnp.int32)[None]
        col = (which % tiles_x)[:, None] * tw + jnp.arange(tw, dtype=jnp.int32)[None]
        y = (row.astype(dtype) + 0.5)[None]
        left = _raster.edge_point(e[0:3], e[3:6], y)  # x, y, z: (K, tiles, th) each
        right = _raster.edge_point(e[6:9], e[9:12], y)
        x_left, z_left, x_right, z_right = left[0], left[2], right[0], right[2]
        first = jnp.maximum(jnp.ceil(jnp.clip(x_left, -1.0, limit) - 0.5).astype(jnp.int32), 0)
        last = jnp.minimum(jnp.ceil(jnp.clip(x_right, -1.0, limit) - 0.5).astype(jnp.int32), width)
        r0 = row_start[cand][:, :, None]
        last = jnp.where((row[None] >= r0) & (row[None] < r0 + num_rows[cand][:, :, None]), last, 0)
        rows = (first, last, x_left, x_right - x_left, z_left, z_right)
        if caps.stage == CROSSINGS:
            prepared.append(rows)
            continue
        cols = col[:, None, :]  # (tiles, 1, tw)
        x = cols.astype(dtype) + 0.5

        def test(j, carry, rows=rows, cand=cand, cols=cols, x=x):
            """Candidate slot `j` of every tile against the tile's pixels."""
            near, half = carry
            lo, hi, a, w, z0, z1 = (v[j][..., None] for v in rows)
            # A plain division: a span of zero width covers no pixel (its first and last
            # columns coincide), so the value there is never used; `safe_divide`'s two
            # selects cost several times the rest of the test on XLA's CPU backend.
            d = z0 + (x - a) / w * (z1 - z0)
            ok = (cols >= lo) & (cols < hi) & (d >= 0) & (d <= 1) & (d < near)
            return jnp.where(ok, d, near), jnp.where(ok, cand[j][:, None, None], half)

        near, half = jax.lax.fori_loop(0, k1 - k0, test, (nearest[:tiles], winner[:tiles]))
        nearest = jnp.concatenate([near, nearest[tiles:]])
        winner = jnp.concatenate([half, winner[tiles:]])
    if caps.stage == CROSSINGS:
        return (prepared, table, depth_rows), num_pairs, needed
    if caps.stage == TESTED:
        return (nearest, winner, table, depth_rows), num_pairs, needed

    # Back to tile order, then to image layout.
    rank = jnp.argsort(order).astype(jnp.int32)

    def image(a):
        a = jnp.take(a.reshape(num_tiles, -1), rank, axis=0)
        a = a.reshape(tiles_y, tiles_x, th, tw).transpose(0, 2, 1, 3)
        return a.reshape(tiles_y * th, tiles_x * tw)[:height, :width].reshape(-1)

    hit = image(nearest) < jnp.inf
    half = jnp.where(hit, image(winner), 0)

    # 4. Per pixel, from the span table (as `rasterize_unchecked` does from its fragments).
    first_span = jnp.cumsum(prims.num_rows) - prims.num_rows
    pixel = jnp.arange(width * height, dtype=jnp.int32)
    row, column = pixel // width, pixel % width
    slot = first_span[half] + row - prims.row_start[half]
    covered = hit & (slot < caps.spans)
    span = jnp.clip(slot, 0, caps.spans - 1)
    x0, span_width, z0, z1 = _raster.unstack(_raster.gather(depth_rows, span))
    x = column.astype(dtype) + 0.5
    t = jnp.where(covered, safe_divide(x - x0, span_width), 0)
    depth = jnp.where(covered, z0 + t * (z1 - z0), 1)
    local = jnp.where(covered, column - table.column_start[span], 0)
    ends = _raster.unstack(_raster.gather(position_rows, span))
    position = jnp.stack(
        [jnp.where(covered, a + t * (b - a), 0) for a, b in zip(ends[:3], ends[3:])]
    )
    triangle = jnp.where(covered, table.face[span], -1)
    triangle, depth, span, t, local, position = _raster.materialize(
        (triangle, depth, span, t, local, position)
    )
    gbuffer = GBuffer(
        triangle=triangle.reshape(height, width),
        depth=depth.reshape(height, width),
        span=jnp.where(covered, span, -1).reshape(height, width),
        t=t.reshape(height, width),
        local=local.reshape(height, width),
        position=position.reshape(3, height, width),
        clip=vertex_clip,
        spans=table,
        num_spans=num_spans,
        num_fragments=jnp.sum(spans.num_columns),
        longest_span=jnp.max(spans.num_columns),
        num_crossing=num_crossing,
        span_length=caps.span_length,
    )
    return gbuffer, num_pairs, needed
