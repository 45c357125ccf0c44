"""Which method objects the experiments compare: every registered interpolator, plus the
coefficient variants the paper's claims are about (eq. 7 with an exact, eq. 8 or eq. 9
denominator; eq. 10-11 with an exact or polynomial midpoint factor).

Built only from `jaxnorm.methods()` / `jaxnorm.get_interpolator`, so a method registered later
shows up here without edits. Variants whose constructor options the installed jaxnorm does not
accept are skipped and reported, never faked.
"""

import dataclasses

import jaxnorm

# Extra variants per registered name: (label, constructor options). Tried in this order; an
# option set the class rejects is reported under `skipped`.
_EXTRA: dict[str, tuple[tuple[str, dict], ...]] = {
    "dichotomy": (
        ("dichotomy[eq8]", {"denominator": "eq8"}),
        ("dichotomy[eq9]", {"denominator": "eq9"}),
    ),
    "quadratic": (
        ("quadratic[eq8]", {"denominator": "eq8"}),
        ("quadratic[eq9]", {"denominator": "eq9"}),
    ),
}


@dataclasses.dataclass(frozen=True)
class Variant:
    label: str  # unique name in tables and plots
    method: str  # registry name
    options: dict
    interpolator: jaxnorm.AbstractInterpolator
    recurrent: bool
    equation: str


def interpolator_variants() -> tuple[list[Variant], list[dict]]:
    """(variants, skipped): the default of every registered interpolator, then the extras."""
    out, skipped = [], []
    for info in jaxnorm.methods():
        if info.kind != "interpolator":
            continue
        for label, options in ((info.name, {}),) + _EXTRA.get(info.name, ()):
            try:
                interp = jaxnorm.get_interpolator(info.name, **options)
            except (TypeError, ValueError) as error:
                skipped.append({"label": label, "method": info.name, "reason": str(error)})
                continue
            out.append(
                Variant(label, info.name, options, interp, bool(interp.recurrent), info.equation)
            )
    return out, skipped


def normalizers() -> list[tuple[str, jaxnorm.AbstractNormalizer, str]]:
    """(name, normalizer, equation) for every registered normalizer."""
    return [
        (info.name, jaxnorm.get_normalizer(info.name), info.equation)
        for info in jaxnorm.methods()
        if info.kind == "normalizer"
    ]


SMOKE_LABELS = ("linear", "dichotomy[eq9]", "quadratic[eq9]", "spherical_recurrence")


def select(variants: list[Variant], labels: str | None) -> list[Variant]:
    """The variants named in the comma-separated `labels` (all when None or empty); an
    unknown label is an error naming the available ones."""
    if not labels:
        return variants
    wanted = [x for x in labels.split(",") if x]
    known = {v.label: v for v in variants}
    unknown = [x for x in wanted if x not in known]
    if unknown:
        raise SystemExit(f"Unknown methods {unknown}; available: {sorted(known)}.")
    return [known[x] for x in wanted]
