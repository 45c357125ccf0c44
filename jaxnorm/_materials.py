"""A mesh file's materials: the colours, shininess and texture images it names (OBJ + MTL,
glTF/GLB, PLY's `TextureFile` comment), read into host numpy arrays for the renderer.

Texture images follow `Mesh.uvs`'s OpenGL convention: `texels[0]` is the row at `v = 0`,
which is an image file's **bottom** row (OBJ's and, after the loaders flip `v`, glTF's
convention, and what OpenGL's `glTexImage2D` receives from a file read top row first and
flipped). So texel row `floor(v H)` and column `floor(u W)` of the array are the image pixel
at row `H - 1 - floor(v H)` from the top, column `floor(u W)`, of the file as stored.
"""

import dataclasses
import os

import numpy as np

from ._io import read_mesh_file_cached
from ._memory import check_memory


@dataclasses.dataclass(frozen=True, eq=False)
class SurfaceMaterial:
    """One material of a mesh file (host data, not traced).

    **Fields:**

    - `name`: the file's name for it (`newmtl`, glTF `material.name`, or `"material k"`).
    - `diffuse`: `(3,)` float32 diffuse colour (MTL `Kd`, glTF `baseColorFactor`'s RGB), or
      `None` when the file gives none (the renderer's `Material.albedo` then applies).
    - `specular`: `(3,)` float32 (MTL `Ks`), or `None`.
    - `shininess`: float (MTL `Ns`, the Phong exponent), or `None`.
    - `diffuse_map`: `(H, W, 3)` float32 in `[0, 1]` (MTL `map_Kd`, glTF `baseColorTexture`),
      or `None`. Multiplies `diffuse` (both formats say so).
    - `specular_map`: `(H, W, 3)` (MTL `map_Ks`), or `None`.
    - `shininess_map`: `(H, W, 1)` (MTL `map_Ns`, a scalar map: an RGB file's luminance
      `0.299 R + 0.587 G + 0.114 B`), or `None`.
    - `normal_map`: `(H, W, 3)` tangent-space normal map as stored, each channel in `[0, 1]`
      (`n = 2 texel - 1`; MTL `norm`, or a colour image under `map_Bump` / `bump`, where
      Blender's exporter writes normal maps; glTF `normalTexture`), or `None`.
    - `bump_map`: `(H, W, 1)` height map (a greyscale image under MTL `map_Bump` / `bump`),
      or `None`; `bump_multiplier` its `-bm` value, or `None`.
    - `sources`: `(field, path)` pairs: the file each map was read from (for glTF's embedded
      images, `"<file>.glb (embedded)"`).

    Every image is flipped as the module docstring says (`texels[0]` is the row at `v = 0`).
    Greyscale colour maps are repeated to three channels, palette images expanded, 16-bit
    greyscale read at full precision (divided by 65535), alpha channels dropped (with a note
    in `MeshMaterials.notes`: the renderer has no transparency).
    """

    name: str
    diffuse: np.ndarray | None = None
    specular: np.ndarray | None = None
    shininess: float | None = None
    diffuse_map: np.ndarray | None = None
    specular_map: np.ndarray | None = None
    shininess_map: np.ndarray | None = None
    normal_map: np.ndarray | None = None
    bump_map: np.ndarray | None = None
    bump_multiplier: float | None = None
    sources: tuple[tuple[str, str], ...] = ()

    @property
    def maps(self) -> tuple[str, ...]:
        """The names of the map fields that hold an image."""
        names = ("diffuse_map", "specular_map", "shininess_map", "normal_map", "bump_map")
        return tuple(name for name in names if getattr(self, name) is not None)


