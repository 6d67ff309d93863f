"""The data dictionary: every column of the CSV files the main job writes, its unit (SI, as stored) and what it
means. Units: "1" a dimensionless number or a count, "" text, "flag" True/False (empty: not known), "JSON" JSON text.
A "revolution" is one cycle of the rock's excitation (rpm x lobes per minute; lobes = 1 throughout the study)."""

COLUMNS = {
    # The setting: the parameters of a run (the FMUs' names, docs/fmus.md)
    "spring": ("1", "The LDS tool's disc: Table 6 spring number 1-4 (the catalogue part LDS-1 ... LDS-4)."),
    "I": ("1", "Discs in series in the stack (groups stacked alternately, each adding its deflection)."),
    "J": ("1", "Discs in parallel, nested in each group of the stack (each adding its load)."),
    "plates": ("1", "Suspended weight plates on the SDS: the top mass (its WOB mechanism and the plates) weighs "
                    "0.8313 + 0.1487 x plates kN (in readings.csv: the plates the study's claims are checked at)."),
    "wob": ("N", "The LDS's static load on the tool from above (the pneumatic cylinders' push plus the top drive's "
                 "weight, 0-100 kN); the bit carries it plus the weight of the tool's lower body and the bit."),
    "zeta": ("1", "Damping ratio of one rubber, eq. xii: each rubber's coefficient is b = 2 zeta sqrt(k m), k the "
                  "stack's tangent stiffness at its static compression and m the top mass; n rubbers in series "
                  "give b/n."),
    "amplitude": ("m", "The rock's displacement amplitude a: the formation under the bit moves a sin(2 pi rpm/60 t)."),
    "mu_e": ("1", "Edge friction coefficient of the discs: of a disc's edge sliding on what it bears on."),
    "mu_s": ("1", "Surface friction coefficient between the nested discs of a group (parallel discs sliding on each "
                  "other)."),
    "rpm": ("rpm", "Rotary speed; the rock is excited at rpm/60 cycles per second; 0: an unexcited run at static "
                   "equilibrium."),
    # The steady state of a run (analysis/steady_state.py)
    "x_top_amplitude": ("m", "The largest half swing (half the peak-to-peak) of the top mass's displacement (from "
                             "its static equilibrium, down positive) over a revolution of the steady window: the last "
                             "revolution once settled, else those of the run's second half; 0 unexcited."),
    "delta_stack_min": ("m", "The least compression of the stack over the steady window, static compression included "
                             "(compression positive; 0 or less: lifted off); empty for the rigid string. This and "
                             "the other extremes are the FMUs' own between the samples (every integrator step, "
                             "kinks located): the system FMU's within 0.05 um and 0.3 N of the reference's where the "
                             "stack lands every revolution, the co-simulation's at its 1 ms step within 16 um and "
                             "0.54 % of the bit force's swing, and a co-simulated row within 1 % of a flag's "
                             "threshold is run again at 0.2 ms, within 1.2 um and 0.07 % (tools/extremes_error.py)."),
    "delta_stack_max": ("m", "The largest compression of the stack over the steady window, static compression included "
                             "(compression positive); empty for the rigid string."),
    "F_bit_min": ("N", "The least bit-rock force over the steady window (compression positive; 0 or less: the bit left "
                       "the rock)."),
    "F_bit_mean": ("N", "The time mean of the bit-rock force over the steady window: the static downhole weight on bit "
                        "(the weight of everything above the bit)."),
    "F_bit_max": ("N", "The largest bit-rock force over the steady window (compression positive)."),
    "stroke_used": ("1", "The stack's largest compression over the tool's travel: the stack's own flat compression "
                         "I h0 on the SDS, the tool's 32 mm on the LDS (1: the travel is used up); empty for the rigid "
                         "string."),
    "flat": ("flag", "Sweep rows: the stack reached its flat compression I h0 (every series disc flat) in the steady "
                     "window. readings.csv: the study's claim reproduced that the stack (I = 20, J = 1, "
                     "zeta = 0.15) is not flat at a 1.4 mm rock amplitude and goes flat within 10 % above it."),
    "lift_off": ("flag", "The stack's compression reached 0 in the steady window: the tool's plates separated."),
    "energy_dissipated_per_cycle": ("J", "The work the rock's motion does on the bit per revolution (mean over the "
                                         "steady window): in steady state what the string and tool dissipate per "
                                         "revolution; 0 unexcited."),
    "settled_time": ("s", "When the response settled: the end of the first of two successive revolutions after which "
                          "the transient had less than 0.2 % of the amplitude left to change; empty if it never "
                          "settled, 0 unexcited."),
    "converged": ("flag", "The run settled to a periodic steady state and passed the physical checks (energy residual, "
                          "stack within the tool's travel): the row is to be trusted."),
    "bistable": ("flag", "Another stable periodic orbit coexists at this setting and speed (found by continuation in "
                         "speed), so the rig's history picks which one it shows; empty where not known."),
    "other_amplitude": ("m", "Where bistable: the top-mass amplitude of the other stable orbit (the one farthest from "
                             "this row's); empty otherwise."),
    # Disc fatigue (analysis/duty.py, physics/fatigue.py)
    "stress_max": ("MPa", "The upper stress of one disc's cycle at its critical point (II or III, the lower inner or "
                          "outer edge, whichever has the larger stress range), tension positive, per DIN EN 16984."),
    "stress_range": ("MPa", "The stress range (upper minus lower stress) of one disc's cycle at its critical point II "
                            "or III."),
    "cycles_to_failure": ("1", "Stress cycles (one per revolution) to a fatigue crack by the DIN EN 16983 diagrams "
                               "(Machinery's Handbook fit); 2e6 when long_life; empty where not estimated (thickness "
                               "group 3, fewer than 1e4 cycles, no stack)."),
    "hours_to_failure": ("h", "cycles_to_failure at the excitation's frequency (rpm/60 cycles per second), in hours; "
                              "when long_life the time to 2e6 cycles, a lower bound; inf unexcited."),
    "preload_ok": ("flag", "Each disc's static compression is at least the standard's minimum preload for dynamic "
                           "duty, 15 % of its cone height h0 (False without a stack)."),
    "long_life": ("flag", "The cycle lies at or above the 2e6-cycle line: fatigue resistant by the standard (False "
                          "without a stack)."),
    # The run's cost and checks (sweep/point.py, sweep/store.py)
    "energy_error": ("1", "The co-simulation coupling's energy residual over the energy the couplings carried, the "
                          "worst steady revolution (above 1e-3 the row is not trusted); empty without coupling or "
                          "unexcited."),
    "simulated_time": ("s", "Simulated time the run covered: until it settled, was seen unable to settle, or reached "
                            "its limit (at most 40 s); 1 s for an unexcited run."),
    "macro_steps": ("1", "Macro (communication) steps the co-simulation master took; empty without a master or for "
                         "a failed run."),
    "fmu_steps": ("1", "fmi2DoStep calls of all FMUs together; empty without a master or for a failed run."),
    "error": ("", "Why the row is not to be trusted (the run failed, the energy residual is too large, the stack left "
                  "the tool's travel); empty when sound."),
    "point_key": ("JSON", "The run's parameters as JSON, names sorted, values as floats: the row's identity in the "
                          "store a resumed run checks against."),
    # The p-VARD index and its constraints (advisor/index.py)
    "dynamic_wob": ("N", "Dynamic downhole weight on bit: half the bit force's peak-to-peak swing, (F_bit_max - "
                         "F_bit_min) / 2."),
    "flat_margin": ("1", "Room before the stack goes flat, as a share of its flat compression: 1 - delta_stack_max / "
                         "(I h0) (negative: broken)."),
    "lift_off_margin": ("1", "Room before the stack lifts off, as a share of its flat compression: delta_stack_min / "
                             "(I h0) (negative: broken)."),
    "bit_contact_margin": ("1", "Room before the bit leaves the rock: F_bit_min / F_bit_mean (0 or less: contact "
                                "lost)."),
    "stroke_margin": ("1", "Travel left: 1 - stroke_used (negative: over-stroked)."),
    "flat_margin_mm": ("mm", "Compression left before the stack goes flat: I h0 - delta_stack_max."),
    "lift_off_margin_mm": ("mm", "Compression left before the stack lifts off: delta_stack_min."),
    "stroke_margin_mm": ("mm", "The tool's travel left at the largest compression: (1 - stroke_used) x travel."),
    "fatigue_margin": ("1", "Disc life over the hours required (100 h) minus 1 (negative: too short); inf when "
                            "long_life, empty where the life is not estimated."),
    "bit_contact_lost": ("flag", "The bit force reached 0 in the steady window: the bit left the rock."),
    "over_stroke": ("flag", "The stack's largest compression reached the tool's travel (stroke_used >= 1)."),
    "fatigue_limited": ("flag", "The discs are not long life and their life is below the hours required (100 h) or not "
                                "estimated."),
    "margin": ("1", "The tightest of the five share margins (flat, lift-off, bit contact, stroke, fatigue): how far "
                    "the point is from losing its index."),
    "index": ("1", "The p-VARD index at the nominal point: dynamic_wob / F_bit_mean; 0 where the stack goes flat or "
                   "lifts off, the bit loses contact, the stroke runs out, the disc life is below the hours required "
                   "(100 h), or the run failed or did not settle."),
    # The worst case over the tolerance box (advisor/robust.py)
    "worst_index": ("1", "The lowest index of any stable orbit in the box (speed +-3 %, zeta and rock amplitude "
                         "+-20 %, mu_e = mu_s 0.05-0.15); 0 where a constraint breaks, two stable orbits coexist or no "
                         "orbit is found; empty where not judged to the end."),
    "worst_margin": ("1", "The tightest share margin over the box's stable orbits (the constraint named in "
                          "tightest); empty unless every orbit in the box keeps its index."),
    "tightest": ("", "The constraint tightest over the box: flat, lift-off, bit contact, stroke or disc life."),
    "tightest_margin": ("mm, N or h", "That constraint's margin where tightest, in tightest_unit: mm of stack or "
                                      "travel, the least bit force in N, or the disc life in h (inf: long life)."),
    "tightest_unit": ("", "The unit of tightest_margin: mm, N or h."),
    "tightest_where": ("", "Where in the box the tightest margin lies: the speed (and its offset from the nominal), "
                           "the zeta and rock amplitude sides, and mu."),
    "stack_margin_mm": ("mm", "The least compression left, before flat or before lift-off, over every stable orbit in "
                              "the box; empty unless every orbit keeps its index."),
    "box_long_life": ("flag", "The discs are long life at every stable orbit in the box (empty: not judged)."),
    "box_hours": ("h", "The shortest disc life over the box's stable orbits; inf when box_long_life; empty unless "
                       "every orbit keeps its index."),
    "upper": ("1", "Where the judgement stopped early: what the worst index is at most (from the smallest-response "
                   "run, or the lowest index met at a sample), since it cannot beat the best found; inf: that run did "
                   "not settle."),
    "upper_where": ("", "Where in the box upper was found (speed, zeta and rock sides, mu), or why it is infinite."),
    "worst_case": ("", "The box's judgement in one sentence: the tightest margin and where, what breaks and where, or "
                       "the bound."),
    # The parts and the verdict (advisor/plan.py, rigs.py, verdicts.py, search.py)
    "neighbour": ("flag", "The row is a one-step change of one of the best nominal settings, tried because none "
                          "survived its box at this rig speed."),
    "change": ("", "For a neighbour, the step from the setting it was made from (e.g. one plate more); empty "
                   "otherwise."),
    "disc": ("", "The catalogue part of the discs: 9712K86 (McMaster-Carr, the SDS) or LDS-1 ... LDS-4 (Table 6)."),
    "rubber_damping": ("N s/m", "The damping coefficient of each rubber that zeta means on this rig: b = 2 zeta "
                                "sqrt(k m), k the stack's tangent stiffness at its static compression, m the top "
                                "mass."),
    "rubbers": ("1", "Neoprene rubbers in series in the tool (SDS 3, LDS 8)."),
    "stack_height": ("mm", "The stack's free (unloaded) height: I (h0 + J t)."),
    "fits": ("flag", "The stack's free height fits the LDS tool's 5 in (127 mm) of stack space."),
    "verdict": ("", "recommended (the best worst index per rig speed, the LDS's over its range), survives, bounded "
                    "(shown unable to beat it), not judged, or rejected (broken over the box or at the nominal "
                    "point)."),
    "why": ("", "The reason for the verdict: the worst case, the bound, or what the nominal run did."),
    # The readings stage (study/readings.py, readings.py)
    "reading": ("", "The reading of eq. xii's equivalent stiffness and mass: stack (the stack's tangent stiffness and "
                    "the top mass) or string (the whole model reduced to one degree of freedom)."),
    "figure35": ("flag", "Of Figure 35's stacks (I = 15, 20, 25; J = 1, 2) at these plates, the one resonating nearest "
                         "300 rpm is within 5 % of it (linearised)."),
    "figure36": ("flag", "Of Figure 36's plates (0, 2, 4, 6; I = 25, J = 2), the one resonating nearest 300 rpm is "
                         "within 5 % of it (linearised; the same in every row)."),
    "rigid": ("flag", "The rigid string at these plates resonates within 10 % of the study's 900 rad/s."),
    "trends": ("flag", "The linearised resonance falls with I (15, 20, 25 at J = 1) and rises with J (1 to 2 at "
                       "I = 20), as in Figure 35."),
    "reproduced": ("1", "How many of the five claims (figure35, figure36, flat, rigid, trends) this reading and plates "
                        "reproduce."),
    "miss": ("1", "The mean relative miss |ours / study's - 1| of figure35_rpm and figure36_rpm against 300 rpm, "
                  "flat_from against 1.4 mm and rigid_omega against 900 rad/s (1 where not found): breaks ties."),
    "figure35_rpm": ("rpm", "The linearised natural frequency, as a rotary speed, of Figure 35's stack nearest "
                            "300 rpm."),
    "figure36_rpm": ("rpm", "The linearised natural frequency, as a rotary speed, of Figure 36's plates nearest "
                            "300 rpm."),
    "rigid_omega": ("rad/s", "The rigid string's (no tool) slowest natural frequency at these plates, linearised."),
    "flat_from": ("m", "The least rock amplitude on a 0.05 mm grid (0.5-2.5 mm) at which the stack (I = 20, J = 1) "
                       "goes flat at a speed within 4 % of its resonance (at zeta_equivalent); empty if not flat up "
                       "to 2.5 mm."),
    "not_flat_at": ("m", "The largest rock amplitude on that grid at which the stack stays off flat; empty if flat "
                         "already at 0.5 mm."),
    "zeta_equivalent": ("1", "The rubber damping ratio run in the stack reading that gives the rubbers' coefficient "
                             "this reading gives at zeta = 0.15."),
    # Spring curves (spring_curves.py)
    "panel": ("", "The figure's panel: the disc or geometry its curves share (e.g. h/t, diameter ratio, LDS spring)."),
    "curve": ("", "The curve's label: the stacking (I, J) or the friction pair, and whether it is the "
                  "energy-consistent overlay."),
    "mu_edge": ("1", "The curve's edge friction coefficient (mu_e)."),
    "mu_surface": ("1", "The curve's surface friction coefficient between nested discs (mu_s)."),
    "friction_law": ("1", "The stack friction law: 0 energy-consistent (the models'), 1 the study's eq. xxv as "
                          "written."),
    "deflection_mm": ("mm", "The stack's compression, from unloaded (0) to flat (I h0)."),
    "loading_N": ("N", "The stack's load at that compression while compressing (the loading branch)."),
    "unloading_N": ("N", "The stack's load at that compression while relaxing (the unloading branch; equal to loading "
                         "without friction)."),
}

