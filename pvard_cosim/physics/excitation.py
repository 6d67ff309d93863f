"""The rock's excitation (4.2.4): ``lobes`` cycles per revolution of the string at ``rpm``
revolutions per minute. Written once; each formula keeps the order of its operations, so that
every caller gets the same bits as the FMUs' generated code. ``pi``: sympy's, for the equation
blocks."""

import math


def revolutions_per_second(rpm):
    return rpm / 60


def omega(rpm, lobes=1, pi=math.pi):
    """The excitation's angular frequency [rad/s]."""
    return 2 * pi * rpm / 60 * lobes


def period(rpm, lobes=1):
    """The excitation's period [s]: one lobe passing."""
    return 60.0 / rpm / lobes


def rpm_of(omega, lobes=1):
    """The rotary speed [rpm] whose excitation has angular frequency ``omega`` [rad/s]."""
    return omega / (2 * math.pi) * 60 / lobes
