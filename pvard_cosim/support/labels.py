"""How a value reads to a person: a rock amplitude in mm, a weight on bit in kN, the rest as the
models declare it. The data (CSV, stores, the FMUs) keep SI; this is only what is printed and drawn."""

SHOWN_IN = {"amplitude": ("a", 1e3, "mm"), "wob": ("WOB", 1e-3, "kN")}


def value_label(name, value):
    """``name = value`` in the unit a person reads (``a = 0.5 mm``); a string is its own label."""
    if name is None:
        return None
    if isinstance(value, str):
        return value
    unit = SHOWN_IN.get(name, (name, 1.0, ""))[2]
    return f"{SHOWN_IN.get(name, (name,))[0]} = {shown(name, value)}{' ' + unit if unit else ''}"


def setting_text(values):
    """Several ``name = value`` labels, comma-separated, in their order."""
    return ", ".join(value_label(n, v) for n, v in values.items())


def mm(metres, digits=3):
    """A length [m] as a person reads it: ``4.49 mm``."""
    return f"{metres * 1e3:.{digits}g} mm"


def kn(newtons, digits=3):
    """A force [N] as a person reads it: ``1.27 kN``."""
    return f"{newtons * 1e-3:.{digits}g} kN"


def column_label(name):
    """A table column of a parameter, headed in the unit a person reads (``a [mm]``)."""
    symbol, _, unit = SHOWN_IN.get(name, (name, 1.0, ""))
    return f"{symbol} [{unit}]" if unit else name


def shown(name, value):
    """A parameter's value in the unit :func:`column_label` heads it with."""
    return f"{value * SHOWN_IN.get(name, (name, 1.0, ''))[1]:g}"
