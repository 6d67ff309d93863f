"""The report's opening, before any figure: what was simulated (the study cited, each rig spelled
out with its masses, string, disc and rubbers, and the operating point with why), then the
settings to use on each rig (the advice stage's verdicts, :meth:`pvard_cosim.report.Report.answer`).
Every number is computed here from the models' constants, none typed."""

from ..advisor import RIGS
from ..physics import SPRINGS, formation_stiffness, spring, top_mass, weight_on_bit
from ..physics.rig import LDS_STACK_SPACE, LDS_STROKE_LIMIT, LDS_TOP_MASS, LOWER_BODY_MASS, DrillString
from ..physics.units import INCH
from .operating_point import PLATES

STUDY = ("*Study of Belleville Springs and Bond Graph Analysis of Passive Vibration Assisted Rotary Drilling "
         "Tool* (Memorial University, Drilling Technology Laboratory)")
SDS_DISC = "9712K86"


def _disc(name):
    disc = spring(name)
    return (f"{name}: {disc.outer_diameter / INCH:g} x {disc.inner_diameter / INCH:g} in, t = "
            f"{disc.thickness / INCH:g} in, H = {disc.height / INCH:g} in (h/t = {disc.h_over_t:.2f})")


def what_was_simulated(report):
    """The study, the two rigs side by side, and the operating point."""
    sds, lds = RIGS["CompliantSDS"], RIGS["CompliantLDS"]
    string = DrillString.sds()
    lds_springs = [name for name in SPRINGS if name.startswith("LDS-")]
    report.text(f"The study {STUDY} models a passive Vibration Assisted Rotary Drilling (p-VARD) tool, a stack of "
                "Belleville disc springs in parallel with rubber dampers in the drill string, on two rigs of its "
                "laboratory, and sweeps the rotary speed, the damping, the stacking and the weight on bit. Here each "
                "rig is written as equation blocks, exported as FMI 2.0 FMUs (top drive, p-VARD tool, drill string "
                "and bit on the formation, rock) and co-simulated; every result is checked against an independently "
                "written reference ODE.")
    report.table(["", f"{sds.name}: {sds.title[4:]}", f"{lds.name}: {lds.title[4:]}"], [
        ["speeds", sds.spoken, lds.spoken],
        ["weight on bit", f"suspended plates: {weight_on_bit(PLATES) / 1e3:.3f} kN at {PLATES} plates, "
                          f"{weight_on_bit(1) - weight_on_bit(0):.1f} N a plate",
         f"pneumatic, {min(lds.search['wob']) / 1e3:g}-{max(lds.search['wob']) / 1e3:g} kN searched"],
        ["top mass (moves on the stack)", f"{top_mass(PLATES):.1f} kg at {PLATES} plates", f"{LDS_TOP_MASS:g} kg"],
        ["p-VARD lower body", f"{LOWER_BODY_MASS:g} kg", f"{LOWER_BODY_MASS:g} kg (the SDS's)"],
        ["drill string", f"{string.outer_diameter / INCH:g} in OD x {string.inner_diameter / INCH:g} in ID x "
                         f"{string.length / INCH:g} in, {string.mass:g} kg: k = {string.stiffness:.3g} N/m, "
                         f"bit {string.lumped_mass:.2f} kg (a third)", "the SDS's (the study gives none)"],
        ["formation", f"a flat punch on concrete: {formation_stiffness():.3g} N/m", "the SDS's"],
        ["disc springs", _disc(SDS_DISC), f"Table 6's {lds_springs[0]} to {lds_springs[-1]}: "
                                          f"{spring(lds_springs[0]).outer_diameter / INCH:g} x "
                                          f"{spring(lds_springs[0]).inner_diameter / INCH:g} in, h/t "
                                          f"{min(spring(n).h_over_t for n in lds_springs):.2f}-"
                                          f"{max(spring(n).h_over_t for n in lds_springs):.2f}"],
        ["rubbers", f"{sds.rubbers} lab rubbers in series (eq. xii)", f"{lds.rubbers} neoprene rings in series (eq. xii)"],
        ["tool limits", "the stack's flat and lift-off", f"{LDS_STACK_SPACE / INCH:g} in of stack space, "
                                                          f"{LDS_STROKE_LIMIT * 1e3:g} mm of travel"],
    ])
    report.text(f"Operating point of Figures 33-35 (inferred: the study gives neither the plates nor which "
                f"stiffness and mass its eq. xii means; the readings stage ranks the choices): I = 20, J = 1, {PLATES} "
                "plates, eq. xii with the stack's tangent stiffness and the top mass, a = 0.5 mm. The claims marked "
                "*inferred from* below are the ones it was chosen by.")


def settings_to_use(report, answers, missing):
    """The advice stage's verdicts, one per rig speed; ``missing``: what to say where it was not run."""
    for kind, text in answers:
        report.blocks.append((kind, text))
    if not answers:
        report.text(missing)
