"""`jaxnorm render`: render a mesh with one method, benchmark it, or compare every method."""

import argparse
import contextlib
import math
import os
import sys

from . import CommandError
from .methods import parse_interpolator


def _vector(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,z numbers; got {text!r}") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected three finite numbers x,y,z; got {text!r}")
    return values


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "render",
        help="render a mesh with Phong shading and a chosen normal method",
        description=(
            "Render MESH (any file trimesh loads) or a built-in mesh with the scanline Phong "
            "renderer. Conventions follow OpenGL (gluLookAt, gluPerspective, glOrtho). Without "
            "--eye and --target the camera frames the mesh's bounding sphere (printed as the "
            "flags that repeat it); without --light a light follows the camera."
        ),
    )
    parser.add_argument("mesh", nargs="?", help="mesh file (OBJ, PLY, STL, GLB, ...)")
    parser.add_argument(
        "--builtin",
        metavar="NAME[:DETAIL]",
        help="built-in mesh: icosphere:N, uv_sphere:N, torus:N, capsule:N, box",
    )
    parser.add_argument("--width", type=int, default=256)
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument(
        "--eye",
        type=_vector,
        default=None,
        metavar="X,Y,Z",
        help="camera position (default: framed, see --direction; with only --target, 0,0,3)",
    )
    parser.add_argument(
        "--target",
        type=_vector,
        default=None,
        metavar="X,Y,Z",
        help="point looked at (default: the mesh's centre; with only --eye, 0,0,0)",
    )
    parser.add_argument(
        "--direction",
        type=_vector,
        default=None,
        metavar="X,Y,Z",
        help="framed camera: direction from the mesh's centre to the eye (default: 0,0,1 "
        "turned with --up, i.e. 0,0,1 for up 0,1,0 and 0,-1,0 for up 0,0,1; or the normal "
        "of a flat mesh that it sees edge-on)",
    )
    parser.add_argument(
        "--up",
        type=_vector,
        default=(0.0, 1.0, 0.0),
        metavar="X,Y,Z",
        help="the world's up direction, up in the picture (default 0,1,0; the default view "
        "direction and the --views turntable follow it)",
    )
    parser.add_argument("--fov-y", type=float, default=45.0, metavar="DEG")
    parser.add_argument(
        "--near", type=float, default=None, help="default: from the mesh (framed), else 0.1"
    )
    parser.add_argument(
        "--far", type=float, default=None, help="default: from the mesh (framed), else 100"
    )
    parser.add_argument(
        "--ortho",
        type=float,
        nargs="?",
        const=0.0,
        default=None,
        metavar="SCALE",
        help="orthographic camera of half-height SCALE (world units); --ortho alone fits the "
        "framed mesh",
    )
    parser.add_argument(
        "--light",
        type=_vector,
        default=None,
        metavar="X,Y,Z",
        help="point light position (default: above and right of the eye, following it)",
    )
    parser.add_argument(
        "--directional", action="store_true", help="--light is a direction towards the light"
    )
    parser.add_argument(
        "--views",
        type=int,
        default=0,
        metavar="N",
        help="render N views around the mesh (a turntable about --up) into one sheet",
    )
    parser.add_argument(
        "--method",
        default="linear",
        metavar="NAME[:OPTION]",
        help="normal method: a label as `jaxnorm demo` lists it (e.g. dichotomy[eq9]) or "
        "NAME:OPTION (dichotomy:eq9, quadratic:0.681/-0.119/0.014, spherical_recurrence:64)",
    )
    parser.add_argument("--ka", type=float, default=0.1)
    parser.add_argument("--kd", type=float, default=0.7)
    parser.add_argument("--ks", type=float, default=0.4)
    parser.add_argument("--shininess", type=float, default=32.0)
    parser.add_argument(
        "--albedo",
        type=_vector,
        default=None,
        metavar="R,G,B",
        help="surface colour (default: the file's vertex colours if it has some, else "
        "0.8,0.8,0.8; given, it replaces them)",
    )
    parser.add_argument(
        "--texture",
        default=None,
        metavar="IMAGE",
        help="albedo texture image (PNG, JPEG, ...), replacing the file's diffuse map; the "
        "mesh file must have texture coordinates",
    )
    parser.add_argument(
        "--no-materials",
        action="store_true",
        help="ignore the mesh file's materials and textures (MTL, glTF); by default they are "
        "read",
    )
    parser.add_argument("--shading", choices=("phong", "blinn-phong"), default="phong")
    parser.add_argument(
        "--no-antialias",
        action="store_true",
        help="skip silhouette antialiasing (the aliased image, as OpenGL draws it)",
    )
    parser.add_argument("--cull", choices=("none", "back", "front"), default="none")
    parser.add_argument(
        "--normals",
        default=None,
        help="normals: vertex (the default: the file's own, as stored; computed only where "
        "it has none), or recomputed: uniform, area, angle, face, or a crease angle in "
        "degrees",
    )
    parser.add_argument("-o", "--output", default="render.png", help="PNG path")
    parser.add_argument("--npy", default=None, help="also save the raw float image (H, W, 3)")
    parser.add_argument(
        "--bench",
        type=int,
        default=0,
        metavar="N",
        help="time N renders after compiling; print JSON timings",
    )
    parser.add_argument(
        "--compare",
        action="store_true",
        help="render every method; write a sheet of images and error heat maps vs linear",
    )
    parser.add_argument(
        "--methods",
        default=None,
        metavar="A,B,...",
        help="with --compare: the methods to show (default: every method variant of the paper, "
        "with the printed polynomial factors)",
    )
    parser.set_defaults(func=run)