@dataclasses.dataclass(frozen=True, eq=False)
class MeshMaterials:
    """The materials of a mesh file, as `load_materials` reads them.

    **Fields:**

    - `materials`: the file's materials, a tuple of `SurfaceMaterial`.
    - `face_material`: `(F,)` int32: face `f` of `load_mesh(path)` has material
      `materials[face_material[f]]`, or none where it is -1 (an OBJ face before any
      `usemtl` or naming a material no MTL file defines, a file without materials).
    - `notes`: one line for each thing that could not be used and what was done instead (a
      missing MTL or texture file: loaded without it; an alpha channel dropped; a map on
      faces without texture coordinates). The command line prints them.
    - `path`: the mesh file.
    """

    materials: tuple[SurfaceMaterial, ...]
    face_material: np.ndarray
    notes: tuple[str, ...]
    path: str

    @property
    def textured(self) -> bool:
        """Whether any material holds a texture image."""
        return any(m.maps for m in self.materials)

    def face_colours(self, default=(0.8, 0.8, 0.8)) -> np.ndarray:
        """`(F, 3, 3)` float32 corner colours of each face's material `diffuse` (`default`
        where the face has no material or its material no diffuse colour), ready for
        `Mesh(..., colours=...)` when no texture is applied."""
        table = np.array(
            [default if m.diffuse is None else m.diffuse for m in self.materials] + [default],
            np.float32,
        ).reshape(-1, 3)
        index = np.where(self.face_material < 0, len(self.materials), self.face_material)
        return np.repeat(table[index][:, None, :], 3, axis=1)


def load_materials(path: str | os.PathLike) -> MeshMaterials:
    """The materials and textures of a mesh file, aligned with `load_mesh(path)`'s faces.

    **Arguments:**

    - `path`: a mesh file (OBJ with its MTL files, GLB/glTF, PLY with a
      `comment TextureFile` line; other formats have no materials: an empty result).

    **Returns:**

    A `MeshMaterials`. OBJ: the `mtllib` files (relative to the OBJ's folder) are read for
    the materials that `usemtl` names, with `Kd`, `Ks`, `Ns`, `map_Kd`, `map_Ks`, `map_Ns`,
    `map_Bump` / `bump`, `norm` (`-bm` is read; options that would change the picture,
    `-o`, `-s`, `-t`, `-mm`, `-cc`, `-imfchan`, `-clamp on`, `-texres`, are not applied and
    said in `notes`); glTF: each
    primitive's material, its `baseColorFactor` and `baseColorTexture`, `normalTexture`.
    Texture coordinates are in `load_mesh(path).uvs`; images are flipped so that
    `texels[0]` is the row at `v = 0` (see `SurfaceMaterial`).

    **Missing files** are not errors: an MTL or texture file that does not exist, or a
    material no MTL defines, is left out with a line in `notes` (the mesh then renders with
    the renderer's `Material` there). A map on faces that have no texture coordinates is
    kept, with a note (its faces sample `(0, 0)`).

    **Errors:** `ValueError`, one line naming the file and the problem, for a file that is
    there but cannot be used: a texture that is a directory, not an image, truncated, of an
    unsupported mode (32-bit integer outside 16-bit range, floats outside `[0, 1]`), larger
    than memory allows; an `mtllib` that names the OBJ itself or a directory; an MTL that is
    not UTF-8 text or holds a malformed statement; the mesh file's own errors (`load_mesh`).

    **Example:**

    ```python
    mesh = jaxnorm.load_mesh("spot.obj")
    materials = jaxnorm.load_materials("spot.obj")
    albedo = materials.materials[0].diffuse_map  # (1024, 1024, 3), texels[0] at v = 0
    ```
    """
    path = os.fspath(path)
    if not os.path.lexists(path):
        raise ValueError(f"Mesh file {path!r} does not exist.")
    stored = read_mesh_file_cached(path)
    source = stored.material_source
    notes: list[str] = []
    if source is None:
        materials: tuple[SurfaceMaterial, ...] = ()
    elif source[0] == "obj":
        materials = _obj_materials(path, source[2], stored.material_names, notes)
    elif source[0] == "gltf":
        by_uri = _gltf_uri_images(path, notes)
        materials = tuple(
            _gltf_material(path, m, k, notes, by_uri) for k, m in enumerate(source[2])
        )
    else:  # ("ply", path, texture file)
        materials = (_ply_material(path, source[2], notes),)
    face_material = np.asarray(stored.face_material, np.int64)
    # Faces whose material is not defined (an OBJ `usemtl` no MTL has) have none.
    defined = np.array([m is not None for m in materials] + [False])
    index = np.where(face_material < 0, len(materials), face_material)
    face_material = np.where(defined[index], face_material, -1).astype(np.int32)
    materials = tuple(
        SurfaceMaterial(name) if m is None else m
        for m, name in zip(materials, stored.material_names, strict=True)
    )
    _note_maps_without_uvs(materials, face_material, stored.uv_given, notes)
    return MeshMaterials(materials, face_material, tuple(notes), path)


