"""Independent references for the texture tests: perspective-correct attributes by casting
each pixel's ray against its triangle in world space, OpenGL's texture sampling written as
loops over one sample from the specification (sec. 8.14-8.15), and OpenGL itself (Mesa's
llvmpipe through moderngl's headless EGL context) for both."""

import math
from pathlib import Path

import numpy as np
import pytest

SPOT = Path(__file__).resolve().parents[1] / "data" / "meshes" / "spot.obj"


# --- attributes by ray casting -------------------------------------------------------------


def ray_barycentrics(camera, vertices, face_corners, x, y):
    """World-space barycentrics of the point of triangle `face_corners` (3, 3) hit by the
    ray through window point `(x, y)` (row 0 at the top): the perspective-correct ones."""
    inverse = np.linalg.inv(np.asarray(camera.matrix(), np.float64))
    ndc = np.array([2 * x / camera.width - 1, 1 - 2 * y / camera.height])
    near = inverse @ np.array([*ndc, -1.0, 1.0])
    far = inverse @ np.array([*ndc, 1.0, 1.0])
    a, b = near[:3] / near[3], far[:3] / far[3]
    p0, p1, p2 = face_corners
    s = np.linalg.solve(np.stack([b - a, p0 - p1, p0 - p2], 1), p0 - a)
    return np.array([1 - s[1] - s[2], s[1], s[2]])


def ray_attributes(camera, vertices, faces, corner_values, triangle, h=1e-4):
    """`(value, d_dx, d_dy)`, each `(C, H, W)`: the corner values `(F, 3, C)` weighted by
    `ray_barycentrics` at every covered pixel centre, and their window derivatives by
    central differences of step `h` pixels."""
    height, width = triangle.shape
    channels = corner_values.shape[-1]
    out = np.zeros((3, channels, height, width))
    for i in range(height):
        for j in range(width):
            f = triangle[i, j]
            if f < 0:
                continue
            corners = vertices[faces[f]]

            def at(x, y, f=f, corners=corners):
                return ray_barycentrics(camera, vertices, corners, x, y) @ corner_values[f]

            x, y = j + 0.5, i + 0.5
            out[0, :, i, j] = at(x, y)
            out[1, :, i, j] = (at(x + h, y) - at(x - h, y)) / (2 * h)
            out[2, :, i, j] = (at(x, y + h) - at(x, y - h)) / (2 * h)
    return out[0], out[1], out[2]


# --- OpenGL's sampling, one sample at a time -----------------------------------------------


