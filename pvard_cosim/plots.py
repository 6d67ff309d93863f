"""Figures. matplotlib with the Agg backend: files, never windows."""

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .support.files import write_whole  # noqa: E402
from .support.labels import value_label  # noqa: E402  (the figures' labels; the CLI prints the same)


def _save(fig, path, rect=(0, 0, 1, 1)):
    fig.tight_layout(rect=rect)
    write_whole(path, lambda temporary: fig.savefig(temporary, dpi=110, format=Path(path).suffix[1:]))
    plt.close(fig)
    return path


def spring_panels(table, path, title):
    """One subplot per panel of a :func:`~pvard_cosim.spring_curves.panels_table`: loading solid,
    unloading dashed (only where friction opens a loop), one colour per curve; a panel of the
    study's friction law shows the energy-consistent curves in black over it, thin, so that the
    coloured curve it lies on shows beside it. Fonts sized to be read in a 1280 px page."""
    with plt.rc_context({"font.size": 13}):
        return _spring_panels(table, path, title)


def _spring_panels(table, path, title):
    panels = list(dict.fromkeys(table["panel"]))
    columns = min(len(panels), 2)
    rows = math.ceil(len(panels) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.4 * columns + (4.6 if columns == 1 else 0), 4.4 * rows + 0.6),
                             squeeze=False)
    for ax, panel in zip(axes.flat, panels):
        curves = table[table["panel"] == panel]
        laws = set(curves["friction_law"])
        palette = iter(plt.rcParams["axes.prop_cycle"].by_key()["color"])
        for label, curve in curves.groupby("curve", sort=False):
            overlay = len(laws) > 1 and curve["friction_law"].iloc[0] == 0
            colour = "black" if overlay else next(palette)
            width = 0.9 if overlay else 2.6
            ax.plot(curve["deflection_mm"], curve["loading_N"], color=colour, linewidth=width, label=label,
                    zorder=3 if overlay else 2)
            if (curve["loading_N"] != curve["unloading_N"]).any():
                ax.plot(curve["deflection_mm"], curve["unloading_N"], color=colour, linewidth=width, linestyle="--",
                        zorder=3 if overlay else 2)
        ax.set_title(panel)
        ax.set_xlabel("stack deflection [mm]")
        ax.set_ylabel("load [N]")
        ax.grid(alpha=0.3)
    spare = list(axes.flat)[len(panels):]
    for ax in spare:
        ax.axis("off")
    # one key for every panel, where it covers no curve: a spare panel's place, else below
    handles, labels = axes.flat[0].get_legend_handles_labels()
    shared = all(ax.get_legend_handles_labels()[1] == labels for ax in list(axes.flat)[:len(panels)])
    rect = (0, 0, 1, 1)
    if len(panels) == 1:
        axes.flat[0].legend(fontsize="medium", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    elif shared and spare:
        spare[0].legend(handles, labels, loc="center", fontsize="medium", title="curves", frameon=False)
    elif shared:
        fig.legend(handles, labels, loc="lower center", ncol=min(3, len(labels)), fontsize="medium", frameon=False)
        rect = (0, 0.06 * math.ceil(len(labels) / 3) / rows, 1, 1)
    else:
        for ax in list(axes.flat)[:len(panels)]:
            ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.0, 1.0))
    note = "solid: loading, dashed: unloading"
    if table["friction_law"].nunique() > 1:
        note += "; coloured: the study's friction law, black: energy-consistent"
    width = 48 * columns + (36 if columns == 1 else 0)  # characters a title line holds
    fig.suptitle(_wrapped(title, width) + "\n" + _wrapped(f"({note})", width + 8), fontsize="large")
    return _save(fig, path, rect=rect)


def _wrapped(text, width):
    """A title broken into lines that fit the figure (a long one is clipped otherwise)."""
    return "\n".join(textwrap.wrap(text, width))


