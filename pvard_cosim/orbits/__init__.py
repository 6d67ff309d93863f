"""Periodic orbits near resonance: shooting on the one-revolution map (:mod:`.shooting`),
branches by pseudo-arclength continuation in the rotary speed (:mod:`.continuation`), and the
frequency response with its folds and the jumps a rig sees (:mod:`.response`)."""

from .period_map import ENGINES, period_map
from .response import frequency_response
from .shooting import NotConverged, Orbit, shoot

__all__ = ["frequency_response", "period_map", "shoot", "Orbit", "NotConverged", "ENGINES"]
