"""The paper's speed claims C7-C10, measured where the paper means them.

Three readings of each claimed speed-up, float32:

1. **compute-bound** (the primary reading): every normal is consumed in registers by the
   diffuse term `max(N.L, 0)`, summed per span, never stored; per-span set-up included
   (`jaxnorm.paper.speed_kernels`, the scanline loop); beside it the same kernels writing every
   normal (memory-bound). Each compute-bound kernel is checked to return the diffuse sum of the
   normals its memory-bound twin stores (`_speed_measure.check_consumed`), so it cannot have
   been optimised away;
2. **inside the renderer**: the normal stage timed on its own within the deferred pipeline
   when the renderer exposes its stages (`_speed_renderer`), and whole frames per method;
   the share of frame time the method changes and the frame-level speed-up;
3. **the cost model** (`jaxnorm.paper.span_cost`): the methods' jaxpr operation counts priced
   with published instruction latencies and throughputs, for the paper's era (Pentium 4,
   Core 2; scalar SSE) and today's (AVX2, AVX-512).

**Timing** (`_timing.time_paired`): all kernels of one run are compiled first; then, in every
round, each kernel is timed between two samples of its baseline (`linear[unscaled]`, i.e. the
paper's classic lerp + normalize, in the same reading), in a fresh random order; a sample
repeats the kernel back to back for at least `--min-sample-ms`. A speed-up is the median over
the rounds of the per-round ratio, reported with its quartiles. On this shared 2-core machine
the earlier estimator (the ratio of two medians taken over 15 interleaved calls of about 2 ms
each) moved by 2x between runs: one kernel's samples could be slowed for a whole run by other
jobs.

What is compared, and the paper's figure for it, is the registry of `jaxnorm.paper`
(`SPEED_COMPARISONS`); each comparison's evidence is a `jaxnorm.paper.SpeedFigure`
(`_speed_payloads`), the Markdown and the figure are `_speed_report`'s. One command per claim,
each writing `speed_c7.json` ... `speed_c10.json` (the evidence `jaxnorm claims` reads; a wheel
ships the files of `experiments/results`) and a Markdown summary; `sweep` times every method for
span lengths 1-256 and the measured average triangle (`speed_sweep.json/.md/.png`); `all` runs
the sweep and then the claims, which read the sweep's run at the average triangle (one figure
per comparison, shared by C8 and C10):

    python experiments/speed_claims.py all       # sweep + C7-C10 in one process (~20 minutes)
    python experiments/speed_claims.py C7        # or C8, C9, C10: one claim (a few minutes)
    python experiments/speed_claims.py sweep     # every method, m = 1..256
    python experiments/speed_claims.py --smoke   # everything, tiny (about a minute)
    python experiments/speed_claims.py table     # rewrite the Markdown and the figure only

Run `spans.py` first (it measures the average triangle). The scripts run unchanged on a GPU
(the kernels are plain jitted JAX; the evidence records the device).
"""

import os

import numpy as np
from _common import parser, prepare_out
from _speed_inputs import average_triangle
from _speed_measure import COMPUTE_FORMS, measure_points, measure_spans
from _speed_payloads import require_average_triangle, run_claim, run_sweep
from _speed_renderer import renderer_readings
from _speed_report import read_payloads, write_claim_reports, write_sweep_reports

from jaxnorm.paper import SPAN_BASELINE, claim_labels, speed_methods

CLAIMS = ("C7", "C8", "C9", "C10")
SWEEP_LENGTHS = (1, 2, 4, 8, 10, 16, 32, 64, 128, 256)
# the default: the scanline loop; the reductions over (S, m) and the blocked loop measured 4-10x
# slower for every method on XLA CPU, and choosing the fastest of noisy forms biases the ratios
DEFAULT_FORMS = ("pixel loop",)


