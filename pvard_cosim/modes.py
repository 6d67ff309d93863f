"""Natural frequencies from the linearisation at static equilibrium: the eigenvalues of the
reference model's analytic Jacobian at rest, as frequencies, rotary speeds and damping ratios."""

import numpy as np
import pandas as pd

from .reference.systems import make


def modes(system, parameters=None):
    """One row per underdamped mode, slowest first: omega [rad/s], f [Hz], rpm (the rotary speed
    whose excitation frequency it is), zeta."""
    model = make(system, parameters)
    eigenvalues = np.linalg.eigvals(model.jacobian(0.0, np.zeros(len(model.nominal))))
    oscillating = eigenvalues[eigenvalues.imag > 0]
    omega = np.abs(oscillating)
    order = np.argsort(omega)
    omega, zeta = omega[order], -oscillating.real[order] / omega[order]
    return pd.DataFrame({"omega": omega, "f": omega / (2 * np.pi), "rpm": omega / (2 * np.pi) * 60, "zeta": zeta})
