# SPDX-License-Identifier: Apache-2.0
"""The bridge's column safety: cut the motor when the force feedback generates energy.

The vehicle closes a virtual centring spring and damper on the column,
``T = -(K_col delta + lambda_col delta')`` (core.steering_column), over a loop that is
delayed by CAN, ROS and the hosts' scheduling. A delay tau turns the spring partly into
a negative damper: ``-K delta(t - tau) ~ -K delta(t) + K tau delta'(t)``, so the loop is
passive (dissipative) only while ``K tau < lambda`` — tau < lambda_col / K_col = 50 ms with
the thesis's column (Table A.6.2), and less at higher frequencies. Beyond that the motor
pumps energy into the column and, with the inertia J, the oscillation grows until the torque
saturates and the column swings from end stop to end stop.

This is a time-domain passivity observer (Hannaford and Ryu 2002). With ``W(t1, t2)`` the
work the motor did on the column between two wheel frames,
``W = sum_k T_k (delta_k - delta_{k-1})`` (T_k the torque applied over the frame interval
that ended at delta_k), any passive centring force feedback — a spring ``s(delta)`` that
pushes towards 0 with ``|s| <= T_max`` plus any damping, whatever its stiffness — can give
back at most the energy its spring held at t1::

    W(t1, t2) <= U(delta(t1)) <= T_max |delta(t1)|      for every t1 <= t2

(U the spring's potential, ``int_0^delta s``). The guard keeps
``E_gen = max over t1 of (W(t1, t2) - T_max |delta(t1)|)``, the energy the force feedback
generated that no passive spring could have, and trips when it exceeds ``energy_j``
(BridgeParams.guard_energy_j). The
hand's work does not enter (only the motor's torque does), so a driver steering, holding
or letting go of the wheel never trips it; a delayed loop that goes unstable trips it
within a few cycles of growth, long before the end stops.

Frames that come late (a stalled host) still come in order, so the sum stays exact; the
observer is not reset by a silence of the wheel, which a busy host causes most when the
loop is least stable. A lost frame folds two intervals into one (an error of a frame's
work); a device coming back after a silence reports the torque its own watchdog cut, 0.
"""

from __future__ import annotations

import math

from driver_sim.errors import ConfigError

__all__ = ['ColumnGuard']


class ColumnGuard:
    """Passivity observer of the motor's force feedback (see the module docstring).

    Parameters
    ----------
    energy_j : float
        Trip when E_gen exceeds this [J], > 0 (inf: never).
    max_torque_nm : float
        T_max, the largest torque the motor can be sent [N m] (the bridge's limit).

    Attributes
    ----------
    tripped : bool
        The guard has tripped since the last `arm`: the motor must be cut.
    trips : int
        Trips so far.
    generated_j : float
        E_gen now [J] (0 when armed afresh).
    peak_generated_j : float
        The largest E_gen seen since the last `arm` [J].
    """

    def __init__(self, energy_j: float, max_torque_nm: float) -> None:
        if not energy_j > 0.0:
            raise ConfigError(f'guard energy_j must be > 0 (inf: off), got {energy_j!r}; set '
                              'guard_energy_j in the can_bridge parameters')
        if not (math.isfinite(max_torque_nm) and max_torque_nm > 0.0):
            raise ConfigError(f'max_torque_nm must be finite and > 0, got {max_torque_nm!r}')
        self.energy_j = float(energy_j)
        self.max_torque_nm = float(max_torque_nm)
        self.trips = 0
        self.tripped = False
        self.arm()

    def arm(self) -> None:
        """Clear a trip and observe afresh (a new demand stream)."""
        self.tripped = False
        self.peak_generated_j = 0.0
        self._work = 0.0                     # W(0, t) [J]
        self._best = -math.inf               # max over t1 of -(W(0, t1) + T_max |d(t1)|)
        self._angle: float | None = None
        self.generated_j = 0.0

    def on_wheel(self, angle_rad: float, motor_torque_nm: float) -> bool:
        """A wheel frame: the angle now and the torque applied since the previous frame.

        Parameters
        ----------
        angle_rad : float
            delta at this frame [rad].
        motor_torque_nm : float
            Torque the motor applied over the interval that ended with this frame [N m].

        Returns
        -------
        bool
            True if this frame tripped the guard (once per trip).
        """
        if not (math.isfinite(angle_rad) and math.isfinite(motor_torque_nm)):
            return False
        if self._angle is not None:
            self._work += motor_torque_nm * (angle_rad - self._angle)
        self._angle = angle_rad
        self._best = max(self._best, -(self._work + self.max_torque_nm * abs(angle_rad)))
        self.generated_j = max(self._work + self._best, 0.0)
        self.peak_generated_j = max(self.peak_generated_j, self.generated_j)
        if self.tripped or self.generated_j <= self.energy_j:
            return False
        self.tripped = True
        self.trips += 1
        return True
