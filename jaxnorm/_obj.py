"""Wavefront OBJ and MTL text, read as the file stores it.

An OBJ face corner `v/vt/vn` indexes three separate lists; the reader keeps them separate:
the mesh's vertices are the file's `v` lines in order, each face's corners index them, and the
corner's normal and texture coordinates are the `vn` and `vt` it names. Nothing is merged,
split, renumbered or recomputed (trimesh's reader splits vertices by `(v, vt, vn)` and, in
trimesh 5.2, does not keep the file's `vn`).

Format reference: the Wavefront OBJ and MTL specifications (Alias|Wavefront, "Object Files
(.obj)" and "Material Library File (.mtl)", Advanced Visualizer manual, appendix B).
"""

import dataclasses
import os

import numpy as np


@dataclasses.dataclass(frozen=True)
class ObjGeometry:
    """An OBJ file's triangles, polygons fanned from their first corner.

    - `vertices`: `(V, 3)` float64, the `v` lines in order.
    - `faces`: `(F, 3)` int64 indices into `vertices`.
    - `vertex_colours`: `(V, 3)` float64 in `[0, 1]` (the `v x y z r g b` extension), or `None`.
    - `normals`: `(F, 3, 3)` float64 corner normals as stored (`vn`), or `None` when no face
      names one; `normal_given` `(F, 3)` bool says which corners named one (the others hold 0).
    - `uvs`: `(F, 3, 2)` float64 corner texture coordinates `(u, v)` as stored (`vt`, a third
      `w` dropped), or `None`; `uv_given` `(F, 3)` bool as for normals.
    - `face_material`: `(F,)` int64 index into `material_names` of the `usemtl` in force at
      the face, -1 before any `usemtl`.
    - `material_names`: the `usemtl` names in order of first use.
    - `libraries`: the `mtllib` file names, as written (relative to the OBJ's folder).
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_colours: np.ndarray | None
    normals: np.ndarray | None
    normal_given: np.ndarray | None
    uvs: np.ndarray | None
    uv_given: np.ndarray | None
    face_material: np.ndarray
    material_names: tuple[str, ...]
    libraries: tuple[str, ...]


def _lines(text: str):
    """(line number, keyword, rest) of each statement: comments and blank lines skipped, a
    trailing backslash joining a line to the next (the specification's continuation)."""
    pending, start = "", 0
    for number, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0]
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            start = start or number
            continue
        line = (pending + line).strip()
        first = start or number
        pending, start = "", 0
        if line:
            keyword, *rest = line.split(None, 1)
            yield first, keyword, rest[0].strip() if rest else ""


def _index(token: str, count: int, kind: str, number: int) -> int:
    """A 1-based (or negative, counting back from the `count` items so far) OBJ index, as
    0-based. Positive indices may refer to items defined further on (checked at the end)."""
    try:
        value = int(token)
    except ValueError:
        raise ValueError(f"line {number}: {kind} index {token!r} is not an integer") from None
    if value > 0:
        return value - 1
    if value == 0:
        raise ValueError(
            f"line {number}: a face uses {kind} index 0; OBJ indices start at 1 (negative "
            "indices count back from the last one)"
        )
    if count + value < 0:
        raise IndexError(
            f"line {number}: a face refers to a {kind} that does not exist (index {value}; "
            f"the file has {count} before this line)"
        )
    return count + value


def _check_indices(table, lines, counts) -> None:
    """Every index of `table` `(F, 3, 3)` (-1: none) within its list's length `counts`, else
    an `IndexError` naming the first face's line `lines[f]`."""
    for column, (kind, count) in enumerate(counts):
        bad = table[:, :, column] >= count
        if bad.any():
            face = int(np.flatnonzero(bad.any(axis=1))[0])
            value = int(table[face, :, column][bad[face]][0]) + 1
            raise IndexError(
                f"line {lines[face]}: a face refers to a {kind} that does not exist (index "
                f"{value}; the file has {count})"
            )


def read_obj(text: str) -> ObjGeometry:
    """Parse OBJ text (see `ObjGeometry`). `l` and `p` elements (lines, points) and free-form
    geometry are skipped. Raises `ValueError` (malformed) or `IndexError` (an index beyond
    the file's items).

    Files of the common shape (one statement per line, every face corner written alike, no
    negative indices) are parsed with numpy (`_parse_regular`); any other file, and any
    file that is not well formed, line by line (`_parse_lines`, whose errors name the line).
    Both give the same result."""
    raw = _parse_regular(text)
    if raw is None:
        raw = _parse_lines(text)
    positions, colours, texcoords, normals, table, face_material, names, libraries = raw
    faces = table[:, :, 0]
    vertex_colours = None
    if colours is not None:
        vertex_colours = np.asarray(colours, np.float64)
        if vertex_colours.max(initial=0) > 1:  # some writers use 0-255
            vertex_colours = vertex_colours / 255
    corner_normals, normal_given = _gather(table[:, :, 2], normals, 3)
    corner_uvs, uv_given = _gather(table[:, :, 1], texcoords, 2)
    return ObjGeometry(
        vertices=np.asarray(positions, np.float64).reshape(-1, 3),
        faces=faces,
        vertex_colours=vertex_colours,
        normals=corner_normals,
        normal_given=normal_given,
        uvs=corner_uvs,
        uv_given=uv_given,
        face_material=np.asarray(face_material, np.int64),
        material_names=tuple(names),
        libraries=tuple(libraries),
    )


