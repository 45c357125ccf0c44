"""Method names on the command line: the only place where a string becomes a method object.

A method is given as its canonical label (`dichotomy[eq9]`, `dichotomy[eq9,depth=4]`,
`spherical_recurrence[m=256]`, as `method.label`, `jaxnorm demo` and the tables print it) or as
`NAME[:OPTION]`:

- `linear`, `slerp`, `spherical`: no option;
- `dichotomy:F`, `quadratic:F`: the factor `1/sqrt(2 + z)`, `F` one of `exact`, `eq8`, `eq9`,
  or coefficients separated by `/` (ascending, fitted on `jaxnorm.Z_DOMAIN`),
  e.g. `dichotomy:0.6812/-0.1185/0.014`;
- `spherical_recurrence:M`: span length `M` in pixels.
"""


def _factor(text: str):
    import jaxnorm

    named = {"exact": jaxnorm.ExactFactor(), "eq8": jaxnorm.EQ8, "eq9": jaxnorm.EQ9}
    if text in named:
        return named[text]
    try:
        coefficients = [float(c) for c in text.split("/")]
    except ValueError:
        raise ValueError(
            f"unknown factor {text!r}: use exact, eq8, eq9 or ascending coefficients such as "
            "0.681/-0.119/0.014"
        ) from None
    return jaxnorm.PolynomialFactor(coefficients, jaxnorm.Z_DOMAIN)


def parse_interpolator(spec: str):
    """The interpolator object named by `spec` (see the module docstring); `ValueError` naming
    the choices otherwise."""
    import jaxnorm

    # Every label of `jaxnorm.paper.INTERPOLATORS` is read by the rules below (tested), so the
    # paper's reproduction is imported only for the message of an unknown method.
    spec = spec.strip()
    if spec.endswith("]") and "[" in spec:
        return _from_label(spec)
    name, colon, option = spec.partition(":")
    plain = {"linear": jaxnorm.Linear, "slerp": jaxnorm.Slerp, "spherical": jaxnorm.Spherical}
    if name in plain:
        if colon:
            raise ValueError(
                f"the method {name!r} takes no :OPTION (only dichotomy, quadratic and "
                f"spherical_recurrence do, e.g. dichotomy:eq9); use {name}"
            )
        return plain[name]()
    if colon and not option:
        raise ValueError(
            f"give an option after ':', e.g. {name}:"
            + ("64" if name == "spherical_recurrence" else "eq9")
        )
    if name == "dichotomy":
        return jaxnorm.Dichotomy(_factor(option)) if colon else jaxnorm.Dichotomy()
    if name == "quadratic":
        return jaxnorm.Quadratic(_factor(option)) if colon else jaxnorm.Quadratic()
    if name == "spherical_recurrence":
        if not colon:
            return jaxnorm.SphericalRecurrence()
        try:
            return jaxnorm.SphericalRecurrence(int(option))
        except ValueError:
            raise ValueError(
                f"spherical_recurrence:M needs a positive integer span length M; got {option!r}"
            ) from None
    from jaxnorm.paper import INTERPOLATORS

    labels = ", ".join(m.label for m in INTERPOLATORS)
    raise ValueError(
        f"unknown method {spec!r}; choose one of {labels} (or NAME:OPTION, see --help)"
    )


def _from_label(label: str):
    """A canonical label `NAME[OPTION,...]` (see `AbstractInterpolator.label`) to its method."""
    import jaxnorm

    name, _, rest = label[:-1].partition("[")
    options = [o for o in rest.split(",") if o]
    keywords: dict = {}
    factor = None
    for option in options:
        key, equals, value = option.partition("=")
        if name in ("dichotomy", "quadratic") and not equals and key != "renormalize":
            factor = _factor(key)
        elif name == "dichotomy" and key == "renormalize" and not equals:
            keywords["renormalize"] = True
        elif (name, key) in (("dichotomy", "depth"), ("spherical_recurrence", "m")) and equals:
            try:
                keywords[key] = int(value)
            except ValueError:
                raise ValueError(f"{key}= needs an integer in {label!r}; got {value!r}") from None
        else:
            raise ValueError(f"unknown option {option!r} in method label {label!r}")
    classes = {
        "dichotomy": jaxnorm.Dichotomy,
        "quadratic": jaxnorm.Quadratic,
        "spherical_recurrence": jaxnorm.SphericalRecurrence,
    }
    if name not in classes:
        raise ValueError(f"method {name!r} takes no options; got {label!r}")
    if factor is not None:
        return classes[name](factor, **keywords)
    return classes[name](**keywords)