def _note_maps_without_uvs(materials, face_material, uv_given, notes: list[str]) -> None:
    for k, material in enumerate(materials):
        if not material.maps:
            continue
        faces = face_material == k
        lacking = faces if uv_given is None else faces & ~uv_given.all(axis=1)
        if lacking.any():
            notes.append(
                f"material {material.name!r} has {', '.join(material.maps)} but "
                f"{int(lacking.sum())} of its {int(faces.sum())} faces have no texture "
                "coordinates; they sample the texture at (0, 0)"
            )


def _obj_materials(path: str, libraries, names, notes: list[str]):
    """`SurfaceMaterial` (or `None`, undefined) for each of an OBJ's `usemtl` `names`."""
    from ._obj import read_mtl, resolve

    folder = os.path.dirname(path)
    defined: dict = {}
    origin: dict[str, str] = {}
    for library in libraries:
        candidates = [library]
        if not os.path.exists(resolve(folder, library)) and " " in library:
            candidates = library.split()  # several files on one line
        for name in candidates:
            mtl = resolve(folder, name)
            if os.path.isdir(mtl):
                raise ValueError(
                    f"Mesh file {path!r}: its mtllib {name!r} is a directory, not an MTL file."
                )
            if os.path.exists(mtl) and os.path.samefile(mtl, path):
                raise ValueError(
                    f"Mesh file {path!r}: its mtllib {name!r} names the OBJ file itself, not "
                    "an MTL file."
                )
            if not os.path.exists(mtl):
                notes.append(f"MTL file {mtl!r} (mtllib of {path!r}) does not exist; "
                             "its materials are not used")
                continue
            try:
                with open(mtl, "rb") as file:
                    text = file.read().decode("utf-8")
                found = read_mtl(text)
            except UnicodeDecodeError as error:
                raise ValueError(
                    f"MTL file {mtl!r} is not UTF-8 text (byte {error.start})."
                ) from None
            except OSError as error:
                raise ValueError(f"MTL file {mtl!r} cannot be read: {error.strerror}.") from None
            except ValueError as error:
                raise ValueError(f"MTL file {mtl!r}: {error}.") from None
            for key, material in found.items():
                defined.setdefault(key, material)
                origin.setdefault(key, mtl)
    result = []
    for name in names:
        material = defined.get(name)
        if material is None:
            where = (
                "the file names no MTL file (mtllib)" if not libraries
                else f"none of its MTL files ({', '.join(libraries)}) defines it"
            )
            notes.append(f"material {name!r} of {path!r}: {where}; its faces use the default "
                         "material")
            result.append(None)
            continue
        result.append(_from_mtl(material, os.path.dirname(origin[name]), notes))
    return tuple(result)


def _from_mtl(material, folder: str, notes: list[str]) -> SurfaceMaterial:
    from ._obj import resolve

    fields: dict = {"name": material.name}
    for key in ("diffuse", "specular"):
        value = getattr(material, key)
        if value is not None:
            fields[key] = np.asarray(value, np.float32)
    fields["shininess"] = material.shininess
    if material.ignored:
        shown = ", ".join(f"{keyword} {option}" for keyword, option in material.ignored)
        notes.append(f"material {material.name!r}: map options not applied: {shown} (the "
                     "maps are used as stored, wrapped)")
    sources = []
    for kind, name in material.maps:
        file = resolve(folder, name)
        channels = 1 if kind == "shininess_map" else 3
        image = read_texture(file, channels=channels, notes=notes, keep_grey=kind == "bump")
        if image is None:
            continue
        field = kind
        if kind in ("bump", "normal"):
            grey = image.shape[-1] == 1
            field = "bump_map" if grey and kind == "bump" else "normal_map"
            if field == "normal_map" and grey:
                image = np.repeat(image, 3, axis=-1)
        if fields.get(field) is None:
            fields[field] = image
            sources.append((field, file))
    fields["bump_multiplier"] = material.bump_multiplier
    fields["sources"] = tuple(sources)
    return SurfaceMaterial(**fields)