def _parse_lines(text: str):
    """`read_obj`'s parse, statement by statement: `(positions, colours or None, texcoords,
    normals, table (F, 3, 3) of [v, vt, vn] per corner (-1: none), face_material,
    material_names, libraries)`."""
    positions, colours, texcoords, normals = [], [], [], []
    corners = []  # (v, vt or -1, vn or -1) per corner of every triangle, flat
    face_material, face_lines = [], []
    material_names: list[str] = []
    libraries: list[str] = []
    current = -1
    for number, keyword, rest in _lines(text):
        if keyword == "v":
            values = _numbers(rest, number, "v")
            if len(values) < 3:
                raise ValueError(f"line {number}: a vertex needs three coordinates")
            positions.append(values[:3])
            colours.append(values[3:6] if len(values) >= 6 else None)
        elif keyword == "vt":
            values = _numbers(rest, number, "vt")
            if not values:
                raise ValueError(f"line {number}: a texture coordinate needs a value")
            texcoords.append((values + [0.0])[:2])
        elif keyword == "vn":
            values = _numbers(rest, number, "vn")
            if len(values) != 3:
                raise ValueError(f"line {number}: a normal needs three components")
            normals.append(values)
        elif keyword == "f":
            refs = []
            for token in rest.split():
                parts = token.split("/")
                if len(parts) > 3 or not parts[0]:
                    raise ValueError(f"line {number}: face corner {token!r} is not v/vt/vn")
                v = _index(parts[0], len(positions), "vertex", number)
                vt = _index(parts[1], len(texcoords), "texture coordinate", number) if (
                    len(parts) > 1 and parts[1]
                ) else -1
                vn = _index(parts[2], len(normals), "normal", number) if (
                    len(parts) > 2 and parts[2]
                ) else -1
                refs.append((v, vt, vn))
            if len(refs) < 3:
                raise ValueError(f"line {number}: a face needs at least three corners")
            for k in range(1, len(refs) - 1):  # a fan from the first corner
                corners.extend((refs[0], refs[k], refs[k + 1]))
                face_material.append(current)
                face_lines.append(number)
        elif keyword == "usemtl":
            if rest not in material_names:
                material_names.append(rest)
            current = material_names.index(rest)
        elif keyword == "mtllib":
            libraries.append(rest)
    table = np.asarray(corners, np.int64).reshape(-1, 3, 3)  # (F, corner, [v, vt, vn])
    _check_indices(table, face_lines, (("vertex", len(positions)),
                                       ("texture coordinate", len(texcoords)),
                                       ("normal", len(normals))))
    every = colours and all(c is not None for c in colours)
    return (positions, colours if every else None, texcoords, normals, table,
            face_material, material_names, libraries)


def _parse_regular(text: str):
    """`_parse_lines`'s result by numpy for a file of the common shape, or `None` for any
    other (then `_parse_lines` reads it and names what is wrong)."""
    if "\\" in text or "\t" in text:  # line continuations, tab separators
        return None
    v, vt, vn, f, f_material = [], [], [], [], []
    names: list[str] = []
    libraries: list[str] = []
    current = -1
    for line in text.splitlines():
        keyword, _, rest = line.strip().partition(" ")
        if keyword == "v":
            v.append(rest)
        elif keyword == "f":
            f.append(rest)
            f_material.append(current)
        elif keyword == "vt":
            vt.append(rest)
        elif keyword == "vn":
            vn.append(rest)
        elif keyword == "usemtl" or keyword == "mtllib":
            rest = rest.split("#", 1)[0].strip()
            if keyword == "mtllib":
                libraries.append(rest)
                continue
            if rest not in names:
                names.append(rest)
            current = names.index(rest)
    # Any other statement is skipped, as `_parse_lines` skips it.
    if any("#" in rest for rest in (*v, *vt, *vn, *f)):
        return None
    try:
        positions = _rows(v, (3, 4, 6, 7))
        texcoords = _rows(vt, (2, 3))
        normals = _rows(vn, (3,))
    except ValueError:
        return None
    if positions is None or texcoords is None or normals is None:
        return None
    colours = positions[:, 3:6] if positions.shape[1] >= 6 else None
    positions, texcoords = positions[:, :3], texcoords[:, :2]
    table = _regular_faces(f, f_material)
    if table is None:
        return None
    table, face_material = table
    counts = (len(positions), len(texcoords), len(normals))
    if any((table[:, :, k] >= counts[k]).any() for k in range(3)):
        return None
    return (positions, colours, texcoords, normals, table, face_material, names, libraries)