def _scene(args):
    """Mesh, camera, light and material; the cheap checks (sizes, values, memory of the
    pixel buffers) before the mesh is read, the camera and light that depend on it after."""
    import jaxnorm
    from jaxnorm._io import BUILTIN_MESHES
    from jaxnorm._memory import check_memory, render_memory

    if (args.mesh is None) == (args.builtin is None):
        raise ValueError("Give exactly one of MESH (a file) or --builtin NAME[:DETAIL].")
    framed = args.eye is None and args.target is None
    if not framed and args.direction is not None:
        raise CommandError(
            "--direction places a framed camera; it cannot be combined with --eye/--target."
        )
    if not framed and args.ortho == 0.0:
        raise CommandError("--ortho without SCALE fits a framed camera; give SCALE with --eye.")
    if args.views < 0:
        raise CommandError(f"--views must be >= 0; got {args.views}.")
    if args.views and (args.bench or args.compare):
        raise CommandError("--views cannot be combined with --bench or --compare.")
    if args.texture is not None and args.albedo is not None:
        raise CommandError(
            "--texture and --albedo both set the surface colour; give one of them."
        )
    if args.texture is not None and args.mesh is None:
        raise CommandError(
            "--texture needs a mesh file with texture coordinates; the built-in meshes have "
            "none."
        )
    if args.texture is not None:
        _check_texture_path(args.texture)
    # An explicit camera (OpenGL-like defaults for what is not given); for a framed one, a
    # stand-in that checks the image size and lens before the mesh is read.
    near = 0.1 if args.near is None else args.near
    if framed and args.near is None and args.far is not None and 0 < args.far <= near:
        near = args.far / 2  # the framed near plane is checked against --far at the end
    camera = jaxnorm.Camera(
        (0.0, 0.0, 3.0) if args.eye is None else args.eye,
        (0.0, 0.0, 0.0) if args.target is None else args.target,
        args.up if not framed else (0.0, 1.0, 0.0),
        width=args.width,
        height=args.height,
        fov_y=args.fov_y,
        near=near,
        far=(100.0 if not framed else max(100.0, 2 * near)) if args.far is None else args.far,
        ortho_scale=args.ortho or None,
    )
    light = None
    if args.light is not None:
        light = jaxnorm.Light(args.light, directional=args.directional)
    albedo = (0.8, 0.8, 0.8) if args.albedo is None else args.albedo
    material = jaxnorm.Material(args.ka, args.kd, args.ks, args.shininess, albedo)
    if args.builtin is not None:
        source = args.builtin
        if source.partition(":")[0] not in BUILTIN_MESHES:
            raise ValueError(
                f"Unknown built-in mesh {source!r}; choose one of {', '.join(BUILTIN_MESHES)}."
            )
    else:
        source = args.mesh
    # The pixel buffers alone, before the mesh is built (`builtin_mesh` checks its own size)
    # or read.
    views = max(args.views, 1)
    check_memory(
        f"A {args.width}x{args.height} render" + (f" of {views} views" if views > 1 else ""),
        views * render_memory(args.width, args.height, 0),
        "lower --width/--height" + (" or --views" if views > 1 else ""),
    )
    normals = args.normals
    if normals is not None:
        try:
            normals = float(normals)
        except ValueError:
            pass
    # --albedo replaces the file's own colours.
    mesh = jaxnorm.load_mesh(source, normals=normals, colours=args.albedo is None)
    if mesh.num_faces == 0:  # the loaders refuse such files; a guard for what else may come
        raise CommandError(f"{source}: the mesh has no faces; there is nothing to render.")
    mesh, maps = _appearance(args, mesh)
    if maps:
        albedo = None if args.albedo is None else args.albedo  # white under an albedo map
        material = jaxnorm.Material(
            args.ka, args.kd, args.ks, args.shininess, albedo, **maps
        )
    if framed:
        camera = _framed_camera(args, mesh)
    if light is None:
        light = jaxnorm.Light.following(camera, directional=args.directional)
    return mesh, camera, light, material


