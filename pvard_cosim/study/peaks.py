"""A curve's peak: its largest stable orbit. Where the continuation followed the curve (where it
can fold), its stable branches hold it; elsewhere the largest settled sample is refined between
the grid speeds either side of it by continuation on the system FMU, since a sample is a point of
the curve, seldom its top. Kept beside the figure's store (``figure<N>.csv.peaks.json``), so that
the figure's table and the claims read the same peaks, each computed once."""

import json

import numpy as np

from ..analysis.steady_state import peak
from ..support.files import write_text
from ..sweep.bistable import FollowedCurves
from .operating_point import SYSTEM

SETTING = ("I", "J", "plates", "zeta", "amplitude")
MAX_ORBITS = 60  # orbits a refinement follows at most: it spans two grid steps


def curve_peaks(store, table, names, system=SYSTEM):
    """{values of ``names``: (amplitude [m], rpm) or None} per curve of ``system``'s sweep
    ``table`` kept in ``store``, in the order of the values."""
    followed = {}
    for token, found in FollowedCurves(store).results.items():
        setting = json.loads(token)
        followed.setdefault(tuple(float(setting[n]) for n in names), []).extend(found.get("segments", []))
    cache = store.with_name(store.name + ".peaks.json")
    known = json.loads(cache.read_text()) if cache.exists() else {}
    peaks = {}
    for values, group in table.groupby(names):
        values = tuple(float(v) for v in (values if isinstance(values, tuple) else (values,)))
        segments = followed.get(values, [])
        top = peak(group, segments)
        if top is not None and not segments:
            setting = {n: float(group[n].iloc[0]) for n in SETTING if n in group}
            token = json.dumps({**setting, "sample": list(top)}, sort_keys=True)
            if token not in known:
                known[token] = list(refined(system, group, setting, top))
                write_text(cache, json.dumps(known))  # each as it is found: a stopped stage keeps them
            top = tuple(known[token])
        peaks[values] = top
    return peaks


def refined(system, group, setting, top):
    """``top`` (amplitude, rpm), the largest settled sample of a curve no continuation followed,
    against the largest stable orbit between the settled grid speeds either side of it."""
    from ..orbits import frequency_response
    from ..orbits.shooting import NotConverged

    speeds = np.sort(group.loc[group["converged"].astype(bool) & (group["rpm"] > 0), "rpm"].unique())
    k = int(np.searchsorted(speeds, top[1]))
    low, high = float(speeds[max(k - 1, 0)]), float(speeds[min(k + 1, len(speeds) - 1)])
    if not low < high:
        return top
    try:
        orbits = frequency_response(system, rpm=(low, high), parameters=setting, max_points=MAX_ORBITS)
    except (NotConverged, RuntimeError):  # the sample stands: it is a settled orbit
        return top
    stable = orbits[orbits["stable"].astype(bool)]
    if stable.empty:
        return top
    best = stable.loc[stable["x_top_amplitude"].idxmax()]
    return max(tuple(top), (float(best["x_top_amplitude"]), float(best["rpm"])))