def _rows(lines: list[str], widths: tuple[int, ...]) -> np.ndarray | None:
    """`(N, width)` float64 of `N` lines of numbers that all hold `width` of them (one of
    `widths`), or `None`."""
    if not lines:
        return np.zeros((0, widths[0]))
    sizes = {len(line.split()) for line in lines}
    if len(sizes) != 1 or (width := sizes.pop()) not in widths:
        return None
    return np.array(" ".join(lines).split(), np.float64).reshape(-1, width)


def _regular_faces(lines: list[str], materials: list[int]):
    """`(table (F, 3, 3), face_material (F,))` of face lines whose corners are all written
    alike (`a`, `a/b`, `a//c` or `a/b/c`, positive indices), polygons fanned from their first
    corner; `None` for any other."""
    if not lines:
        return np.zeros((0, 3, 3), np.int64), np.zeros(0, np.int64)
    sizes = np.array([len(line.split()) for line in lines])
    if sizes.min() < 3:
        return None
    joined = " ".join(" ".join(line.split()) for line in lines)
    first = joined.split(" ", 1)[0]
    slashes, double = first.count("/"), "//" in first
    tokens = int(sizes.sum())
    if slashes > 2 or joined.count("/") != slashes * tokens:
        return None
    if joined.count("//") != (tokens if double else 0) or "/ " in joined or joined[-1] == "/":
        return None
    if " /" in joined or joined[0] == "/":
        return None
    values = np.array(joined.replace("//", " ").replace("/", " ").split(), np.int64)
    width = slashes + 1 - int(double)
    if values.size != width * tokens or (values.size and values.min() < 1):
        return None
    values = values.reshape(tokens, width) - 1
    corners = np.full((tokens, 3), -1, np.int64)
    corners[:, 0] = values[:, 0]
    if width == 3:
        corners[:, 1:] = values[:, 1:]
    elif width == 2:
        corners[:, 2 if double else 1] = values[:, 1]
    # The fan of each polygon: (0, k, k + 1) for k = 1 .. n - 2.
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    triangles = sizes - 2
    owner = np.repeat(np.arange(len(lines)), triangles)
    k = np.arange(int(triangles.sum())) - np.repeat(np.r_[0, np.cumsum(triangles)[:-1]],
                                                    triangles) + 1
    base = starts[owner]
    index = np.stack([base, base + k, base + k + 1], axis=1)
    return corners[index], np.asarray(materials, np.int64)[owner]


def _numbers(rest: str, number: int, keyword: str) -> list[float]:
    try:
        return [float(v) for v in rest.split()]
    except ValueError:
        raise ValueError(f"line {number}: `{keyword} {rest}` holds a value that is not a number")


def _gather(index: np.ndarray, values: list, width: int):
    """Corner values `(F, 3, width)` of `values[index]` (0 where `index` is -1) and the mask of
    corners that named one; `(None, None)` when no corner did."""
    given = index >= 0
    if not given.any():
        return None, None
    table = np.asarray(values, np.float64).reshape(-1, width)
    out = np.where(given[..., None], table[np.where(given, index, 0)], 0.0)
    return out, given


# MTL statements read, and what they set.
_COLOURS = {"kd": "diffuse", "ks": "specular", "ka": "ambient"}
_MAPS = {
    "map_kd": "diffuse_map",
    "map_ks": "specular_map",
    "map_ns": "shininess_map",
    "map_bump": "bump",
    "bump": "bump",
    "norm": "normal",
}
# Options of a map statement and how many values each takes (the MTL specification; -clamp,
# -blendu/-blendv, -cc take on/off, -imfchan a letter, -texres a number).
_MAP_OPTIONS = {
    "-bm": 1, "-blendu": 1, "-blendv": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
    "-mm": 2, "-texres": 1, "-type": 1,
}
_MAP_VECTOR_OPTIONS = ("-o", "-s", "-t")  # one to three numbers


