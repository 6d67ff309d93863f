"""Figures. matplotlib with the Agg backend: files, never windows."""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def spring_panels(table, path, title):
    """One subplot per panel of a :func:`~pvard_cosim.spring_curves.panels_table`: loading solid,
    unloading dashed (only where friction opens a loop), one colour per curve."""
    panels = list(dict.fromkeys(table["panel"]))
    columns = min(len(panels), 2)
    rows = math.ceil(len(panels) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.4 * columns, 4.4 * rows), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, panel in zip(axes.flat, panels):
        curves = table[table["panel"] == panel]
        for colour, (label, curve) in zip(colours, curves.groupby("curve", sort=False)):
            ax.plot(curve["deflection_mm"], curve["loading_N"], color=colour, label=label)
            if (curve["loading_N"] != curve["unloading_N"]).any():
                ax.plot(curve["deflection_mm"], curve["unloading_N"], color=colour, linestyle="--")
        ax.set_title(panel)
        ax.set_xlabel("stack deflection [mm]")
        ax.set_ylabel("load [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(f"{title}\n(solid: loading, dashed: unloading)")
    return _save(fig, path)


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


def time_series(frame, path, title):
    """Each output of a simulation against time, one panel each."""
    names = [c for c in frame.columns if c != "time"]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        ax.plot(frame["time"], frame[name], lw=0.8)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    return _save(fig, path)


def sweep_figure(table, path, title, curves=None, panels=None, x="rpm", system=None):
    """Top-displacement amplitude against ``x``, one curve per value of ``curves`` (one panel per
    value of ``panels``); flat-stack points marked x, lift-off points o, points that did not
    settle to a periodic response +. With ``system`` (a name, or True to read it from the table's
    ``system`` column) and x = rpm, each curve's natural frequencies (linearised at static
    equilibrium) are drawn as dotted lines in its colour."""
    from .sweep import failed

    panel_values = sorted(table[panels].unique()) if panels else [None]
    fig, axes = plt.subplots(1, len(panel_values), figsize=(6.4 * len(panel_values), 4.6), squeeze=False)
    for ax, panel in zip(axes[0], panel_values):
        part = table if panel is None else table[table[panels] == panel]
        if "error" in part:
            part = part[~failed(part)]
        groups = part.groupby(curves, sort=True) if curves else [(None, part)]
        for value, rows in groups:
            rows = rows.sort_values(x)
            label = (f"{curves} = {value:g}" if not isinstance(value, str) else value) if curves else None
            line, = ax.plot(rows[x], rows["x_top_amplitude"] * 1e3, "-", label=label)
            unsettled = ~rows["converged"].astype(bool) if "converged" in rows else None
            for marked, marker in ((rows["flat"].astype(bool), "x"), (rows["lift_off"].astype(bool), "o"),
                                   (unsettled, "+")):
                if marked is not None and marked.any():
                    ax.plot(rows[x][marked], rows["x_top_amplitude"][marked] * 1e3, marker,
                            color=line.get_color(), mfc="none", ms=7)
            if system and x == "rpm":
                name = rows["system"].iloc[0] if system is True else system
                for speed in _modal_speeds(name, rows, rows[x].max()):
                    ax.axvline(speed, color=line.get_color(), ls=":", lw=1)
        if part[x].min() > 0 and part[x].max() > 50 * part[x].min():  # e.g. 100 to 12 000 rpm
            ax.set_xscale("log")
        ax.set_xlabel(_label(x))
        ax.set_ylabel("top displacement amplitude [mm]")
        ax.set_title(title if panel is None else f"{title}, {panels} = {panel:g}")
        ax.grid(alpha=0.3)
        if curves:
            ax.legend(fontsize="small", title="x flat, o lift-off, + unsettled\n: natural frequency")
    return _save(fig, path)


def _modal_speeds(system, rows, top):
    """The rotary speeds of the natural frequencies, up to ``top``, of the parameters ``rows``
    share (their first row, rpm aside)."""
    from .modes import modes
    from .reference.systems import DEFAULTS

    first = rows.iloc[0]
    parameters = {n: first[n].item() if hasattr(first[n], "item") else first[n]
                  for n in DEFAULTS[system] if n in rows and n != "rpm"}
    speeds = modes(system, parameters)["rpm"]
    return list(speeds[speeds <= top])


UNITS = {"rpm": "1/min", "wob": "N", "amplitude": "m", "zeta": "-", "plates": "-", "I": "-", "J": "-", "spring": "-"}


def _label(name):
    return f"{name} [{UNITS[name]}]" if name in UNITS else name


def operating_map(table, path, system, x, y, ridge=None):
    """Each point coloured by what happens there, worst first: a failed run, flat stack, beyond the
    tool's travel, bit bounce (negative bit force), stack lift-off, or none of these. ``ridge``: (x, y)
    pairs of the natural frequency, drawn as a line."""
    import numpy as np

    from .sweep import failed

    # the SDS tool's travel is its stack's stroke: beyond it the stack is flat; the LDS tool's
    # 32 mm is shorter than a stack of spring #1 (33 mm), which runs out of travel first
    classes = [("failed run", lambda r: r["failed"]), ("stack flat", lambda r: bool(r["flat"])),
               ("over stroke", lambda r: r["stroke_used"] > 1), ("bit bounce", lambda r: r["F_bit_min"] < 0),
               ("stack lift-off", lambda r: bool(r["lift_off"])), ("safe", lambda r: True)]
    colours = ["tab:gray", "tab:orange", "tab:red", "tab:purple", "tab:blue", "tab:green"]
    table = table.assign(failed=failed(table))
    labels = np.array([next(k for k, (_, test) in enumerate(classes) if test(row)) for _, row in table.iterrows()])
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, ((name, _), colour) in enumerate(zip(classes, colours)):
        chosen = table[labels == k]
        if len(chosen):
            ax.scatter(chosen[x], chosen[y], c=colour, s=60, marker="s", label=name)
    if ridge:
        ax.plot(*zip(*ridge), "k:", lw=1, label="natural frequency")
    ax.set_xlabel(_label(x))
    ax.set_ylabel(_label(y))
    ax.set_title(f"{system}: operating map")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return _save(fig, path)
