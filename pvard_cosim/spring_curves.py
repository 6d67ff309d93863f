"""Load-deflection curves of disc-spring stacks, and the study's Figures 20 and 40-43.

A curve is a frictionless stack or a stack with one (mu_e, mu_s) pair; with friction it has a
loading and an unloading branch (the hysteresis loop of chapter 5). The study's friction figures
are drawn with its own friction law (eq. xxv as written), and the energy-consistent loop of
their strongest friction is overlaid (docs/friction.md).
"""

from dataclasses import dataclass

import numpy as np

from .physics import SPRINGS, DiscSpring, SpringStack
from .physics.friction import ENERGY, STUDY
from .physics.units import MM
from .support.files import write_frame

CURVE_POINTS = 401


@dataclass(frozen=True)
class Panel:
    title: str
    stacks: tuple  # of (label, SpringStack)


def curve_table(stack, points=CURVE_POINTS):
    """Deflection from 0 to flat, with the loading and unloading loads."""
    import pandas as pd  # here: the command line reads this module's figure numbers without pandas

    deflection = np.linspace(0.0, stack.stroke, points)
    return pd.DataFrame({
        "deflection_mm": deflection / MM,
        "loading_N": stack.load(deflection, +1.0),
        "unloading_N": stack.load(deflection, -1.0),
    })


def panels_table(panels):
    import pandas as pd

    frames = []
    for panel in panels:
        for label, stack in panel.stacks:
            table = curve_table(stack)
            table.insert(0, "friction_law", stack.friction_law)
            table.insert(0, "mu_surface", stack.mu_surface)
            table.insert(0, "mu_edge", stack.mu_edge)
            table.insert(0, "J", stack.parallel)
            table.insert(0, "I", stack.series)
            table.insert(0, "curve", label)
            table.insert(0, "panel", panel.title)
            frames.append(table)
    return pd.concat(frames, ignore_index=True)


def friction_variants(disc, series, parallel, pairs, law=ENERGY):
    """One stack per (mu_e, mu_s) pair, labelled by it."""
    return tuple((f"mu_e={e:g}, mu_s={s:g}", SpringStack(disc, series, parallel, e, s, friction_law=law))
                 for e, s in pairs)


def study_friction(disc, series, parallel, pairs):
    """The study's curves (its friction law) and, overlaid, the energy-consistent loop of the
    strongest friction pair (the last)."""
    mu_e, mu_s = pairs[-1]
    corrected = (f"energy-consistent: mu_e={mu_e:g}, mu_s={mu_s:g}",
                 SpringStack(disc, series, parallel, mu_e, mu_s, friction_law=ENERGY))
    return friction_variants(disc, series, parallel, pairs, STUDY) + (corrected,)


def _mm_disc(r1, r2, t, H):
    return DiscSpring(2 * r2 * MM, 2 * r1 * MM, t * MM, H * MM)


# Geometry of Figures 20 and 40-42 (mm): H = 1.7, r1 = 18.08, r2 = 24.45.
H_STUDY, R1_STUDY, R2_STUDY = 1.7, 18.08, 24.45
FRICTION_41 = ((0.3, 0.0), (0.3, 0.1), (0.3, 0.3))  # mu_e = 0.3, mu_s = 0, 0.1, 0.3 (5.5.1)


def figure_20():
    """Stacking configurations (frictionless), t = 0.85 mm; the caption names no I, J: we show
    single, two and three in series, two and three in parallel, and 2 x 2."""
    disc = _mm_disc(R1_STUDY, R2_STUDY, 0.85, H_STUDY)
    configs = ((1, 1), (2, 1), (3, 1), (1, 2), (1, 3), (2, 2))
    stacks = tuple((f"I={i}, J={j}", SpringStack(disc, i, j)) for i, j in configs)
    return [Panel("t = 0.85 mm", stacks)]


def figure_40():
    """The friction loop, t = 0.5 mm, I = 3, J = 2, several (mu_e, mu_s)."""
    disc = _mm_disc(R1_STUDY, R2_STUDY, 0.5, H_STUDY)
    pairs = ((0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (0.3, 0.1), (0.3, 0.3))
    return [Panel("I = 3, J = 2", study_friction(disc, 3, 2, pairs))]


def figure_41():
    """h/t = 0.5, 1, 1.4, 2.4 at H = 1.7 mm (t = H/(1 + h/t)), I = J = 2."""
    panels = []
    for ratio in (0.5, 1.0, 1.4, 2.4):
        disc = _mm_disc(R1_STUDY, R2_STUDY, H_STUDY / (1 + ratio), H_STUDY)
        stacks = study_friction(disc, 2, 2, ((0.0, 0.0),) + FRICTION_41)
        panels.append(Panel(f"h/t = {ratio:g} ({disc.spring_class})", stacks))
    return panels


def figure_42():
    """Diameter ratio 1.4, 1.6, 2 at r2 = 24.45 mm, t = 0.5 mm, H = 1.7 mm, I = J = 2."""
    panels = []
    for ratio in (1.4, 1.6, 2.0):
        disc = _mm_disc(R2_STUDY / ratio, R2_STUDY, 0.5, H_STUDY)
        stacks = study_friction(disc, 2, 2, ((0.0, 0.0),) + FRICTION_41)
        panels.append(Panel(f"gamma = {ratio:g}", stacks))
    return panels


def figure_43():
    """The LDS springs #1-#4 (Table 6), I = J = 2 as the text of 5.6 says (the caption's
    "I = 1" disagrees with it), mu_e = 0.3 with mu_s = 0 and 0.3."""
    panels = []
    for number in range(1, 5):
        disc = SPRINGS[f"LDS-{number}"]
        stacks = study_friction(disc, 2, 2, ((0.0, 0.0), (0.3, 0.0), (0.3, 0.3)))
        panels.append(Panel(f"LDS spring #{number}, h/t = {disc.h_over_t:.2f} ({disc.spring_class})", stacks))
    return panels


TITLES = {
    20: "Figure 20: stacking configurations (H = 1.7, r1 = 18.08, r2 = 24.45, t = 0.85 mm)",
    40: "Figure 40: friction loop (H = 1.7, r1 = 18.08, r2 = 24.45, t = 0.5 mm, I = 3, J = 2)",
    41: "Figure 41: free height to thickness ratio (H = 1.7, r1 = 18.08, r2 = 24.45 mm, I = J = 2)",
    42: "Figure 42: diameter ratio (H = 1.7, r2 = 24.45, t = 0.5 mm, I = J = 2)",
    43: "Figure 43: LDS p-VARD springs (Table 6), I = J = 2",
}
FIGURES = {20: figure_20, 40: figure_40, 41: figure_41, 42: figure_42, 43: figure_43}


def figure(number):
    try:
        return FIGURES[number]()
    except KeyError:
        raise ValueError(f"figure {number} is not one of the study's spring figures {sorted(FIGURES)}") from None


def write_figure(number, out):
    """The study's Figure ``number``: CSV and PNG in ``out``; returns their paths."""
    from . import plots  # matplotlib, loaded only by a verb that draws
    panels = figure(number)
    table = panels_table(panels)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / f"figure_{number}.csv"
    write_frame(csv, table)
    png = plots.spring_panels(table, out / f"figure_{number}.png", TITLES[number])
    return csv, png