def _check_texture_path(path: str) -> None:
    """--texture names an existing file (checked before any work; its content when read)."""
    if os.path.isdir(path):
        raise CommandError(f"--texture {path!r} is a directory, not an image.")
    if not os.path.exists(path):
        raise CommandError(f"--texture {path!r} does not exist.")


def _appearance(args, mesh):
    """The mesh file's materials and the --texture image, as `(mesh, maps)`: `maps` the
    keyword arguments of `jaxnorm.Material`'s texture maps (`albedo_map`, `specular_map`,
    `shininess_map`, `normal_map`, each a trilinear, wrapping `jaxnorm.Texture`).

    The file's materials are read (`jaxnorm.load_materials`) unless --no-materials or
    --albedo; their notes (a missing MTL or texture file, a dropped alpha channel) are
    printed. Each face gets its material's diffuse colour (`Kd`, glTF's base colour factor)
    as `Mesh.colours` where the file has no vertex colours: the albedo map multiplies it, as
    MTL's `map_Kd` multiplies `Kd`. The renderer takes one set of maps per picture: a map is
    applied when every face shares it (one textured material, as most files have), else a
    note says it is not. --texture (read by `read_texture`, flipped so that its bottom row
    is at v = 0, as OBJ's and glTF's texture coordinates expect) replaces the albedo map."""
    import numpy as np

    import jaxnorm
    from jaxnorm._materials import read_texture

    materials = None
    if args.mesh is not None and not args.no_materials and args.albedo is None:
        try:
            materials = jaxnorm.load_materials(args.mesh)
        except ValueError as error:
            raise CommandError(
                f"{error} (--no-materials renders without the file's materials)"
            ) from None
        for note in materials.notes:
            print(f"jaxnorm render: note: {note}", file=sys.stderr)
    texels = {}
    if args.texture is not None:
        if mesh.uvs is None:
            raise CommandError(
                f"--texture {args.texture!r}: the mesh {args.mesh!r} has no texture "
                "coordinates (OBJ vt, PLY s t, glTF TEXCOORD_0) to map it with."
            )
        try:
            texels["albedo_map"] = read_texture(args.texture, channels=3)
        except ValueError as error:
            raise CommandError(f"--texture: {error}") from None
    if materials is not None and materials.materials:
        used = sorted(set(materials.face_material.tolist()) - {-1})
        unassigned = bool(np.any(materials.face_material < 0))
        for field, name in _MAP_FIELDS.items():
            arrays = [getattr(materials.materials[k], name) for k in used]
            present = [a for a in arrays if a is not None]
            if not present or field in texels:
                continue
            if mesh.uvs is None:  # load_materials' note says so
                continue
            shared = all(a is not None and a.shape == present[0].shape
                         and np.array_equal(a, present[0]) for a in arrays)
            if shared and not unassigned:
                texels[field] = present[0]
            else:
                print(
                    f"jaxnorm render: note: the file's {name}s differ between its materials "
                    "(or some faces have none); the renderer takes one per picture, so they "
                    "are not applied",
                    file=sys.stderr,
                )
        if mesh.colours is None and any(m.diffuse is not None for m in materials.materials):
            mesh = jaxnorm.Mesh(
                mesh.vertices,
                mesh.faces,
                mesh.normals,
                mesh.opposite,
                colours=materials.face_colours(),
                uvs=mesh.uvs,
            )
    maps = {}
    for field, values in texels.items():
        texture = jaxnorm.Texture(values, jaxnorm.Trilinear(), jaxnorm.Wrap())
        maps[field] = jaxnorm.NormalMap(texture) if field == "normal_map" else texture
    return mesh, maps


