"""Memory estimates made before the work, checked against what the machine has.

The constants are peak resident memory measured on XLA CPU (float32; renders of icosphere
meshes of 1280 and 81920 faces at 512-2048 px, where the estimate is 1.2-1.7 times the
measured increase of peak memory; built-in meshes of 0.3-2 million faces) and rounded up.
The native rasterizer's (`NATIVE_*`) are the increase of peak memory of a fresh process's
first forward render (antialiased, float32): icosphere:1 at 256^2, 2048^2 and 4096^2 (139
bytes per pixel) and icosphere:7 and icosphere:8 at 64^2, padded to 524288 and 2097152 faces
(356 bytes per padded face); a first gradient of the same render needs five to eight times
the pixels' share (0.8-1.2 KiB per pixel at 1024^2-2048^2), which the estimates of a render
leave out. They are estimates, to refuse hopeless requests with a clear
message before any work.
"""

import os

# Peak bytes per item, measured and rounded up (see the module docstring).
BYTES_PER_FRAGMENT = 96  # fragment table, per-fragment depth test, G-buffer resolve
BYTES_PER_PIXEL = 32  # image, normal, depth, coverage and triangle buffers
BYTES_PER_SPAN = 64  # span table
BYTES_PER_RENDER_FACE = 128  # triangle setup
BYTES_PER_FACE = 600  # a built-in mesh: trimesh creation, normals, the jaxnorm.Mesh
COMPILE_BYTES = 128 * 2**20  # XLA compilation of one render
# The native rasterizer (no work lists): per-pixel visibility, silhouette pairs, G-buffer.
NATIVE_BYTES_PER_PIXEL = 160
NATIVE_BYTES_PER_RENDER_FACE = 384  # triangle setup and gathers, per padded face


def available_memory() -> int | None:
    """Bytes this process can still use: the smallest of the memory the system reports as
    available (`MemAvailable`), a cgroup limit and the address-space limit; `None` when none
    of them can be read."""
    limits = []
    try:
        with open("/proc/meminfo") as file:
            for line in file:
                if line.startswith("MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as file:
            text = file.read().strip()
        if text != "max":
            limits.append(int(text))
    except (OSError, ValueError):
        pass
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            limits.append(int(soft))
    except (ImportError, OSError, ValueError):
        pass
    if not limits:
        try:
            limits.append(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
        except (OSError, ValueError, AttributeError):
            return None
    return min(limits)


def render_memory(
    width: int, height: int, num_faces: int, spans: int = 0, fragments: int = 0
) -> int:
    """Estimated peak bytes of one render of `num_faces` triangles at `width x height`.

    With `spans` and `fragments` 0 (not yet counted) this is a lower bound: the pixel buffers
    and the triangle setup only."""
    return (
        COMPILE_BYTES
        + BYTES_PER_PIXEL * int(width) * int(height)
        + BYTES_PER_RENDER_FACE * int(num_faces)
        + BYTES_PER_SPAN * int(spans)
        + BYTES_PER_FRAGMENT * int(fragments)
    )


def native_render_memory(width: int, height: int, num_faces: int) -> int:
    """Estimated peak bytes of one render of `num_faces` (padded) triangles at
    `width x height` by the native rasterizer, which has no work lists: it grows with the
    pixels and the faces only."""
    return (
        COMPILE_BYTES
        + NATIVE_BYTES_PER_PIXEL * int(width) * int(height)
        + NATIVE_BYTES_PER_RENDER_FACE * int(num_faces)
    )


def format_bytes(n: float) -> str:
    """`n` bytes as `"1.5 GiB"`."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError  # unreachable


def check_memory(what: str, needed: int, advice: str) -> None:
    """Raise `ValueError` when `needed` bytes exceed `available_memory()`; the message says
    what needs the memory, the estimate, what the machine has, and `advice`."""
    available = available_memory()
    if available is not None and needed > available:
        raise ValueError(
            f"{what} needs about {format_bytes(needed)} of memory, more than the "
            f"{format_bytes(available)} available on this machine; {advice}."
        )