@dataclasses.dataclass(frozen=True)
class MtlMaterial:
    """One `newmtl` block: colours `(3,)` (`Kd`, `Ks`, `Ka`), `Ns`, and the file names of its
    maps as written (options such as `-bm 1.0` stripped; `bump_multiplier` keeps `-bm`)."""

    name: str
    diffuse: tuple[float, float, float] | None = None
    specular: tuple[float, float, float] | None = None
    ambient: tuple[float, float, float] | None = None
    shininess: float | None = None
    maps: tuple[tuple[str, str], ...] = ()  # (kind, file name)
    bump_multiplier: float | None = None
    ignored: tuple[tuple[str, str], ...] = ()  # (kind, option) of options not applied


# Map options that change which texel a point gets or its value; not applied (noted).
_CHANGING_OPTIONS = ("-o", "-s", "-t", "-mm", "-cc", "-imfchan", "-clamp", "-texres")


def _map_file(rest: str, number: int) -> tuple[str, float | None, list[str]]:
    """The file name of a map statement, its `-bm` value, and the options it gives that change
    the picture (`_CHANGING_OPTIONS`), the options skipped."""
    tokens = rest.split()
    bm = None
    seen = []
    k = 0
    while k < len(tokens) and tokens[k].startswith("-") and len(tokens[k]) > 1:
        option = tokens[k].lower()
        if option in _CHANGING_OPTIONS and not (
            option == "-clamp" and k + 1 < len(tokens) and tokens[k + 1].lower() == "off"
        ):
            seen.append(option)
        if option in _MAP_VECTOR_OPTIONS:
            k += 1
            while k < len(tokens) and _is_number(tokens[k]) and k < len(tokens) - 1:
                k += 1
            continue
        count = _MAP_OPTIONS.get(option)
        if count is None:
            break  # not an option: a file name that starts with "-"
        if option == "-bm" and k + 1 < len(tokens) and _is_number(tokens[k + 1]):
            bm = float(tokens[k + 1])
        k += 1 + count
    name = " ".join(tokens[k:])
    if not name:
        raise ValueError(f"line {number}: the map statement names no file")
    return name, bm, seen


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def read_mtl(text: str) -> dict[str, MtlMaterial]:
    """Parse MTL text: `{name: MtlMaterial}` of its `newmtl` blocks. Unknown statements (`d`,
    `illum`, `Ni`, `Tf`, reflection maps, PBR extensions other than `norm`) are skipped.
    Raises `ValueError` for a colour or `Ns` that is not numbers, or a statement before any
    `newmtl`."""
    materials: dict[str, dict] = {}
    current = None
    for number, keyword, rest in _lines(text):
        keyword = keyword.lower()
        if keyword == "newmtl":
            current = {"name": rest, "maps": []}
            materials[rest] = current
            continue
        if keyword not in _COLOURS and keyword not in _MAPS and keyword != "ns":
            continue
        if current is None:
            raise ValueError(f"line {number}: `{keyword}` comes before any `newmtl`")
        if keyword in _COLOURS:
            if rest.split()[:1] in (["spectral"], ["xyz"]):
                continue  # other colour forms: not read
            values = _numbers(rest, number, keyword)
            if len(values) == 1:
                values = values * 3  # "Kd r" means r r r
            if len(values) != 3:
                raise ValueError(f"line {number}: `{keyword}` needs one or three numbers")
            current[_COLOURS[keyword]] = tuple(values)
        elif keyword == "ns":
            values = _numbers(rest, number, keyword)
            if len(values) != 1:
                raise ValueError(f"line {number}: `Ns` needs one number")
            current["shininess"] = values[0]
        else:
            name, bm, seen = _map_file(rest, number)
            current["maps"].append((_MAPS[keyword], name))
            current.setdefault("ignored", []).extend((keyword, o) for o in seen)
            if bm is not None:
                current["bump_multiplier"] = bm
    return {
        name: MtlMaterial(
            **{**fields, "maps": tuple(fields["maps"]),
               "ignored": tuple(fields.get("ignored", ()))}
        )
        for name, fields in materials.items()
    }


def resolve(folder: str, name: str) -> str:
    """A file named in an OBJ or MTL, relative to `folder` unless absolute; Windows
    separators (`textures\\wood.png`, common in files from Windows tools) read as `/`, and
    where no file has the name exactly, one whose name differs only in letter case (a file
    made on a case-insensitive file system: `Wood.PNG` for `wood.png`) is taken."""
    name = name.strip().strip('"')
    if os.sep == "/" and "\\" in name and not os.path.exists(os.path.join(folder, name)):
        name = name.replace("\\", "/")
    path = os.path.normpath(os.path.join(folder, name))
    if not os.path.exists(path):
        parent, base = os.path.split(path)
        try:
            matches = [e for e in os.listdir(parent or ".") if e.lower() == base.lower()]
        except OSError:
            matches = []
        if len(matches) == 1:
            path = os.path.join(parent, matches[0])
    return path
