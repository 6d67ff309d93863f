"""The linearisation at static equilibrium (the lumped model's analytic Jacobian at rest):
natural frequencies, rotary speeds and damping ratios of its modes, and its periodic response
to the rock. Stack friction is linearised stick-free: the tangent stiffness of the frictionless
curve, no damping (friction is a hysteresis whose damping depends on the amplitude; the
regularisation of its sign would put a steep viscous term at rest that hides every tool mode)."""

import numpy as np
import pandas as pd

from .physics import excitation
from .lumped import make, start_names
from .parameters import check_values


def modes(system, parameters=None):
    """One row per underdamped mode, slowest first: omega [rad/s], f [Hz], rpm (the rotary speed
    whose excitation frequency it is: f over the rock's ``lobes`` per revolution), zeta."""
    model = make(system, check_values(system, parameters))
    eigenvalues = np.linalg.eigvals(model.jacobian(0.0, np.zeros(len(model.nominal)), sliding=False))
    oscillating = eigenvalues[eigenvalues.imag > 0]
    omega = np.abs(oscillating)
    order = np.argsort(omega)
    omega, zeta = omega[order], -oscillating.real[order] / omega[order]
    return pd.DataFrame({"omega": omega, "f": omega / (2 * np.pi), "rpm": excitation.rpm_of(omega, model.rock.lobes),
                         "zeta": zeta})


def periodic_start(system, parameters=None):
    """The state at t = 0 of the linearised system's periodic response to the rock's motion
    a sin(omega t), as start parameters (``top.s_start``, ``top.v_start``, ...): a run started
    there begins on the periodic orbit, up to the nonlinearity. Zero without excitation."""
    return dict(zip(start_names(system), map(float, linear_response(system, parameters).imag)))


def linear_response(system, parameters=None):
    """The complex amplitudes of the state (positions, then velocities) in the linearised
    system's periodic response to the rock, a sin(omega t) = Im(a e^{i omega t})."""
    model = make(system, check_values(system, parameters))
    n = len(model.nominal)
    omega, a = model.rock.omega, model.rock.amplitude
    if omega == 0 or a == 0:
        return np.zeros(n, dtype=complex)
    by_position, by_velocity = model.rock_input()
    # y' = A y + b_s s_rock + b_v v_rock with s_rock = Im(a e^{i omega t}), v_rock = Im(i omega a e^{i omega t})
    return np.linalg.solve(1j * omega * np.eye(n) - model.jacobian(0.0, np.zeros(n), sliding=False),
                           a * (by_position + 1j * omega * by_velocity))