# `jaxnorm.Material`'s map arguments and the `SurfaceMaterial` fields they come from.
_MAP_FIELDS = {
    "albedo_map": "diffuse_map",
    "specular_map": "specular_map",
    "shininess_map": "shininess_map",
    "normal_map": "normal_map",
}


def _number(value) -> str:
    """The shortest text that reads back as the same float32 (`0.1`, `2.5e+20`)."""
    import numpy as np

    return str(np.float32(value) + np.float32(0))  # + 0: no "-0.0"


def _framed_camera(args, mesh):
    """`Camera.framing` of the mesh with the command line's size and lens, printed as the
    flags that repeat it, and built from those printed numbers (so that repeating them gives
    the same picture)."""
    import numpy as np

    import jaxnorm
    from jaxnorm._camera import bounding_sphere, default_direction, framing_direction

    framing = jaxnorm.Camera.framing(
        mesh,
        width=args.width,
        height=args.height,
        direction=args.direction,
        up=args.up,
        fov_y=args.fov_y,
        orthographic=args.ortho is not None,
    )
    values = {
        "--eye": ",".join(_number(v) for v in np.asarray(framing.eye)),
        "--target": ",".join(_number(v) for v in np.asarray(framing.target)),
        "--up": ",".join(_number(v) for v in np.asarray(framing.up)),
        "--fov-y": _number(args.fov_y),
        "--near": _number(framing.near if args.near is None else args.near),
        "--far": _number(framing.far if args.far is None else args.far),
    }
    if args.ortho is not None:
        values["--ortho"] = _number(framing.ortho_scale if args.ortho == 0 else args.ortho)

    def vector(text):
        return tuple(float(v) for v in text.split(","))

    # Built (and so checked: a --far below the framed near plane is refused) before the
    # flags are printed, so that refused input prints nothing.
    camera = jaxnorm.Camera(
        vector(values["--eye"]),
        vector(values["--target"]),
        vector(values["--up"]),
        width=args.width,
        height=args.height,
        fov_y=float(args.fov_y),
        near=float(values["--near"]),
        far=float(values["--far"]),
        ortho_scale=float(values["--ortho"]) if "--ortho" in values else None,
    )
    centre, radius = bounding_sphere(mesh)
    flags = " ".join(f"{name} {value}" for name, value in values.items())
    print(f"camera (framing the mesh's bounding sphere, radius {radius:.6g}): {flags}")
    # float32 vertices far from the origin, relative to the mesh's size, are coarse: the
    # shading then shows the rounding as speckles.
    step = float(np.spacing(np.float32(np.max(np.abs(centre)))))
    if step > 1e-3 * radius:
        print(
            f"jaxnorm render: note: the mesh is small for its distance from the origin: float32 "
            f"coordinates there are {step:.3g} apart, {100 * step / radius:.2g} % of its radius; "
            "translate it towards the origin for a clean picture",
            file=sys.stderr,
        )
    default = default_direction(args.up)
    if args.direction is None:
        direction = framing_direction(mesh, up=args.up)
        if not np.array_equal(direction, default):
            print(
                f"jaxnorm render: note: the mesh is flat and the default direction "
                f"{_shown(default)} sees it edge-on; looking along its normal "
                f"{_shown(direction)} instead (--direction chooses)",
                file=sys.stderr,
            )
    else:
        direction = np.asarray(args.direction, np.float64)
    up = np.asarray(args.up, np.float64)
    if np.linalg.norm(np.cross(up / np.linalg.norm(up), np.asarray(camera.up))) > 1e-6:
        seen = _shown(direction / np.linalg.norm(direction))
        print(
            f"jaxnorm render: note: the view direction {seen} is along --up {_shown(up)}, "
            "which therefore cannot be up in the picture (a view from above or below); its up "
            f"is {_shown(np.asarray(camera.up))} instead (--direction or --up choose another)",
            file=sys.stderr,
        )
    return camera