def _gltf_material(
    path: str, material, index: int, notes: list[str], by_uri: dict
) -> SurfaceMaterial:
    """A trimesh glTF material (`PBRMaterial`, images decoded by trimesh) as a
    `SurfaceMaterial`: `baseColorFactor`'s RGB, `baseColorTexture`, `normalTexture`; images
    named by `uri` come from `by_uri` (`_gltf_uri_images`)."""
    name = getattr(material, "name", None) or f"material {index}"
    fields: dict = {"name": name}
    factor = getattr(material, "baseColorFactor", None)
    if factor is not None:
        factor = np.asarray(factor, np.float64).reshape(-1)[:3]
        if factor.dtype.kind in "ui" or factor.max(initial=0) > 1:  # trimesh keeps uint8
            factor = factor / 255
        fields["diffuse"] = factor.astype(np.float32)
    sources = []
    files = by_uri.get(name, {})
    for attribute, field in (("baseColorTexture", "diffuse_map"), ("normalTexture", "normal_map")):
        if field in files:
            fields[field], file = files[field]
            sources.append((field, file))
            continue
        image = getattr(material, attribute, None)
        if image is None:
            continue
        label = f"{os.path.basename(path)} (embedded)"
        fields[field] = image_array(image, label, channels=3, notes=notes)
        sources.append((field, label))
    fields["sources"] = tuple(sources)
    return SurfaceMaterial(**fields)


def _gltf_header(path: str) -> dict:
    """The JSON of a `.gltf` file, or of a GLB's first chunk (`{}` where it cannot be read:
    trimesh has read the file already, and its errors were reported)."""
    import json

    try:
        with open(path, "rb") as file:
            data = file.read()
        if data[:4] == b"glTF":
            length = int.from_bytes(data[12:16], "little")
            return json.loads(data[20 : 20 + length])
        return json.loads(data)
    except (OSError, ValueError):
        return {}


def _gltf_uri_images(path: str, notes: list[str]) -> dict:
    """The image files a glTF's materials name by `uri`, read here: trimesh leaves out,
    without a word, those it cannot read (and does not undo a URI's percent escapes, as in
    `skin%20one.png`). A missing one is a note, one that is there but not an image a one-line
    error, as for OBJ textures; embedded images are trimesh's. Returns `{material name:
    {field: (texels, file)}}` for the materials whose name is unique in the file."""
    import urllib.parse

    from ._obj import resolve

    header = _gltf_header(path)
    images, textures = header.get("images", []), header.get("textures", [])
    names = [m.get("name") for m in header.get("materials", [])]
    found: dict = {}
    read: dict = {}
    for material in header.get("materials", []):
        pbr = material.get("pbrMetallicRoughness", {})
        references = (("diffuse_map", pbr.get("baseColorTexture")),
                      ("normal_map", material.get("normalTexture")))
        for field, reference in references:
            try:
                image = images[textures[reference["index"]]["source"]]
            except (TypeError, KeyError, IndexError):
                continue
            uri = image.get("uri")
            if not uri or uri.startswith("data:"):
                continue
            file = resolve(os.path.dirname(path), urllib.parse.unquote(uri))
            if file not in read:
                read[file] = read_texture(file, notes=notes)
            name = material.get("name")
            if read[file] is not None and name and names.count(name) == 1:
                found.setdefault(name, {})[field] = (read[file], file)
    return found


def _ply_material(path: str, texture: str, notes: list[str]) -> SurfaceMaterial:
    from ._obj import resolve

    file = resolve(os.path.dirname(path), texture)
    image = read_texture(file, channels=3, notes=notes)
    if image is None:
        return SurfaceMaterial("texture")
    return SurfaceMaterial("texture", diffuse_map=image, sources=(("diffuse_map", file),))


