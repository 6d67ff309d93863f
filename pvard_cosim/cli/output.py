"""What the command line writes and prints: its output paths checked before any work (and the
folders it made removed again when it ends in a user error), results written whole, and the
summaries a terminal reads."""

import os
from pathlib import Path

from ..support.files import writable_target, write_text
from ..support.labels import kn, mm, setting_text, value_label

MADE = []  # folders this command made: removed again, if still empty, when it ends in a user error


def writable_folder(path):
    """``path`` as a folder a command can write into, made if missing: checked before any work."""
    folder = Path(path)
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        MADE.extend(missing)
        probe = folder / ".pvard-cosim-writable"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"--out {path}: cannot write there ({error.strerror or error})") from None
    return folder


def writable_file(path):
    """``path`` as a file a command can write (its name, and the file itself where it exists),
    its folder made if missing: checked before any work."""
    file = writable_target(Path(path), "--out")  # before the folder is made: nothing of the user's replaced
    writable_folder(file.parent)
    try:
        if file.is_dir():
            raise ValueError(f"--out {path}: is a folder; give a file name")
        if file.exists():
            if not os.access(file, os.W_OK):
                raise PermissionError(13, "it is read-only")
        else:
            file.write_bytes(b"")
            file.unlink()
    except OSError as error:
        raise ValueError(f"--out {path}: cannot write it ({error.strerror or error})") from None
    return file


def unmake():
    """The folders this command made and left empty, removed (deepest first)."""
    for folder in MADE:
        try:
            folder.rmdir()
        except OSError:  # not empty (something was written), or gone
            pass
    MADE.clear()


def response_summary(table):
    """The folds and the bands of speed with two stable orbits, as a terminal reads them."""
    folds = table.attrs["folds"]
    lines = ["folds (where the rig jumps):" if len(folds) else "no fold: one stable orbit at every speed"]
    for _, fold in folds.iterrows():
        lines.append(f"  {fold['kind']} at {fold['rpm']:.2f} rpm, amplitude {fold['x_top_amplitude'] * 1e3:.3f} mm")
    for direction in ("up", "down"):
        path = table.attrs[direction]
        for k in path.index[path["jump"].astype(bool)]:
            before, after = path.loc[k - 1], path.loc[k]
            lines.append(f"  ramping {direction}: jumps between {before['rpm']:.2f} and {after['rpm']:.2f} rpm from "
                         f"{before['x_top_amplitude'] * 1e3:.3f} to {after['x_top_amplitude'] * 1e3:.3f} mm")
    for ended in table.attrs["ended"]:
        lines.append(f"  continuation {ended}")
    return "\n".join(lines)


OPERATING = ("spring", "I", "J", "plates", "wob", "zeta", "amplitude", "rpm")  # what a technician sets


def departures(system, parameters):
    """The line a verb prints before it runs: the operating point it runs at, as the parameters
    that differ from ``system``'s defaults (the FMUs' own: the study's operating point)."""
    from ..catalog import top_level_defaults

    defaults = top_level_defaults(system)
    changed = {n: v for n, v in parameters.items() if n not in defaults or float(v) != float(defaults[n])}
    if not changed:
        shown = {n: defaults[n] for n in OPERATING if n in defaults}
        return f"{system} at its defaults, the study's operating point: {setting_text(shown)}"
    was = ", ".join(f"{value_label(n, v)} (default {value_label(n, defaults[n]).split(' = ', 1)[1]})"
                    if n in defaults else value_label(n, v) for n, v in changed.items())
    return f"{system} at its defaults (the study's operating point) but {was}"


def rig_speeds(system):
    """The few rotary speeds the rig of ``system`` runs (the SDS's, with or without the tool), to
    mark on its speed axes; none for the LDS, which runs a range."""
    from ..physics.rig import SDS_SPEEDS

    return SDS_SPEEDS if system in ("CompliantSDS", "RigidSDS") else ()


def steady_summary(frame, system, parameters):
    """One line on a run of a built-in system: its steady state (the top mass's amplitude, the
    stack's range against its lift-off and flat limits, the bit force's range) or why the run
    gives none. Judged by the rule every sweep point is (:func:`~pvard_cosim.analysis.steady_state.steady_state`)."""
    import math

    from ..analysis.steady_state import CYCLES_SETTLED, persistence, steady_state
    from ..lumped import DEFAULTS
    from ..modes import modes
    from ..physics.excitation import period
    from ..travel import strokes_of

    values = {**DEFAULTS[system], **parameters}
    cycles_per_minute, amplitude = values["rpm"] * values["lobes"], values["amplitude"]
    if "delta_stack" not in frame:  # the rigid string has no stack
        frame = frame.assign(delta_stack=math.nan)
    flat_at, travel = strokes_of(system, values)
    excited = cycles_per_minute > 0 and amplitude != 0
    persist = persistence(modes(system, parameters), period(cycles_per_minute)) if excited else 1.0
    try:
        metrics = steady_state(frame, cycles_per_minute, amplitude, flat_at, travel, persist=persist)
    except ValueError:
        return (f"no steady state to report: {frame['time'].iloc[-1]:g} s is under {CYCLES_SETTLED + 1} revolutions "
                f"at {values['rpm']:g} rpm (give a longer --stop-time)")
    when = (f"steady state from {metrics['settled_time']:.3g} s" if metrics["converged"] else
            f"NOT SETTLED by {frame['time'].iloc[-1]:g} s (the worst of its second half, not a steady state; give a "
            "longer --stop-time)")
    parts = [f"{when}: top-mass amplitude {mm(metrics['x_top_amplitude'])}"]
    if math.isfinite(flat_at):
        low, high = metrics["delta_stack_min"], metrics["delta_stack_max"]
        state = "lifts off" if low <= 0 else "flat at the crests" if high >= flat_at else "between its limits"
        parts.append(f"stack compression {mm(low)} to {mm(high)} ({state}: lift-off at 0, flat at {mm(flat_at)})")
    parts.append(f"bit force {kn(metrics['F_bit_min'])} to {kn(metrics['F_bit_max'])}")
    if metrics["problem"]:
        parts.append(metrics["problem"])
    return "; ".join(parts)


def box_text(counts):
    tolerances, mu = counts["tolerances"], counts["mu"]
    return (f"rpm +-{tolerances['rpm']:.0%}, zeta +-{tolerances['zeta']:.0%}, amplitude +-{tolerances['amplitude']:.0%}, "
            f"friction mu {mu[0]:g}-{mu[1]:g}")


def replacement_tag(replace):
    """A store name's part that tells one replacement from another: component, FMU, a digest."""
    import hashlib

    digest = hashlib.sha256(repr(sorted((c, str(g)) for c, g in replace.items())).encode())
    for given in replace.values():
        digest.update(Path(given if isinstance(given, str) else given[0]).read_bytes())
    names = "_".join(f"{c}={Path(g if isinstance(g, str) else g[0]).stem}" for c, g in sorted(replace.items()))
    return f"{names}-{digest.hexdigest()[:8]}"


__all__ = ["MADE", "writable_folder", "writable_file", "unmake", "write_text", "departures",
           "rig_speeds", "steady_summary", "response_summary",
           "box_text", "replacement_tag"]