def _shown(vector) -> str:
    """A direction as the command line writes it: `0,-1,0` (4 significant digits, no -0)."""
    return ",".join(f"{float(v) + 0.0:.4g}" for v in vector)


def _capacities(mesh, camera, cull: str):
    """The renderer's work-list sizes for the renders of one scene: `None` where the native
    rasterizer is available (it has no work lists; `render` sizes what it needs, without a
    counting pre-pass, and refuses a render too large for memory with its estimate); else
    `jaxnorm.capacities`, computed once for every render of the scene (it refuses, with its
    estimate, a render that would not fit in memory)."""
    import jaxnorm

    if jaxnorm.renderer.native_status()[0]:
        return None
    return jaxnorm.capacities(mesh, camera, cull=cull)


def method_from_spec(spec: str, option: str = "--method"):
    """A method label or `NAME:OPTION` (see `jaxnorm._cli.methods`) to a method object; errors
    name `option` (the command-line option the spec came from)."""
    try:
        return parse_interpolator(spec)
    except ValueError as error:
        raise ValueError(f"{option} {spec!r}: {error}") from None


def _check_outputs(args) -> None:
    """-o and --npy, before any work."""
    from ._outputs import check_output_path

    if args.compare:
        from matplotlib.backend_bases import FigureCanvasBase

        formats = tuple("." + ext for ext in FigureCanvasBase.get_supported_filetypes())
    else:
        formats = _IMAGE_FORMATS
    check_output_path("-o/--output", args.output, formats)
    if args.npy:
        # numpy.save appends .npy to a name without it
        npy = args.npy if args.npy.endswith(".npy") else args.npy + ".npy"
        check_output_path("--npy", npy, (".npy",))
        if os.path.abspath(npy) == os.path.abspath(args.output):
            raise ValueError(f"-o and --npy name the same file {npy!r}; give two names.")


# Extensions Pillow writes an RGB image to (its format is chosen by the extension).
_IMAGE_FORMATS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".ppm", ".tga")


def _save_image(path: str, image) -> None:
    """Write a linear RGB `(H, W, 3)` float image as 8-bit (clipped to [0, 1], rounded; no
    gamma curve) with Pillow."""
    import numpy as np
    from PIL import Image

    pixels = np.clip(np.asarray(image, dtype=np.float64), 0, 1)
    Image.fromarray(np.round(pixels * 255).astype(np.uint8)).save(path)


@contextlib.contextmanager
def _quick_compiling():
    """XLA's quick compilation (`jax_disable_most_optimizations`: no LLVM optimisation) within
    the block: for programs run once, as a single image's, compiling is most of the time
    (the render's program compiles in about 40 % of the time and runs some ten times
    slower, still in milliseconds; measured in `experiments/bench_first_frame.py`). The
    setting is put back afterwards (a caller's later programs compile as before)."""
    import jax

    previous = jax.config.read("jax_disable_most_optimizations")
    jax.config.update("jax_disable_most_optimizations", True)
    try:
        yield
    finally:
        jax.config.update("jax_disable_most_optimizations", previous)