def read_texture(
    path: str, *, channels: int = 3, notes: list[str] | None = None, keep_grey: bool = False
) -> np.ndarray | None:
    """An image file as a texture: `(H, W, channels)` float32 in `[0, 1]`, flipped so that
    `texels[0]` is the file's bottom row (the row at `v = 0`; see the module docstring).

    **Arguments:**

    - `path`: the image file (any format Pillow reads: PNG, JPEG, TGA, BMP, TIFF, ...).
    - `channels`: 3 (colour: greyscale repeated) or 1 (scalar: an RGB image's luminance
      `0.299 R + 0.587 G + 0.114 B`).
    - `notes`: where to add a line when something is dropped; given, a missing file is a
      note and `None` is returned, else a missing file is an error.
    - `keep_grey`: return a greyscale image with one channel even when `channels` is 3.

    **Errors:** `ValueError`, one line naming the file: a directory, not an image,
    truncated or otherwise unreadable, an unsupported pixel mode, too large for memory.
    """
    from PIL import Image, UnidentifiedImageError

    if os.path.isdir(path):
        raise ValueError(f"Texture file {path!r} is a directory, not an image.")
    if not os.path.exists(path):
        if notes is None:
            raise ValueError(f"Texture file {path!r} does not exist.")
        notes.append(f"texture file {path!r} does not exist; loaded without it")
        return None
    try:
        with open(path, "rb") as file:
            head = file.read(32)
        with Image.open(path) as image:
            width, height = image.size
            check_memory(
                f"Texture file {path!r} ({width}x{height})",
                width * height * 4 * 4,
                "use a smaller texture",
            )
            image.load()
            array = image_array(image, path, channels=channels, notes=notes, keep_grey=keep_grey)
    except UnidentifiedImageError:
        raise ValueError(
            f"Texture file {path!r} is not an image (Pillow cannot identify it)."
        ) from None
    except Image.DecompressionBombError as error:
        raise ValueError(f"Texture file {path!r} is too large to read safely ({error}).") from None
    except OSError as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise ValueError(f"Texture file {path!r} cannot be read ({reason}).") from None
    png16 = head[:8] == b"\x89PNG\r\n\x1a\n" and head[24] == 16 and head[25] in (2, 6)
    if notes is not None and png16:
        notes.append(
            f"texture file {path!r} is 16-bit RGB; Pillow reads it at 8 bits per channel"
        )
    return array


def image_array(
    image, label: str, *, channels: int = 3, notes: list[str] | None = None,
    keep_grey: bool = False,
) -> np.ndarray:
    """A decoded Pillow image as `read_texture` returns it (see there); `label` names it in
    errors and notes. Computed in float32 (`x / 255` and `x / 65535` are then the correctly
    rounded quotients, as float64 rounded to float32 gives them for every 8- and 16-bit
    value), so a 4096 x 4096 texture needs no float64 copy."""
    mode = image.mode
    if mode in ("P", "PA"):
        image = image.convert("RGBA" if mode == "PA" or "transparency" in image.info else "RGB")
    elif mode == "1":
        image = image.convert("L")
    elif mode in ("CMYK", "YCbCr", "LAB", "HSV", "RGBX"):
        image = image.convert("RGB")
    elif mode in ("RGBa", "La"):  # premultiplied alpha
        image = image.convert("RGBA" if mode == "RGBa" else "LA")
    mode = image.mode
    if mode.startswith("I;16"):
        values = np.asarray(image, np.float32) / np.float32(65535)
    elif mode == "I":
        raw = np.asarray(image, np.int64)
        if raw.min(initial=0) < 0 or raw.max(initial=0) > 65535:
            raise ValueError(
                f"Texture {label!r} holds 32-bit integers beyond 16-bit range; save it as an "
                "8- or 16-bit image."
            )
        values = raw.astype(np.float32) / np.float32(65535)
    elif mode == "F":
        values = np.asarray(image, np.float32)
        if not np.all(np.isfinite(values)) or values.min() < 0 or values.max() > 1:
            raise ValueError(
                f"Texture {label!r} holds floating-point values outside [0, 1] (or NaN); a "
                "texture's values are reflectances in [0, 1]."
            )
    elif mode in ("L", "LA", "RGB", "RGBA"):
        values = np.asarray(image, np.float32) / np.float32(255)
    else:
        raise ValueError(
            f"Texture {label!r} has the pixel mode {mode!r}, which is not read (use an 8- or "
            "16-bit greyscale or RGB image)."
        )
    if values.ndim == 2:
        values = values[..., None]
    if values.shape[-1] in (2, 4):  # LA, RGBA
        if notes is not None and np.any(values[..., -1] < 1):
            notes.append(f"texture {label!r} has an alpha channel; it is dropped (the renderer "
                         "has no transparency)")
        values = values[..., :-1]
    if channels == 1 and values.shape[-1] == 3:
        values = values @ np.array([0.299, 0.587, 0.114], np.float32)[:, None]
    elif channels == 3 and values.shape[-1] == 1 and not keep_grey:
        values = np.repeat(values, 3, axis=-1)
    return np.ascontiguousarray(values[::-1], dtype=np.float32)
