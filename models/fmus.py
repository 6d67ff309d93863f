"""What fmus/ holds: the component FMUs of the co-simulation partition and the system FMUs.

Partition (DESIGN.md): stiff elements never straddle an FMU boundary. TopDrive answers a
velocity to the force the p-VARD puts on it; PVARDTool answers forces to the velocities of its
two ends; DrillString (lower body, string, bit, formation) answers its top velocity and the
force on the rock; BitRock is the rock's motion (its force input is the reaction, unused).
"""

from pvard_cosim.blocks import FORCE_OUT, VELOCITY_OUT
from pvard_cosim.fmu import FmuSpec

from .drilling import BitRock, DrillString, PVARDTool, TopDrive
from .systems import SDS_SPRING, CompliantLDS, CompliantSDS, RigidSDS

SYSTEM_EXPERIMENT = (5.0, 1e-3, 1e-6)

COMPONENTS = {
    "TopDrive": FmuSpec("TopDrive", lambda: TopDrive("TopDrive"), {"flange_b": VELOCITY_OUT}),
    "PVARDTool": FmuSpec("PVARDTool", lambda: PVARDTool("PVARDTool", SDS_SPRING),
                         {"flange_a": FORCE_OUT, "flange_b": FORCE_OUT}),
    "DrillString": FmuSpec("DrillString", lambda: DrillString("DrillString"),
                           {"flange_a": VELOCITY_OUT, "flange_b": FORCE_OUT}),
    "BitRock": FmuSpec("BitRock", lambda: BitRock("BitRock"), {"flange": VELOCITY_OUT}),
}

SYSTEMS = {name: FmuSpec(name, system, {}, SYSTEM_EXPERIMENT)
           for name, system in (("RigidSDS", RigidSDS), ("CompliantSDS", CompliantSDS), ("CompliantLDS", CompliantLDS))}

ALL = {**COMPONENTS, **SYSTEMS}