GROUPS = {
    "The setting (parameters)": ("spring", "I", "J", "plates", "wob", "zeta", "amplitude", "mu_e", "mu_s", "rpm"),
    "The steady state": ("x_top_amplitude", "delta_stack_min", "delta_stack_max", "F_bit_min", "F_bit_mean",
                         "F_bit_max", "stroke_used", "flat", "lift_off", "energy_dissipated_per_cycle", "settled_time",
                         "converged", "bistable", "other_amplitude"),
    "Disc fatigue (DIN EN 16983)": ("stress_max", "stress_range", "cycles_to_failure", "hours_to_failure", "preload_ok",
                                    "long_life"),
    "The run's cost and checks": ("energy_error", "simulated_time", "macro_steps", "fmu_steps", "error", "point_key"),
    "The p-VARD index and its constraints": ("dynamic_wob", "flat_margin", "lift_off_margin", "bit_contact_margin",
                                             "stroke_margin", "flat_margin_mm", "lift_off_margin_mm",
                                             "stroke_margin_mm", "fatigue_margin", "bit_contact_lost", "over_stroke",
                                             "fatigue_limited", "margin", "index"),
    "The worst case over the box": ("worst_index", "worst_margin", "tightest", "tightest_margin", "tightest_unit",
                                    "tightest_where", "stack_margin_mm", "box_long_life", "box_hours", "upper",
                                    "upper_where", "worst_case"),
    "The advice": ("neighbour", "change", "disc", "rubber_damping", "rubbers", "stack_height", "fits", "verdict",
                   "why"),
    "The readings stage": ("reading", "figure35", "figure36", "rigid", "trends", "reproduced", "miss", "figure35_rpm",
                           "figure36_rpm", "rigid_omega", "flat_from", "not_flat_at", "zeta_equivalent"),
    "Spring curves": ("panel", "curve", "mu_edge", "mu_surface", "friction_law", "deflection_mm", "loading_N",
                      "unloading_N"),
}


def page():
    """The data dictionary as a Markdown page (docs/data.md is this, regenerated, tested)."""
    lines = ["# The data: every column of the main job's CSV files", "",
             "Each CSV the main job (`pvard-cosim study`) writes, column by column: its unit as stored (SI; the "
             "report and the figures show mm and kN) and what it means. Generated from `pvard_cosim/columns.py`, "
             "which `tests/test_study.py` checks against every CSV a study writes.", "",
             "[← pvard-cosim](../README.md) · [all pages](index.md)", ""]
    for heading, names in GROUPS.items():
        lines += [f"## {heading}", "", "| column | unit | meaning |", "|---|---|---|"]
        lines += [f"| `{name}` | {COLUMNS[name][0] or '-'} | {COLUMNS[name][1]} |" for name in names] + [""]
    return "\n".join(lines)