def run(args: argparse.Namespace) -> int:
    from jaxnorm._xla_cpu import classic_emitters

    # Programs that run once (an image, a method's image) compile faster with XLA's classic
    # emitters; a benchmark's warm frames and the views' batch keep XLA's defaults.
    once = not args.bench and not args.views
    with classic_emitters() if once else contextlib.nullcontext():
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    import jaxnorm

    if args.bench < 0:
        raise ValueError(f"--bench must be >= 0; got {args.bench}.")
    _check_outputs(args)
    if args.compare:
        methods = _compare_methods(args)
        with _quick_compiling():  # the scene's and each method's image's programs run once
            mesh, camera, light, material = _scene(args)
            return _compare(args, mesh, camera, light, material, methods)
    method = method_from_spec(args.method)
    with _quick_compiling():  # reading the mesh, its normals, the camera and light: once
        mesh, camera, light, material = _scene(args)
    options = _render_options(args)
    if args.views:
        return _views(args, mesh, camera, light, material, method, options)
    with _quick_compiling():  # one image: its programs run once
        caps = _capacities(mesh, camera, args.cull)
        result = jaxnorm.render(mesh, camera, light, material, method, capacities=caps, **options)
    _save_image(args.output, result.image)
    if args.npy:
        np.save(args.npy, np.asarray(result.image))
    covered = int(np.count_nonzero(np.asarray(result.coverage)))  # on the host: no program
    print(
        f"wrote {args.output}: {args.width}x{args.height}, {mesh.num_faces} faces, "
        f"{int(result.num_fragments)} fragments, {covered} pixels covered, "
        f"method {args.method}"
    )
    if covered == 0 and mesh.num_faces:
        print(
            "jaxnorm render: note: no pixel is covered: the mesh lies outside the view "
            "(check --eye, --target, --near, --far and the mesh's size and position)",
            file=sys.stderr,
        )
    if args.bench:
        from fitting import to_json

        print(to_json(bench(mesh, camera, light, material, method, args.bench, options)))
    return 0


