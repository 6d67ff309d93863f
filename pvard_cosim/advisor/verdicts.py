"""What an advice says: each row's verdict and why, the table in the order a reader wants it
(what to use first, then what survives, what was not shown to be better, what breaks), and one
plain sentence per rig speed in the parts a technician sets."""

import math

import numpy as np

from ..parameters import plain
from ..support.labels import value_label
from .index import broken

RANKS = {"recommended": 0, "survives": 1, "bounded": 2, "not judged": 3, "rejected": 4, "nominal": 1}


def order(table, targets, robust):
    """``table`` with ``verdict`` and ``why`` per row, sorted by them."""
    if table.empty:
        return table
    table = table.copy()
    fixed = targets.fixed
    group = table["rpm"].astype(float) if fixed else np.zeros(len(table))
    survives = table["worst_index"] > 0
    best = table.assign(_group=group)[survives].groupby("_group")["worst_index"].max()
    verdict, why = [], []
    for label, row in table.iterrows():
        g = float(row["rpm"]) if fixed else 0.0
        bound = float(best.get(g, 0.0))
        if not robust:
            verdict.append("nominal" if row["index"] > 0 else "rejected")
            why.append("" if row["index"] > 0 else _nominally(row))
        elif survives[label]:
            verdict.append("survives")
            why.append(str(row["worst_case"]))
        elif row["worst_index"] == 0:
            verdict.append("rejected")
            why.append(str(row["worst_case"]))
        elif not math.isnan(row["upper"]):
            verdict.append("bounded")
            why.append(f"at most {row['upper']:.3g} ({row['upper_where']}): cannot beat {bound:.3g}, the best worst case"
                       f"{f' at {g:g} rpm' if fixed else ''}")
        elif row["index"] == 0:
            verdict.append("rejected")
            why.append(_nominally(row))
        else:
            verdict.append("not judged")
            why.append(f"its nominal index {row['index']:.3g} cannot beat {bound:.3g}, the best worst case"
                       f"{f' at {g:g} rpm' if fixed else ''}" if row["index"] <= bound else
                       "not reached: the most candidates judged per speed were")
    table["verdict"], table["why"] = verdict, why
    if robust:
        for g in best.index:
            rows = table[(table["verdict"] == "survives") & ((table["rpm"] == g) if fixed else True)]
            table.loc[rows["worst_index"].idxmax(), "verdict"] = "recommended"
    rank = table["verdict"].map(RANKS)
    value = np.where(table["verdict"].isin(["recommended", "survives"]), table["worst_index"], table["index"])
    table = table.assign(_rank=rank, _value=value).sort_values(["_rank", "_value", "index"],
                                                               ascending=[True, False, False])
    return table.drop(columns=["_rank", "_value"]).reset_index(drop=True)


def _nominally(row):
    if str(row.get("error", "") or "") not in ("", "nan"):
        return f"the nominal run failed: {row['error']}"
    if not bool(row["converged"]):
        return "the nominal run did not settle"
    return f"at the nominal point {broken(row)}"


def verdicts(rig, targets, table, names):
    """One sentence per rig speed (one for a range): the recommended setting in parts, its
    worst case and where it is tightest; or that none searched survives its box there, the best
    nominal one and what breaks it, and the nearest one-step change that survives, if any."""
    said = []
    groups = [(s, table["rpm"] == s, f"At {s:g} rpm") for s in targets.speeds] if targets.fixed else \
        [(list(targets.span), table["rpm"].notna(), f"Over {targets.spoken()}")]
    for speed, inside, opening in groups:
        rows = table[inside]
        chosen = rows[rows["verdict"] == "recommended"]
        if len(chosen) and not bool(chosen.iloc[0]["neighbour"]):
            row = chosen.iloc[0]
            said.append(_said(speed, row, f"{opening}: {setting_in_parts(rig, row, names, targets.fixed)}: "
                                          f"{_worst(row)}."))
            continue
        nominal = rows[~rows["neighbour"] & (rows["index"] > 0)].sort_values("index", ascending=False)
        if nominal.empty:
            said.append(_said(speed, None, f"{opening} no setting searched has an index above 0: every run breaks a "
                                           "constraint or does not settle."))
            continue
        top = nominal.iloc[0]
        text = (f"{opening} no setting searched survives its box: the best nominal one, "
                f"{setting_in_parts(rig, top, names, targets.fixed)} (index {top['index']:.2f}), "
                f"{_breaks(top)}.")
        if len(chosen):
            row = chosen.iloc[0]
            text += (f" The nearest change that survives: {row['change']}, "
                     f"{setting_in_parts(rig, row, names, targets.fixed)}: {_worst(row)}.")
        else:
            text += " No one-step change of the best nominal settings survives either."
        said.append(_said(speed, chosen.iloc[0] if len(chosen) else None, text))
    return said


def _said(speed, row, text):
    return {"rpm": speed, "setting": None if row is None else {k: plain(v) for k, v in row.items()}, "text": text}



def setting_in_parts(rig, row, names, fixed):
    """A setting as a technician sets it: the discs and their stacking, the stack's height, the
    plates or the WOB, the rubbers' damping coefficient, and (in a range) the speed."""
    discs = f"{int(row['I'])} x {int(row['J'])} {row['disc']} discs (I in series x J in parallel, {row['stack_height']:.1f} mm high"
    if "fits" in row and isinstance(row["fits"], (bool, np.bool_)):
        discs += f", {'fits' if row['fits'] else 'does not fit'} the tool's {rig.stack_space * 1e3:.0f} mm"
    load = (f"{int(row['plates'])} plate{'s' if int(row['plates']) != 1 else ''}" if rig.wob == "plates"
            else f"WOB {row['wob'] / 1e3:g} kN")
    rubbers = (f"{rig.rubbers} rubbers of b = {row['rubber_damping']:.0f} N s/m each in series "
               f"(zeta = {row['zeta']:g})")
    extra = [n for n in names if n not in ("I", "J", "plates", "wob", "zeta", "spring")]
    others = "".join(f", {value_label(n, plain(row[n]))}" for n in extra)
    speed = "" if fixed else f", at {row['rpm']:g} rpm"
    return f"{discs}), {load}, {rubbers}{others}{speed}"


def _worst(row):
    life = ("the discs in long life all over the box" if row["box_long_life"] is True or row["box_long_life"] == 1.0
            else f"disc life {row['box_hours']:.3g} h at worst")
    return (f"p-VARD index {row['index']:.2f} nominal, {row['worst_index']:.2f} at worst over its box; tightest: "
            f"{row['tightest']}, {_margin(row)} at {row['tightest_where']}; {life}")


def _margin(row):
    value, unit = row["tightest_margin"], row["tightest_unit"]
    if unit == "mm":
        return f"{value:.2f} mm left"
    if unit == "N":
        return f"the bit pressed by {value:.0f} N at least"
    return "long life" if math.isinf(value) else f"{value:.3g} h of life"


def _breaks(row):
    if row["verdict"] in ("rejected", "bounded") and row["worst_case"]:
        return f"fails at its box: {row['worst_case']}"
    return f"was not judged ({row['why']})"
