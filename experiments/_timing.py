"""Timing and machine facts for the benchmark and experiment scripts (never used in pass/fail
tests); imported by the scripts as `_timing` from their own directory.

Follows the usual JAX benchmarking discipline: compile separately (`.lower(...).compile()`),
warm up, time each call with `.block_until_ready()`, report medians, and record the machine.
"""

import dataclasses
import os
import platform
import resource
import statistics
import time
from collections.abc import Callable
from typing import Any

import jax


@dataclasses.dataclass(frozen=True)
class Timing:
    """Result of `time_jitted`.

    - `compile_s`: seconds to lower and compile the function for these arguments.
    - `median_s`: median wall-clock seconds per call after warm-up.
    - `min_s`, `max_s`: fastest and slowest call.
    - `repeats`: number of timed calls.
    """

    compile_s: float
    median_s: float
    min_s: float
    max_s: float
    repeats: int

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def time_jitted(fn: Callable, *args: Any, repeats: int = 20, warmup: int = 2) -> Timing:
    """Compile `jax.jit(fn)` for `args`, then time `repeats` calls.

    **Arguments:**

    - `fn`: a JAX-traceable function of `args` (jitted here; pass static values by closure).
    - `*args`: example arguments (pytrees of arrays).
    - `repeats`: timed calls (each blocked with `block_until_ready`).
    - `warmup`: untimed calls after compilation.

    **Returns:**

    A `Timing` with the compile time and the median/min/max seconds per call.
    """
    if repeats < 1:
        raise ValueError(f"`repeats` must be at least 1; got {repeats}.")
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - start
    for _ in range(warmup):
        jax.block_until_ready(compiled(*args))
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        samples.append(time.perf_counter() - start)
    return Timing(compile_s, statistics.median(samples), min(samples), max(samples), repeats)


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, in MiB (Linux `ru_maxrss` is in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def machine_info() -> dict[str, Any]:
    """Facts to record beside every timing: CPU, core count, the 1/5/15-minute load average at
    the time of the call, platform, library versions and the JAX devices used."""
    import jaxlib
    import numpy

    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:  # measured here, so a result says how busy the machine was
        load_average = list(os.getloadavg())
    except (AttributeError, OSError):
        load_average = None
    return {
        "cpu": cpu,
        "load_average": load_average,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "numpy": numpy.__version__,
        "devices": [str(d) for d in jax.devices()],
        "backend": jax.default_backend(),
    }


@dataclasses.dataclass(frozen=True)
class Ratio:
    """A speed-up `t(slow) / t(fast)` from paired samples: the median of the per-round ratios
    and their quartiles (`q1`, `q3`) over `rounds` rounds."""

    median: float
    q1: float
    q3: float
    rounds: int

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class PairedTimings:
    """Result of `time_paired`: per kernel one sample per round (seconds per call), and for each
    kernel that has a baseline the mean of the two baseline samples timed just before and just
    after it in the same round."""

    samples: dict[str, list[float]]
    neighbours: dict[str, list[float]]
    baselines: dict[str, str]
    compile_s: dict[str, float]
    calls_per_sample: dict[str, int]
    outputs: dict[str, Any] = dataclasses.field(default_factory=dict)

    def timing(self, name: str) -> Timing:
        s = self.samples[name]
        return Timing(self.compile_s[name], statistics.median(s), min(s), max(s), len(s))

    def ratio(self, slow: str, fast: str) -> Ratio:
        """`t(slow) / t(fast)`, round by round. Against a kernel's own baseline the ratio uses
        the baseline samples that sandwich it (drift within a round cancels); otherwise the two
        kernels' samples of the same round."""
        if self.baselines.get(fast) == slow:
            per_round = [b / f for b, f in zip(self.neighbours[fast], self.samples[fast])]
        elif self.baselines.get(slow) == fast:
            per_round = [s / b for s, b in zip(self.samples[slow], self.neighbours[slow])]
        else:
            per_round = [s / f for s, f in zip(self.samples[slow], self.samples[fast])]
        q1, median, q3 = (
            statistics.quantiles(per_round, n=4) if len(per_round) > 1 else (per_round * 3)
        )
        return Ratio(statistics.median(per_round), q1, q3, len(per_round))


def time_paired(
    fns: dict[str, Callable],
    baselines: dict[str, str],
    *args: Any,
    rounds: int = 21,
    min_sample_s: float = 0.01,
    seed: int = 0,
    keep_outputs: bool = False,
) -> PairedTimings:
    """Time kernels against baselines in sandwiched A/B order, for ratios that stay put on a
    shared, noisy machine.

    Each round runs, for each baseline, `B K1 B K2 B ... Kn B` over the kernels `Ki` whose
    baseline it is (shuffled anew every round), so every kernel sample has a baseline sample
    right before and right after it; the order of the baselines' groups alternates between
    rounds. A sample is the mean over enough back-to-back calls to last at least
    `min_sample_s` (calibrated once per kernel after warm-up), so that one preemption by another
    process does not decide it. Compilation (`.lower(...).compile()`) and two warm-up calls
    come first.

    **Arguments:**

    - `fns`: name -> a JAX-traceable function of `args` (jitted here).
    - `baselines`: name -> the name of its baseline in `fns` (kernels absent from it, and the
      baselines themselves, are timed once per round, after their group).
    - `rounds`: samples per kernel.
    - `min_sample_s`: the shortest sample, in seconds.
    - `seed`: the shuffling.
    - `keep_outputs`: keep each kernel's first result (`PairedTimings.outputs`), to check
      what the kernels computed.
    """
    import random

    if rounds < 1:
        raise ValueError(f"`rounds` must be at least 1; got {rounds}.")
    unknown = {b for b in baselines.values() if b not in fns} | (set(baselines) - set(fns))
    if unknown:
        raise ValueError(f"Baselines name kernels that are not timed: {sorted(unknown)}.")
    compiled, compile_s, calls, outputs = {}, {}, {}, {}
    for name, fn in fns.items():
        start = time.perf_counter()
        compiled[name] = jax.jit(fn).lower(*args).compile()
        compile_s[name] = time.perf_counter() - start
        first = jax.block_until_ready(compiled[name](*args))
        if keep_outputs:
            outputs[name] = first
        del first
        jax.block_until_ready(compiled[name](*args))
        once = []
        for _ in range(3):
            start = time.perf_counter()
            jax.block_until_ready(compiled[name](*args))
            once.append(time.perf_counter() - start)
        calls[name] = max(1, int(min_sample_s / max(min(once), 1e-9)) + 1)

    def sample(name):
        call = compiled[name]
        start = time.perf_counter()
        for _ in range(calls[name]):
            out = call(*args)
        jax.block_until_ready(out)
        return (time.perf_counter() - start) / calls[name]

    groups: dict[str, list[str]] = {}
    for name in fns:
        if name in baselines and baselines[name] != name:
            groups.setdefault(baselines[name], []).append(name)
    loners = [n for n in fns if n not in baselines and n not in groups]
    rng = random.Random(seed)
    samples: dict[str, list[float]] = {name: [] for name in fns}
    neighbours: dict[str, list[float]] = {name: [] for name in baselines if name in fns}
    order = list(groups)
    for r in range(rounds):
        for base in order if r % 2 == 0 else order[::-1]:
            kernels = groups[base][:]
            rng.shuffle(kernels)
            previous, own = sample(base), []
            own.append(previous)
            for name in kernels:
                samples[name].append(sample(name))
                after = sample(base)
                own.append(after)
                neighbours[name].append(0.5 * (previous + after))
                previous = after
            samples[base].append(statistics.median(own))
        for name in loners:
            samples[name].append(sample(name))
    return PairedTimings(samples, neighbours, dict(baselines), compile_s, calls, outputs)
