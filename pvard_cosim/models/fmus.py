"""What ``pvard_cosim/fmus/`` holds: the component FMUs of the co-simulation partitions, the
system FMUs and the systems' coupling descriptions.

The partition (docs/fmus.md, "Co-Simulation partition"): stiff elements never straddle an FMU boundary. TopDrive answers a
velocity to the force the p-VARD puts on it; PVARDTool answers forces to the velocities of its
two ends; DrillString (lower body, string, bit, formation) answers its top velocity and the
force on the rock; BitRock is the rock's motion (its force input is the reaction, unused).
"""

from pathlib import Path

from fmpy import read_model_description

from pvard_cosim.blocks import FORCE_OUT, VELOCITY_OUT
from pvard_cosim.fmu.build import FmuSpec
from pvard_cosim.fmu.coupling_description import describe, text
from pvard_cosim.physics.rig import LDS_RUBBERS

from .drilling import BitRock, DrillString, PneumaticTopDrive, PVARDTool, TopDrive
from . import systems
from .systems import SDS_SPRING, CompliantLDS, CompliantSDS, RigidSDS


SYSTEM_EXPERIMENT = (5.0, 1e-3, 1e-6)

COMPONENTS = {
    "TopDrive": FmuSpec("TopDrive", lambda: TopDrive("TopDrive"), {"flange_b": VELOCITY_OUT}),
    "PVARDTool": FmuSpec("PVARDTool", lambda: PVARDTool("PVARDTool", SDS_SPRING),
                         {"flange_a": FORCE_OUT, "flange_b": FORCE_OUT}),
    "DrillString": FmuSpec("DrillString", lambda: DrillString("DrillString"),
                           {"flange_a": VELOCITY_OUT, "flange_b": FORCE_OUT}),
    "BitRock": FmuSpec("BitRock", lambda: BitRock("BitRock"), {"flange": VELOCITY_OUT}),
    # the rigid string (no p-VARD lower body: its top is the string's spring, so it answers a
    # force to the top drive's velocity) and the LDS's own top drive and tool
    "RigidDrillString": FmuSpec("RigidDrillString", lambda: DrillString("RigidDrillString", lower_body_mass=None),
                                {"flange_a": FORCE_OUT, "flange_b": FORCE_OUT}),
    "PneumaticTopDrive": FmuSpec("PneumaticTopDrive", lambda: PneumaticTopDrive("PneumaticTopDrive"),
                                 {"flange_b": VELOCITY_OUT}),
    "LDSPVARDTool": FmuSpec("LDSPVARDTool", lambda: PVARDTool("LDSPVARDTool", None, J=2, rubbers=LDS_RUBBERS),
                            {"flange_a": FORCE_OUT, "flange_b": FORCE_OUT}),
}

# Which component FMU each child of a system is, for co-simulation; the couplings themselves
# come from the system's connect() statements and the FMUs' causality.
PARTITIONS = {
    "RigidSDS": {"top": "TopDrive", "drill": "RigidDrillString", "rock": "BitRock"},
    "CompliantSDS": {"top": "TopDrive", "pvard": "PVARDTool", "drill": "DrillString", "rock": "BitRock"},
    "CompliantLDS": {"top": "PneumaticTopDrive", "pvard": "LDSPVARDTool", "drill": "DrillString", "rock": "BitRock"},
}

SYSTEMS = {name: FmuSpec(name, system, {}, SYSTEM_EXPERIMENT)
           for name, system in (("RigidSDS", RigidSDS), ("CompliantSDS", CompliantSDS), ("CompliantLDS", CompliantLDS))}

ALL = {**COMPONENTS, **SYSTEMS}


def coupling_text(system, folder):
    """The text of ``system``'s coupling description (``<system>.json``), from its model and the
    interfaces of the component FMUs in ``folder``."""
    partition = PARTITIONS[system]
    variables = {child: {v.name: v for v in read_model_description(str(Path(folder) / f"{fmu}.fmu")).modelVariables}
                 for child, fmu in partition.items()}
    return text(describe(getattr(systems, system)(), partition, variables))
