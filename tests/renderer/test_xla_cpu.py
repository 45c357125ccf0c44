"""The allocator setting `jaxnorm.renderer` makes for XLA's CPU runtime
(`retain_freed_memory`): each execution of a program with more than 32 MiB of temporaries
page-faults through freshly mapped memory unless freed memory is kept."""

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# A program with `4 n` floats of temporaries (four gathered and reversed copies of `n`),
# run after a warm-up; prints the median minor page faults of an execution (a
# thread that runs its first execution may still fault in its allocator arena's memory).
FAULTS = """
import resource
import jax, jax.numpy as jnp
import jaxnorm.renderer
from jaxnorm._xla_cpu import retain_freed_memory
import sys
n = int(sys.argv[1])
x = jnp.linspace(0.0, 1.0, n)
index = (jnp.arange(n) * 7919) % n
program = jax.jit(
    lambda x, i: jnp.stack([jnp.sin(x), jnp.cos(x), x * x, x + 1])[:, i][:, ::-1][:, i].sum(0)
).lower(x, index).compile()
temporaries = program.memory_analysis().temp_size_in_bytes
for _ in range(10):
    program(x, index).block_until_ready()
counts = []
for _ in range(9):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    program(x, index).block_until_ready()
    counts.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
faults = sorted(counts)[4]
print("RESULT", retain_freed_memory(), temporaries, faults)
"""


def _faults(retain: str, n: int) -> tuple[bool, int, float]:
    # XLA's default pipeline, the one users run (the suite's fast-compile flags give this
    # program other buffers).
    env = {**os.environ, "PYTHONPATH": str(ROOT), "JAX_PLATFORMS": "cpu", "XLA_FLAGS": "",
           "JAXNORM_RETAIN_FREED_MEMORY": retain}
    done = subprocess.run([sys.executable, "-c", FAULTS, str(n)], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    line = next(line for line in done.stdout.splitlines() if line.startswith("RESULT"))
    active, temporaries, faults = line.split()[1:]
    return active == "True", int(temporaries), float(faults)


@pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
                    reason="the setting is glibc's")
# 37 MiB, above glibc's default cap; 76 MiB, above what a thread's own arena can hold (64
# MiB heaps), which the one arena serves.
@pytest.mark.parametrize("n", [2_400_000, 5_000_000])
def test_repeated_executions_reuse_their_temporaries_instead_of_page_faulting(n):
    active, temporaries, faults = _faults("1", n)
    off_active, _, off_faults = _faults("0", n)
    assert active and not off_active
    # The program needs more than glibc maps afresh at every execution by default (32 MiB):
    # one 4 KiB page fault per page of it.
    assert temporaries > 32 * 2**20
    assert off_faults > 0.5 * temporaries / 4096, off_faults
    # Kept, the freed memory serves the next execution: next to no faults.
    assert faults < 0.02 * off_faults, (faults, off_faults)


RELEASE = """
import os
import numpy as np
import jaxnorm.renderer

def resident():
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

start = resident()
block = np.ones(25_000_000)  # 200 MB, freed below
del block
kept = resident()
released = jaxnorm.renderer.release_freed_memory()
print("RESULT", start, kept, resident(), released)
"""


@pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
                    reason="the setting is glibc's")
def test_release_freed_memory_gives_the_kept_memory_back():
    env = {**os.environ, "PYTHONPATH": str(ROOT), "JAX_PLATFORMS": "cpu",
           "JAXNORM_RETAIN_FREED_MEMORY": "1"}
    done = subprocess.run([sys.executable, "-c", RELEASE], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    line = next(line for line in done.stdout.splitlines() if line.startswith("RESULT"))
    start, kept, after, released = line.split()[1:]
    start, kept, after = int(start), int(kept), int(after)
    assert kept - start > 150e6  # freed but kept for reuse
    assert released == "True" and after - start < 50e6