def reference_levels(texels):
    """The mip chain of a power-of-two texture: means of 2 x 2 blocks (1 x 2 where one side
    is already 1), down to 1 x 1."""
    levels = [np.asarray(texels, np.float64)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        t = levels[-1]
        h, w = t.shape[:2]
        if h > 1:
            assert h % 2 == 0, "reference_levels wants power-of-two sides"
            t = 0.5 * (t[0::2] + t[1::2])
        if w > 1:
            assert w % 2 == 0, "reference_levels wants power-of-two sides"
            t = 0.5 * (t[:, 0::2] + t[:, 1::2])
        levels.append(t)
    return levels


def _wrap_index(i, n, wrap):
    return i % n if wrap else min(max(i, 0), n - 1)


def reference_nearest(level, u, v, wrap):
    h, w = level.shape[:2]
    if wrap:
        u, v = u - math.floor(u), v - math.floor(v)
    return level[_wrap_index(math.floor(v * h), h, wrap), _wrap_index(math.floor(u * w), w, wrap)]


def reference_bilinear(level, u, v, wrap):
    h, w = level.shape[:2]
    if wrap:
        u, v = u - math.floor(u), v - math.floor(v)
    x, y = u * w - 0.5, v * h - 0.5
    i0, j0 = math.floor(y), math.floor(x)
    a, b = x - j0, y - i0
    out = 0
    for di, wi in ((0, 1 - b), (1, b)):
        for dj, wj in ((0, 1 - a), (1, a)):
            row, col = _wrap_index(i0 + di, h, wrap), _wrap_index(j0 + dj, w, wrap)
            out = out + wi * wj * level[row, col]
    return out


def reference_lod(shape, d):
    """`lambda` of OpenGL's eq. 8.7-8.9 (exact form) for `d = [[du/dx, dv/dx], [du/dy, dv/dy]]`."""
    h, w = shape
    rho_x = math.hypot(d[0][0] * w, d[0][1] * h)
    rho_y = math.hypot(d[1][0] * w, d[1][1] * h)
    rho = max(rho_x, rho_y)
    return -math.inf if rho == 0 else math.log2(rho)


def llvmpipe_lod(shape, d):
    """The level of detail llvmpipe computes (Mesa's gallivm `lp_build_lod_selector`): half
    the piecewise-linear `fast_log2` of `rho^2`, `log2(m 2^e) ~ e + m - 1` for `m` in
    `[1, 2)`, exact at powers of two and up to 0.086 of a level low in between (the
    specification allows lambda to be approximated)."""
    h, w = shape
    rho2 = max((d[0][0] * w) ** 2 + (d[0][1] * h) ** 2, (d[1][0] * w) ** 2 + (d[1][1] * h) ** 2)
    if rho2 == 0:
        return -math.inf
    m, e = math.frexp(rho2)  # rho2 = m 2^e, m in [0.5, 1)
    return 0.5 * ((e - 1) + (2 * m - 1))


def as_llvmpipe_derivatives(shape, d):
    """`d` `(2, 2, N)` scaled per point so that the exact level of detail equals
    `llvmpipe_lod` (the scale changes lambda and nothing else): what to give jaxnorm to
    compare its trilinear filter with llvmpipe's implicit level selection."""
    d = np.array(d, np.float64)
    for k in range(d.shape[-1]):
        exact, approximate = reference_lod(shape, d[:, :, k]), llvmpipe_lod(shape, d[:, :, k])
        if np.isfinite(exact):
            d[:, :, k] *= 2.0 ** (approximate - exact)
    return d


def reference_sample(texels, filter_name, wrap, u, v, d=None):
    """One sample of OpenGL's `GL_NEAREST`, `GL_LINEAR` or `GL_LINEAR_MIPMAP_LINEAR` (the
    magnification filter `GL_LINEAR`) with `GL_REPEAT` (`wrap`) or `GL_CLAMP_TO_EDGE`."""
    if not wrap:
        u, v = min(max(u, 0.0), 1.0), min(max(v, 0.0), 1.0)
    if filter_name == "nearest":
        return reference_nearest(np.asarray(texels, np.float64), u, v, wrap)
    if filter_name == "bilinear":
        return reference_bilinear(np.asarray(texels, np.float64), u, v, wrap)
    levels = reference_levels(texels)
    lod = reference_lod(texels.shape[:2], d)
    if lod <= 0:
        return reference_bilinear(levels[0], u, v, wrap)
    q = len(levels) - 1
    lod = min(lod, q)
    lower = math.floor(lod)
    upper = min(lower + 1, q)
    f = lod - lower
    return (1 - f) * reference_bilinear(levels[lower], u, v, wrap) + f * reference_bilinear(
        levels[upper], u, v, wrap
    )


# --- OpenGL (Mesa llvmpipe) ------------------------------------------------------------------


def gl_context():
    """A headless OpenGL 3.3+ context on llvmpipe, or the test skipped with the reason.

    (llvmpipe selects the level of detail per pixel from `textureGrad`'s explicit
    derivatives with or without `GALLIVM_PERF=no_quad_lod`: checked, the comparisons give
    the same largest difference either way, so the driver's defaults are used.)"""
    try:
        import moderngl
    except ImportError as error:
        pytest.skip(f"moderngl is not installed ({error})")
    try:
        return moderngl.create_standalone_context(backend="egl")
    except Exception as error:  # moderngl raises plain Exceptions for a missing EGL/driver
        pytest.skip(f"no headless EGL OpenGL context ({error})")


def gl_texture(ctx, texels, filter_name, wrap):
    """`texels` `(H, W, C)` (row 0 at t = 0, as OpenGL stores it) as a float32 texture with
    the mip chain of `reference_levels` uploaded level by level."""
    moderngl = pytest.importorskip("moderngl")  # the bench extra: a peer, not a test dependency

    texels = np.asarray(texels, np.float32)
    h, w, c = texels.shape
    texture = ctx.texture((w, h), c, texels.tobytes(), dtype="f4")
    if filter_name == "trilinear":
        texture.build_mipmaps()  # allocates the levels; each is then overwritten
        for k, level in enumerate(reference_levels(texels)):
            texture.write(np.asarray(level, np.float32).tobytes(), level=k)
        texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    elif filter_name == "bilinear":
        texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
    else:
        texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
    texture.repeat_x = texture.repeat_y = bool(wrap)
    return texture


_QUAD_VERTEX = """
#version 330
in vec2 corner;
void main() { gl_Position = vec4(corner, 0.0, 1.0); }
"""

_GRAD_FRAGMENT = """
#version 330
uniform sampler2D image;
uniform sampler2D coordinates;   // (u, v, du/dx, dv/dx) per output pixel
uniform sampler2D coordinates_dy;  // (du/dy, dv/dy, 0, 0)
out vec4 colour;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 a = texelFetch(coordinates, p, 0);
    vec4 b = texelFetch(coordinates_dy, p, 0);
    colour = textureGrad(image, a.xy, a.zw, b.xy);
}
"""


def gl_sample_grad(texels, filter_name, wrap, uv, d):
    """OpenGL's `textureGrad(image, uv, d/dx, d/dy)` at each of `N` points: `uv` `(2, N)`,
    `d` `(2, 2, N)` (`[d/dx, d/dy]` of `(u, v)`), returns `(C, N)` (float32 throughout)."""
    moderngl = pytest.importorskip("moderngl")  # the bench extra: a peer, not a test dependency

    ctx = gl_context()
    try:
        n = uv.shape[1]
        width = min(n, 64)
        height = -(-n // width)
        pad = width * height - n

        def grid(rows):
            rows = np.concatenate([np.asarray(rows, np.float32), np.zeros((4 - len(rows), n))])
            rows = np.pad(rows, ((0, 0), (0, pad)))
            return np.ascontiguousarray(rows.T.reshape(height, width, 4), np.float32)

        first = ctx.texture((width, height), 4, grid([uv[0], uv[1], d[0, 0], d[0, 1]]).tobytes(),
                            dtype="f4")
        second = ctx.texture((width, height), 4, grid([d[1, 0], d[1, 1]]).tobytes(), dtype="f4")
        for t in (first, second):
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        image = gl_texture(ctx, texels, filter_name, wrap)
        program = ctx.program(vertex_shader=_QUAD_VERTEX, fragment_shader=_GRAD_FRAGMENT)
        program["image"] = 0
        program["coordinates"] = 1
        program["coordinates_dy"] = 2
        image.use(0)
        first.use(1)
        second.use(2)
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32)
        vao = ctx.vertex_array(program, [(ctx.buffer(quad.tobytes()), "2f", "corner")])
        target = ctx.framebuffer([ctx.renderbuffer((width, height), 4, dtype="f4")])
        target.use()
        ctx.viewport = (0, 0, width, height)
        vao.render(moderngl.TRIANGLE_STRIP)
        out = np.frombuffer(target.read(components=4, dtype="f4"), np.float32)
        out = out.reshape(height * width, 4)[:n].T
        return out[: texels.shape[-1]]
    finally:
        ctx.release()


_MESH_VERTEX = """
#version 330
uniform mat4 mvp;
in vec3 position;
in vec2 uv;
out vec2 v_uv;
void main() { gl_Position = mvp * vec4(position, 1.0); v_uv = uv; }
"""

_MESH_FRAGMENT = """
#version 330
uniform sampler2D image;
uniform int mode;  // 0: the interpolated uv, 1: the texture sampled there
in vec2 v_uv;
out vec4 colour;
void main() {
    colour = mode == 0 ? vec4(v_uv, float(gl_PrimitiveID), 1.0) : texture(image, v_uv);
}
"""


def gl_render_mesh(camera, vertices, faces, uvs, texels=None, filter_name="bilinear", wrap=True):
    """OpenGL's image of the mesh (corners unshared: `uvs` `(F, 3, 2)`), depth-tested: with
    `texels` None, `(3, H, W)` = interpolated `(u, v)` and the face id (-1 uncovered);
    else `(C, H, W)` the texture sampled at the interpolated `uv` with OpenGL's own
    derivatives. Row 0 at the top, as jaxnorm's images."""
    moderngl = pytest.importorskip("moderngl")  # the bench extra: a peer, not a test dependency

    ctx = gl_context()
    try:
        corners = np.asarray(vertices, np.float32)[np.asarray(faces)].reshape(-1, 3)
        corner_uv = np.asarray(uvs, np.float32).reshape(-1, 2)
        data = np.concatenate([corners, corner_uv], 1).astype(np.float32)
        program = ctx.program(vertex_shader=_MESH_VERTEX, fragment_shader=_MESH_FRAGMENT)
        # OpenGL takes column-major matrices: the transpose of the row-major numpy array.
        program["mvp"].write(np.asarray(camera.matrix(), np.float32).T.copy().tobytes())
        program["mode"] = 0 if texels is None else 1
        if texels is not None:
            gl_texture(ctx, texels, filter_name, wrap).use(0)
            program["image"] = 0
        vao = ctx.vertex_array(program, [(ctx.buffer(data.tobytes()), "3f 2f", "position", "uv")])
        size = (camera.width, camera.height)
        target = ctx.framebuffer(
            [ctx.renderbuffer(size, 4, dtype="f4")], ctx.depth_renderbuffer(size)
        )
        target.use()
        ctx.viewport = (0, 0, *size)
        target.clear(0.0, 0.0, -1.0, 0.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        vao.render(moderngl.TRIANGLES)
        out = np.frombuffer(target.read(components=4, dtype="f4"), np.float32)
        out = out.reshape(camera.height, camera.width, 4)[::-1]  # OpenGL's row 0 is the bottom
        out = np.moveaxis(out, -1, 0)
        return out[:3] if texels is None else out[: np.shape(texels)[-1]]
    finally:
        ctx.release()