def turntable(camera, count: int):
    """`count` cameras like `camera`, its eye turned about the axis through the target along
    `camera.up` by `360 k / count` degrees (`k = 0 .. count - 1`; view 0 is `camera`), stacked
    into one batched `Camera` for `render_views`."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    import jaxnorm

    eye, target, up = (np.asarray(v, np.float64) for v in (camera.eye, camera.target, camera.up))
    axis = up / np.linalg.norm(up)
    offset = eye - target
    views = []
    for k in range(count):
        angle = 2 * np.pi * k / count
        # Rodrigues' rotation of the eye's offset about the axis.
        turned = (
            offset * np.cos(angle)
            + np.cross(axis, offset) * np.sin(angle)
            + axis * (axis @ offset) * (1 - np.cos(angle))
        )
        views.append(
            jaxnorm.Camera(
                target + turned,
                target,
                up,
                width=camera.width,
                height=camera.height,
                fov_y=camera.fov_y,
                near=camera.near,
                far=camera.far,
                ortho_scale=camera.ortho_scale if camera.orthographic else None,
            )
        )
    return jax.tree_util.tree_map(lambda *v: jnp.stack(v), *views)


def _views(args, mesh, camera, light, material, method, options) -> int:
    """--views N: a turntable through `render_views` (one program for every view), tiled
    into one sheet of ceil(sqrt(N)) columns, view 0 at the top left, row by row."""
    import numpy as np

    import jaxnorm

    cameras = turntable(camera, args.views)
    # The default light follows each view; a --light stays where it is in the world.
    lights = jaxnorm.Light.following if args.light is None else light
    if args.light is None and args.directional:
        lights = _directional_following
    result = jaxnorm.render_views(mesh, cameras, lights, material, method, **options)
    images = np.asarray(result.image)
    columns = math.ceil(math.sqrt(args.views))
    rows = math.ceil(args.views / columns)
    h, w = args.height, args.width
    sheet = np.zeros((rows * h, columns * w, 3), images.dtype)
    for k, image in enumerate(images):
        r, c = divmod(k, columns)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = image
    _save_image(args.output, sheet)
    if args.npy:
        np.save(args.npy, images)
    covered = np.asarray(result.coverage).sum(axis=(1, 2))
    print(
        f"wrote {args.output}: {args.views} views of {w}x{h} in a {columns}x{rows} sheet, "
        f"{mesh.num_faces} faces, pixels covered per view {covered.tolist()}, "
        f"method {args.method}"
    )
    edge_on = _edge_on_views(mesh, cameras)
    if edge_on:
        print(
            f"jaxnorm render: note: views {edge_on} (counting from 0) see the flat mesh "
            "edge-on (their view direction within 15 degrees of its plane), so little or none "
            "of it shows (--up sets the turntable's axis)",
            file=sys.stderr,
        )
    empty = [k for k in np.flatnonzero(covered == 0).tolist() if k not in edge_on]
    if empty and mesh.num_faces:
        print(
            f"jaxnorm render: note: views {empty} (counting from 0) cover no pixel: the mesh "
            "lies outside them (check --eye, --target, --near, --far)",
            file=sys.stderr,
        )
    return 0


def _edge_on_views(mesh, cameras) -> list[int]:
    """The views (batched `cameras`) that see a flat mesh edge-on; none for a mesh that is
    not flat."""
    import numpy as np

    from jaxnorm._camera import flat_normal, is_edge_on

    try:
        normal = flat_normal(mesh)
    except ValueError:  # nothing to see at all (a point or a line): said elsewhere
        return []
    if normal is None:
        return []
    offsets = np.asarray(cameras.eye, np.float64) - np.asarray(cameras.target, np.float64)
    return [k for k, offset in enumerate(offsets) if is_edge_on(normal, offset)]


def _directional_following(camera):
    import jaxnorm

    return jaxnorm.Light.following(camera, directional=True)


def _render_options(args) -> dict:
    """The `render` keyword options the command line selects (shading names to models)."""
    import jaxnorm

    models = {"phong": jaxnorm.Phong, "blinn-phong": jaxnorm.BlinnPhong}
    return dict(
        shading=models[args.shading](), cull=args.cull, antialias=not args.no_antialias
    )


def bench(mesh, camera, light, material, method, repeats: int, options: dict) -> dict:
    """Compile time, forward and gradient medians (ms), fragments and peak memory of one scene.

    The gradient is of the mean image with respect to the light position. Mesh and camera are
    arguments of the compiled functions (not constants folded into them)."""
    import jax

    import jaxnorm

    caps = _capacities(mesh, camera, options.get("cull", "none"))

    def forward(mesh, camera, position):
        lights = jaxnorm.Light(position, light.colour, directional=light.directional)
        return jaxnorm.render(mesh, camera, lights, material, method, capacities=caps, **options)

    def image(mesh, camera, position):
        return forward(mesh, camera, position).image

    def gradient(mesh, camera, position):
        return jax.grad(lambda p: image(mesh, camera, p).mean())(position)

    fwd_compile_s, fwd_s = _time_compiled(image, (mesh, camera, light.position), repeats)
    grad_compile_s, grad_s = _time_compiled(gradient, (mesh, camera, light.position), repeats)
    fragments = int(forward(mesh, camera, light.position).num_fragments)
    peak = _peak_rss_mb()
    return {
        "compile_s": round(fwd_compile_s, 3),
        "forward_ms_median": round(1000 * fwd_s, 3),
        "grad_ms_median": round(1000 * grad_s, 3),
        "grad_compile_s": round(grad_compile_s, 3),
        "fragments": fragments,
        "peak_rss_mb": None if peak is None else round(peak, 1),
    }


def _time_compiled(fn, args: tuple, repeats: int) -> tuple[float, float]:
    """(compile seconds, median seconds per call) of `jax.jit(fn)(*args)`: compiled apart
    with `.lower(...).compile()`, one warm-up call, each call blocked until ready."""
    import statistics
    import time

    import jax

    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    jax.block_until_ready(compiled(*args))
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        samples.append(time.perf_counter() - start)
    return compile_s, statistics.median(samples)


def _peak_rss_mb() -> float | None:
    """Peak resident memory of this process in MiB; None where `resource` (POSIX) is missing."""
    try:
        import resource
    except ImportError:
        return None
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _compare_methods(args) -> dict:
    """{label: method} of the --compare sheet, linear (the reference) first."""
    import jaxnorm
    from jaxnorm.paper import INTERPOLATORS

    methods = list(INTERPOLATORS)
    if args.methods:
        names = [name.strip() for name in args.methods.split(",") if name.strip()]
        if not names:
            raise ValueError("--methods is empty; give method names separated by commas.")
        methods = [method_from_spec(name, "--methods") for name in names]
    methods = [jaxnorm.Linear()] + [m for m in methods if m.label != "linear"]
    return {m.label: m for m in methods}


def _compare(args, mesh, camera, light, material, methods: dict) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    import jaxnorm
    from jaxnorm.paper import angle_degrees
    from jaxnorm.paper import psnr as image_psnr

    names = list(methods)
    options = _render_options(args)
    caps = _capacities(mesh, camera, args.cull)
    results = {
        name: jaxnorm.render(mesh, camera, light, material, method, capacities=caps, **options)
        for name, method in methods.items()
    }
    reference = results["linear"]
    covered = np.asarray(reference.coverage)
    ref_image = np.asarray(reference.image, dtype=np.float64)
    ref_normal = np.asarray(reference.normal, dtype=np.float64)
    rows = []
    errors = {}
    for name in names:
        image = np.asarray(results[name].image, dtype=np.float64)
        normal = np.asarray(results[name].normal, dtype=np.float64)
        error = np.abs(np.clip(image, 0, 1) - np.clip(ref_image, 0, 1)).max(axis=-1)
        psnr = image_psnr(image, ref_image)
        angle = angle_degrees(normal, ref_normal)
        angle = angle[covered] if covered.any() else np.zeros(1)
        length = np.linalg.norm(normal, axis=-1)[covered] if covered.any() else np.ones(1)
        rows.append(
            (name, psnr, float(angle.max()), float(np.abs(length - 1).max()), float(error.max()))
        )
        errors[name] = error
    print(f"{'method':<22} {'PSNR dB':>9} {'max angle deg':>14} {'max |len-1|':>12} {'max err':>9}")
    for name, psnr, angle, length, err in rows:
        print(f"{name:<22} {psnr:>9.2f} {angle:>14.4g} {length:>12.3g} {err:>9.3g}")
    columns = min(len(names), 5)
    blocks = -(-len(names) // columns)
    figure, axes = plt.subplots(
        2 * blocks,
        columns,
        figsize=(2.3 * columns + 1.2, 4.6 * blocks + 0.4),
        squeeze=False,
        layout="constrained",
    )
    for axis in axes.ravel():
        axis.set_axis_off()
    top = max(max(float(e.max()) for e in errors.values()), 2e-6)
    norm = matplotlib.colors.LogNorm(vmin=1e-6, vmax=top)
    for k, (name, psnr, angle, _, err) in enumerate(rows):
        image_axis = axes[2 * (k // columns), k % columns]
        error_axis = axes[2 * (k // columns) + 1, k % columns]
        image_axis.imshow(np.clip(np.asarray(results[name].image), 0, 1))
        image_axis.set_title(name, fontsize=9)
        shown = error_axis.imshow(np.maximum(errors[name], 1e-6), cmap="inferno", norm=norm)
        label = "reference" if name == "linear" else f"PSNR {psnr:.1f} dB\nmax {angle:.3g} deg"
        error_axis.set_title(label, fontsize=8)
    figure.colorbar(shown, ax=axes.ravel().tolist(), shrink=0.6, label="|RGB - linear|")
    figure.suptitle(
        f"{mesh.num_faces} faces, {args.width}x{args.height}: each method vs linear", fontsize=10
    )
    figure.savefig(args.output, dpi=110)
    plt.close(figure)
    print(f"wrote {args.output}")
    return 0
