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