def arguments(argv=None):
    p = parser(__doc__.splitlines()[0])
    p.add_argument(
        "what",
        nargs="?",
        default="all",
        choices=CLAIMS + ("claims", "sweep", "all", "table"),
        help="a claim (C7-C10), all four claims, the span-length sweep, everything, or `table`: "
        "rewrite the Markdown and the figure (speed_c*.md, speed_claims.md, the README table, "
        "speed_sweep.md/.png) from the JSON evidence in --out, timing nothing",
    )
    p.add_argument("--normals", type=int, default=1 << 20, help="normals per kernel call")
    p.add_argument(
        "--repeats",
        type=int,
        default=31,
        help="rounds of the paired timing (samples per kernel; the ratios are medians over them)",
    )
    p.add_argument(
        "--min-sample-ms",
        type=float,
        default=20.0,
        help="each sample repeats a kernel back to back until it lasts this long",
    )
    p.add_argument(
        "--lengths", default=",".join(map(str, SWEEP_LENGTHS)), help="span lengths of the sweep"
    )
    p.add_argument("--methods", default="", help="sweep only these labels (comma-separated)")
    p.add_argument(
        "--forms",
        default=",".join(DEFAULT_FORMS),
        help=f"compute-bound forms to time (comma-separated, from {COMPUTE_FORMS}); with "
        "several, each method's fastest counts",
    )
    p.add_argument("--spans-json", default=os.path.join("experiments", "results", "spans.json"))
    p.add_argument(
        "--average-size", type=int, default=512, help="resolution whose average triangle is timed"
    )
    p.add_argument("--render-size", type=int, default=512, help="renderer reading: image size")
    p.add_argument("--render-mesh", default="icosphere:4")
    args = p.parse_args(argv)
    lengths = [int(x) for x in args.lengths.split(",") if x]
    if not lengths or min(lengths) < 1:
        raise SystemExit(
            f"speed_claims.py: error: --lengths must be positive ints; got {args.lengths!r}"
        )
    args.lengths = lengths
    args.forms = tuple(x for x in args.forms.split(",") if x)
    if not args.forms or set(args.forms) - set(COMPUTE_FORMS):
        raise SystemExit(
            f"speed_claims.py: error: --forms must name some of {COMPUTE_FORMS}; got {args.forms}"
        )
    if args.repeats < 1 or args.min_sample_ms < 0:
        raise SystemExit("speed_claims.py: error: --repeats must be >= 1, --min-sample-ms >= 0")
    args.min_sample_s = 1e-3 * args.min_sample_ms
    if args.smoke:  # compile-bound: the sweep runs at the average triangle only, and the claims
        # read that run, so every kernel compiles once
        args.normals, args.repeats, args.min_sample_s = 4096, 3, 0.0
        has_average = average_triangle(args.spans_json, args.average_size) is not None
        args.lengths = [] if has_average else [4]
        args.render_size, args.render_mesh = 32, "icosphere:1"
        claim_spans = sorted({k for c in CLAIMS for k in claim_labels(c, "span")})
        args.methods = args.methods or ",".join(claim_spans)
        args.forms = ("pixel loop",)
    return args


def main(argv=None) -> int:
    args = arguments(argv)
    out = prepare_out(args.out)
    if args.what == "table":
        payloads, sweep = read_payloads(out, CLAIMS)
        if not payloads and sweep is None:
            raise SystemExit(f"speed_claims.py: error: no speed_c*.json in {out}; run `claims`")
        if sweep is not None:
            write_sweep_reports(out, sweep, json_too=False)
        if payloads:
            write_claim_reports(out, payloads, json_too=False)
        return 0
    rng = np.random.default_rng(args.seed)
    todo = {"all": ("sweep",) + CLAIMS, "claims": CLAIMS}.get(args.what, (args.what,))
    claims = [w for w in todo if w in CLAIMS]
    runs = {}
    if "sweep" in todo:
        payload, at_average = run_sweep(args, rng)
        write_sweep_reports(out, payload)
        labels = {k for c in claims for k in claim_labels(c, "span")}
        if at_average is not None and all(at_average.measured.has(k, "compute") for k in labels):
            runs["span"] = at_average  # the claims read the sweep's own run: one figure each
    if not claims:
        return 0
    average = require_average_triangle(args)
    names = ", ".join(claims)
    span_labels = sorted({k for c in claims for k in claim_labels(c, "span")})
    point_labels = sorted({k for c in claims for k in claim_labels(c, "point")})
    if span_labels and "span" not in runs:
        runs["span"] = measure_spans(
            span_labels, args, rng, average, f"one paired run of {span_labels} for {names}"
        )
    if point_labels:
        runs["point"] = measure_points(
            point_labels, args, rng, average, f"one paired run of {point_labels} for {names}"
        )
    # one renderer run for every method the claims compare
    labels = span_labels
    if args.smoke:  # the renderer compiles slowly: two methods show the plumbing
        labels = [k for k in labels if k in (SPAN_BASELINE, "quadratic[eq9]")]
    spans = speed_methods("span")
    renderer = renderer_readings(
        {k: spans[k] for k in labels},
        args.render_size,
        args.render_mesh,
        max(3, args.repeats // 2),
        args.min_sample_s,
    )
    payloads = {what: run_claim(what, args, average, runs, renderer) for what in claims}
    write_claim_reports(out, payloads)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