def validation_errors(table, path, title):
    """Max error of x_top and the amplitude error against the step, one line per master."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for master, rows in table[table["status"] == "ok"].groupby("master", sort=False):
        axes[0].loglog(rows["step"], rows["x_top_max"], "o-", label=master)
        axes[1].loglog(rows["step"], rows["amplitude_error"], "o-", label=master)
    for ax, label in zip(axes, ("max error of x_top / range", "amplitude error (relative)")):
        ax.set_xlabel("communication step H [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="small")
    fig.suptitle(f"co-simulation vs reference: {title}")
    return _save(fig, path)


# how a person reads a built-in system's outputs: the label with its unit, the factor from SI
SERIES = {"x_top": ("top-mass displacement [mm]", 1e3), "delta_stack": ("stack compression [mm]", 1e3),
          "F_bit": ("bit force [kN]", 1e-3), "stroke_used": ("stroke used [1]", 1.0),
          "energy_residual": ("coupling energy residual [J]", 1.0),
          "energy_exchanged": ("energy through couplings [J]", 1.0), "energy_source": ("energy from the rock [J]", 1.0)}


def time_series(frame, path, title, flat_at=None):
    """Each output of a simulation against time, one panel each, in mm and kN where it is a
    built-in system's (another FMU's output by its name); with ``flat_at`` [m], the stack's
    lift-off (0) and flat limits drawn on its compression."""
    names = [c for c in frame.columns if c != "time"]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        label, scale = SERIES.get(name, (name, 1.0))
        ax.plot(frame["time"], frame[name] * scale, lw=0.8)
        if name == "delta_stack" and flat_at is not None and math.isfinite(flat_at):
            for level, limit in ((0.0, "lift-off"), (flat_at, "flat")):
                ax.axhline(level * scale, color="red", lw=0.8, ls="--")
                ax.annotate(limit, (1.0, level * scale), xycoords=("axes fraction", "data"), xytext=(3, 0),
                            textcoords="offset points", va="center", fontsize=8, color="red")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    return _save(fig, path)


def sweep_figure(table, path, title, curves=None, panels=None, x="rpm", system=None, speeds=()):
    """Top-displacement amplitude against ``x``, one curve per value of ``curves`` (one panel per
    value of ``panels``); flat-stack points marked x, lift-off points o, points where the bit
    force goes tensile (the bit would bounce) v, points that did not settle to a periodic
    response +. Unexcited points (no rotation or no rock motion: no amplitude to speak of) are
    left out. With ``system`` (a name, or True to read it from the table's ``system`` column)
    and x = rpm, each curve's natural frequencies (linearised at static equilibrium) are drawn
    as dotted lines in its colour. ``speeds``: the rig's rotary speeds, marked on a speed axis.
    The legend stands beside the axes (it covers no peak) and shows each symbol it names."""
    from .sweep.point import failed

    label, scale = _axis(x)
    drawn = set()  # the symbols drawn, for the legend
    panel_values = sorted(table[panels].unique()) if panels else [None]
    fig, axes = plt.subplots(1, len(panel_values), figsize=(6.4 * len(panel_values) + 2.8, 4.6), squeeze=False)
    for ax, panel in zip(axes[0], panel_values):
        part = table if panel is None else table[table[panels] == panel]
        if "error" in part:
            part = part[~failed(part)]
        for name in ("rpm", "amplitude"):
            if name in part:
                part = part[part[name] > 0]
        if part.empty:  # every point unexcited or failed: the rows say why; nothing to draw here
            ax.text(0.5, 0.5, "no excited point ran to a result", ha="center", va="center", transform=ax.transAxes)
            continue
        groups = part.groupby(curves, sort=True) if curves else [(None, part)]
        for value, rows in groups:
            rows = rows.sort_values(x)
            along = rows[x] * scale
            line, = ax.plot(along, rows["x_top_amplitude"] * 1e3, "-", label=value_label(curves, value))
            unsettled = ~rows["converged"].astype(bool) if "converged" in rows else None
            bounce = rows["F_bit_min"] < 0 if "F_bit_min" in rows else None
            for marked, marker in ((rows["flat"].astype(bool), "x"), (rows["lift_off"].astype(bool), "o"),
                                   (bounce, "v"), (unsettled, "+")):
                if marked is not None and marked.any():
                    ax.plot(along[marked], rows["x_top_amplitude"][marked] * 1e3, marker,
                            color=line.get_color(), mfc="none", ms=7)
                    drawn.add(marker)
            if "bistable" in rows:  # never one answer where there are two: the other orbit beside it
                two = rows["bistable"].fillna(False).astype(bool)
                for _, row in rows[two].iterrows():
                    ax.plot([row[x] * scale] * 2, [row["x_top_amplitude"] * 1e3, row["other_amplitude"] * 1e3], ":",
                            color=line.get_color(), lw=0.8)
                ax.plot(along[two], rows["other_amplitude"][two] * 1e3, "D", color=line.get_color(), mfc="none",
                        ms=5)
                drawn.update("D" if two.any() else "")
            if system and x == "rpm":
                name = rows["system"].iloc[0] if system is True else system
                for speed in _modal_speeds(name, rows, rows[x].max()):
                    ax.axvline(speed, color=line.get_color(), ls=":", lw=1)
                    drawn.add(":")
        # one style for the study's speeds (0-1000 rpm: linear); log only for a span of decades (rigid vs compliant)
        if part[x].min() > 0 and part[x].max() > 100 * part[x].min():
            ax.set_xscale("log")
        if x == "rpm":
            _mark_speeds(ax, speeds, part[x].max())
        ax.set_xlabel(label)
        ax.set_ylabel("top-mass amplitude [mm]")
        ax.set_title(_wrapped(title if panel is None else f"{title}, {value_label(panels, panel)}", 60))
        ax.grid(alpha=0.3)
    _legend_beside(axes[0, -1], drawn | ({"speeds"} if speeds and x == "rpm" else set()))
    return _save(fig, path)


SYMBOLS = {"x": "flat stack", "o": "stack lifts off", "v": "bit bounces (tensile force)", "+": "not settled",
           "D": "the other stable orbit\n(two coexist: the rig's history picks)", ":": "natural frequency"}


def _legend_beside(ax, drawn):
    """The curves' labels and a key of every symbol in ``drawn``, beside ``ax``."""
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    for symbol, meaning in SYMBOLS.items():
        if symbol in drawn:
            handles.append(Line2D([], [], color="gray", ls=":" if symbol == ":" else "", marker=None if symbol == ":"
                                  else symbol, mfc="none"))
            labels.append(meaning)
    if "speeds" in drawn:
        handles.append(Line2D([], [], color="tab:green", lw=6, alpha=0.25))
        labels.append("the rig's speeds")
    if handles:
        ax.legend(handles, labels, fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)


def _mark_speeds(ax, speeds, top):
    """The rig's rotary speeds (those within the axis) as light bands."""
    for speed in speeds:
        if speed <= top:
            ax.axvline(speed, color="tab:green", lw=6, alpha=0.25, zorder=0)


def stack_and_bit(table, path, title, flat_at, speeds=()):
    """What a driller reads off one curve of a sweep against rotary speed: the stack's compression
    range between its lift-off (0) and flat (``flat_at`` [m]) limits, and the downhole WOB's range
    (the bit force) about its value at rest (the table's unexcited run, rpm = 0). Settled runs as
    bands; a run that did not settle is marked + at its worst, not drawn as a value."""
    at_rest = table.loc[table["rpm"] == 0, "F_bit_mean"]
    rows = table[(table["rpm"] > 0)].sort_values("rpm")
    settled = rows["converged"].astype(bool)
    fig, (stack, bit) = plt.subplots(1, 2, figsize=(13.5, 4.6))
    good, bad = rows[settled], rows[~settled]
    stack.fill_between(good["rpm"], good["delta_stack_min"] * 1e3, good["delta_stack_max"] * 1e3, color="tab:blue",
                       alpha=0.35, lw=0, label="stack compression, min to max")
    bit.fill_between(good["rpm"], good["F_bit_min"] * 1e-3, good["F_bit_max"] * 1e-3, color="tab:purple", alpha=0.35,
                     lw=0, label="downhole WOB (bit force), min to max")
    bit.plot(good["rpm"], good["F_bit_mean"] * 1e-3, color="tab:purple", lw=1.2, label="its mean")
    for ax, low, high in ((stack, "delta_stack_min", "delta_stack_max"), (bit, "F_bit_min", "F_bit_max")):
        scale = 1e3 if ax is stack else 1e-3
        if len(bad):
            ax.plot(bad["rpm"], bad[high] * scale, "+", color="black", ms=7, label="not settled (its worst)")
            ax.plot(bad["rpm"], bad[low] * scale, "+", color="black", ms=7)
        _mark_speeds(ax, speeds, rows["rpm"].max())
        ax.set_xlabel(_axis("rpm")[0])
        ax.grid(alpha=0.3)
    stack.axhline(flat_at * 1e3, color="tab:red", ls="--", lw=1, label=f"flat ({flat_at * 1e3:.1f} mm)")
    stack.axhline(0.0, color="tab:orange", ls="--", lw=1, label="lift-off (0)")
    for force in at_rest.iloc[:1]:  # the weight above the bit: the suspended WOB and the tool and string below it
        bit.axhline(force * 1e-3, color="black", ls=":", lw=1, label=f"at rest ({force * 1e-3:.3g} kN)")
    bit.axhline(0.0, color="tab:red", ls="--", lw=1, label="bit bounce (0)")
    stack.set_ylabel("stack compression [mm]")
    bit.set_ylabel("bit force [kN]")
    stack.set_title("the stack against its limits", fontsize="medium")
    bit.set_title("dynamic downhole WOB", fontsize="medium")
    for ax in (stack, bit):
        _legend_beside(ax, {"speeds"} if speeds else set())
    fig.suptitle(_wrapped(title, 110))
    return _save(fig, path)


def _modal_speeds(system, rows, top):
    """The rotary speeds of the natural frequencies, up to ``top``, of the parameters ``rows``
    share (their first row, rpm aside)."""
    from .modes import modes
    from .lumped import DEFAULTS

    first = rows.iloc[0]
    parameters = {n: first[n].item() if hasattr(first[n], "item") else first[n]
                  for n in DEFAULTS[system] if n in rows and n != "rpm"}
    speeds = modes(system, parameters)["rpm"]
    return list(speeds[speeds <= top])


AXES = {"rpm": ("rotary speed [rpm]", 1.0), "wob": ("static weight on bit [kN]", 1e-3),
        "amplitude": ("rock amplitude a [mm]", 1e3), "zeta": ("rubber damping ratio zeta [1]", 1.0)}


def _axis(name):
    """(label, factor from SI) of a parameter's axis, in the unit a person reads."""
    return AXES.get(name, (f"{name} [1]" if name in ("plates", "I", "J", "spring") else name, 1.0))


def operating_map(table, path, title, x, y, ridge=None, speeds=()):
    """Each point coloured by what happens there, worst first: a failed run, two stable orbits
    (which one the rig shows depends on its history), flat stack, beyond the
    tool's travel, bit bounce (negative bit force), stack lift-off, a limited fatigue life (below
    the standard's 2e6-cycle long-life line), or none of these. ``ridge``: (x, y) pairs of the
    natural frequency, drawn as a line; ``speeds``: the rig's, marked."""
    from .sweep.operating_map import OUTCOMES, outcomes

    (x_label, x_scale), (y_label, y_scale) = _axis(x), _axis(y)
    colours = ["tab:gray", "black", "tab:orange", "tab:red", "tab:purple", "tab:blue", "tab:olive", "tab:brown",
               "tab:green"]
    labels = outcomes(table)
    fig, ax = plt.subplots(figsize=(8.8, 5))
    for name, colour in zip(OUTCOMES, colours):
        chosen = table[labels == name]
        if len(chosen):
            ax.scatter(chosen[x] * x_scale, chosen[y] * y_scale, c=colour, s=60, marker="s", label=name)
    if ridge:
        along, across = zip(*ridge)
        ax.plot([v * x_scale for v in along], [v * y_scale for v in across], "k:", lw=1, label="natural frequency")
    if x == "rpm":
        _mark_speeds(ax, speeds, table[x].max())
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(_wrapped(title, 55))
    _legend_beside(ax, {"speeds"} if speeds and x == "rpm" else set())
    return _save(fig, path)


def advice_figure(table, path, names, title, top=6):
    """An :func:`~pvard_cosim.advisor.advise` table: per rig speed (or for the rig's range) the
    ``top`` best settings as bars, the nominal p-VARD index light, the worst case over the box
    dark; a setting rejected at its box is marked x at its nominal index."""
    rig = table.attrs.get("rig", {})
    groups = [(f"{v:g} rpm", table["rpm"] == v) for v in rig["speeds"]] if "speeds" in rig else \
        [(f"{rig['rpm'][0]:g}-{rig['rpm'][1]:g} rpm" if "rpm" in rig else "", table["rpm"].notna())]
    fig, axes = plt.subplots(1, len(groups), figsize=(6.2 * len(groups), 0.5 * top + 2.2), squeeze=False)
    for ax, (speed, inside) in zip(axes.flat, groups):
        best = table[inside].drop_duplicates(names + ["rpm"]).head(top).iloc[::-1]
        y = range(len(best))
        labels = [", ".join(f"{n} {best[n].iloc[k]:g}" for n in names) + ("" if "speeds" in rig else
                  f" @ {best['rpm'].iloc[k]:g} rpm") for k in y]
        ax.barh(y, best["index"], color="tab:blue", alpha=0.35, label="nominal")
        worst = best["worst_index"].where(best["worst_index"] > 0)
        ax.barh(y, worst.fillna(0.0), color="tab:blue", label="worst over the box")
        rejected = best["verdict"] == "rejected" if "verdict" in best else best["index"] < 0
        ax.plot(best["index"][rejected], [k for k, r in zip(y, rejected) if r], "x", color="tab:red", ms=8,
                label="rejected at its box")
        bounded = best["upper"].notna() & best["worst_index"].isna() if "upper" in best else best["index"] < 0
        ax.plot(best["upper"][bounded] if "upper" in best else [], [k for k, b in zip(y, bounded) if b], "|",
                color="tab:blue", ms=14, mew=2, label="worst over the box at most (cannot beat the recommended)")
        ax.set_yticks(list(y), labels, fontsize="small")
        ax.set_xlabel("p-VARD index (dynamic / static WOB)")
        ax.set_title(speed)
        ax.grid(alpha=0.3, axis="x")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize="small", loc="lower center", ncol=2, frameon=False)  # below: covers no bar
    fig.suptitle(_wrapped(title, 60 * len(groups)), fontsize="medium")
    return _save(fig, path, rect=(0, 0.12, 1, 1))


