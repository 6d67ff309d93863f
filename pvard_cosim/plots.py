"""Figures. matplotlib with the Agg backend: files, never windows."""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
