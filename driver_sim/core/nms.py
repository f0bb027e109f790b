# SPDX-License-Identifier: Apache-2.0
"""Neuromuscular-system (NMS) filters N1(s) and N(s), Odhams (2006) eqs. 3.23-3.26, 3.34-3.36."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.errors import ConfigError

__all__ = ['NmsParams', 'nms_lead_state_space', 'nms_simple_state_space', 'nms_transfer']

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class NmsParams:
    """Second-order NMS with the lead compensator of eq. 3.24.

    Attributes
    ----------
    freq_hz : float
        Natural frequency omega_n [Hz] (section 3.3: 1 Hz).
    damping : float
        Damping ratio xi [-] (0.707 for G_V, 0.45 for G_VI-G_VIII, section 3.3).
    lead_freq_hz : float
        Lead cut-on omega_cut [Hz]; fixed at 9 Hz for every NMS model (section 3.2.5).
    lead_damping : float
        Lead damping xi_cut [-]; fixed at 0.707 (section 3.2.5).
    """

    freq_hz: float = 1.0
    damping: float = 0.707
    lead_freq_hz: float = 9.0
    lead_damping: float = 0.707

    def __post_init__(self) -> None:
        for name in ('freq_hz', 'damping', 'lead_freq_hz', 'lead_damping'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'nms {name} must be finite and > 0, got {v!r}; set '
                                  f'nms_{name} in the driver parameter file')

    @property
    def omega_n(self) -> float:
        """omega_n [rad/s]."""
        return 2.0 * np.pi * self.freq_hz

    @property
    def omega_cut(self) -> float:
        """omega_cut [rad/s]."""
        return 2.0 * np.pi * self.lead_freq_hz


def nms_simple_state_space(nms: NmsParams) -> tuple[FloatArray, FloatArray]:
    """State space of N1(s), eq. 3.25: states ``[delta, delta_dot]``, input delta_nms.

    Parameters
    ----------
    nms : NmsParams
        NMS parameters (the lead is ignored).

    Returns
    -------
    A : (2, 2) ndarray
        ``[[0, 1], [-omega_n^2, -2 xi omega_n]]`` [1/s^2, 1/s].
    B : (2, 1) ndarray
        ``[[0], [omega_n^2]]``. The output delta is the first state.
    """
    wn, xi = nms.omega_n, nms.damping
    A = np.array([[0.0, 1.0], [-wn * wn, -2.0 * xi * wn]])
    B = np.array([[0.0], [wn * wn]])
    return A, B


def nms_lead_state_space(nms: NmsParams,
                         ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """State space of N(s) with the lead term, eqs. 3.34-3.36.

    Parameters
    ----------
    nms : NmsParams
        NMS parameters.

    Returns
    -------
    A : (2, 2) ndarray
        As `nms_simple_state_space` (eq. 3.34), states ``[delta, delta_dot]``.
    B : (2, 1) ndarray
        As `nms_simple_state_space`.
    C : (1, 2) ndarray
        ``[a_lead, b_lead]`` of eq. 3.36.
    D : (1, 1) ndarray
        ``[[c_lead]]``; ``delta_out = C x + D delta_nms`` (eq. 3.35).

    Notes
    -----
    From ``delta_out = delta + 2 xi_cut/omega_cut delta_dot + delta_ddot/omega_cut^2`` with
    the NMS equation substituted for ``delta_ddot``::

        a_lead = 1 - (omega_n/omega_cut)^2
        b_lead = 2 (xi_cut - xi omega_n/omega_cut) / omega_cut
        c_lead = (omega_n/omega_cut)^2
    """
    A, B = nms_simple_state_space(nms)
    r = nms.omega_n / nms.omega_cut
    a_lead = 1.0 - r * r
    b_lead = 2.0 * (nms.lead_damping - nms.damping * r) / nms.omega_cut
    c_lead = r * r
    return A, B, np.array([[a_lead, b_lead]]), np.array([[c_lead]])


def nms_transfer(nms: NmsParams) -> tuple[FloatArray, FloatArray]:
    """Numerator and denominator of N(s), eq. 3.24, highest power first.

    Parameters
    ----------
    nms : NmsParams
        NMS parameters.

    Returns
    -------
    num : (3,) ndarray
        ``[1/omega_cut^2, 2 xi_cut/omega_cut, 1]``.
    den : (3,) ndarray
        ``[1/omega_n^2, 2 xi/omega_n, 1]``. N(0) = 1.
    """
    wc, wn = nms.omega_cut, nms.omega_n
    num = np.array([1.0 / wc ** 2, 2.0 * nms.lead_damping / wc, 1.0])
    den = np.array([1.0 / wn ** 2, 2.0 * nms.damping / wn, 1.0])
    return num, den