def response_figure(table, path, title, speeds=()):
    """A :func:`~pvard_cosim.orbits.frequency_response`: the top-displacement amplitude of every
    orbit against rotary speed, stable branches solid, unstable dashed, folds marked (triangles),
    and the jumps of a rig ramping its speed up (red) and down (blue) as arrows; lift-off (o) and
    flat (x) orbits marked; ``speeds``: the rig's, marked."""
    fig, ax = plt.subplots(figsize=(8.5, 4.8))
    drawn = set()
    for segment in table.attrs["segments"]:
        stable = segment["stable"]
        ax.plot(segment["rpm"], [a * 1e3 for a in segment["x_top_amplitude"]], "-" if stable else "--",
                color="black", lw=1.6 if stable else 1.2, zorder=3)
    for flag, marker in (("lift_off", "o"), ("flat", "x")):
        marked = table[table[flag].astype(bool)]
        if len(marked):
            ax.plot(marked["rpm"], marked["x_top_amplitude"] * 1e3, marker, color="tab:gray", mfc="none", ms=3,
                    lw=0, alpha=0.6, zorder=2)
            drawn.add(marker)
    folds = table.attrs.get("folds")
    if folds is not None and len(folds):
        ax.plot(folds["rpm"], folds["x_top_amplitude"] * 1e3, "^", color="tab:orange", ms=8, lw=0, label="fold")
    for name, colour in (("up", "tab:red"), ("down", "tab:blue")):
        rows = table.attrs.get(name)
        if rows is None or rows.empty:
            continue
        for k in rows.index[rows["jump"].astype(bool)]:
            before, after = rows.loc[k - 1], rows.loc[k]
            if math.isfinite(after["x_top_amplitude"]):
                ax.annotate("", xy=(after["rpm"], after["x_top_amplitude"] * 1e3),
                            xytext=(before["rpm"], before["x_top_amplitude"] * 1e3),
                            arrowprops=dict(arrowstyle="-|>", color=colour, lw=1.5))
        ax.plot([], [], color=colour, label=f"rig ramping {name}: jump")
    ax.plot([], [], "-", color="black", label="stable")
    ax.plot([], [], "--", color="black", lw=1.0, label="unstable")
    _mark_speeds(ax, speeds, ax.get_xlim()[1])
    ax.set_xlabel(_axis("rpm")[0])
    ax.set_ylabel("top-mass amplitude [mm]")
    ax.set_title(_wrapped(title, 60))
    ax.grid(alpha=0.3)
    _legend_beside(ax, drawn | ({"speeds"} if speeds else set()))
    return _save(fig, path)
