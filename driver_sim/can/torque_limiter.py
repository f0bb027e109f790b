# SPDX-License-Identifier: Apache-2.0
"""Limits on the torque sent to the wheel motor: magnitude, then slew rate.

``out_k = clip(out_{k-1} + clip(clip(demand, -T_max, T_max) - out_{k-1}, -S h, S h))``
with ``h`` the time since the previous output. A release (watchdog: no demand) drops the
output to zero at once, the motor's safe state, and the next demand ramps up from zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = ['TorqueLimiter', 'TorqueLimits']


@dataclass(frozen=True, slots=True)
class TorqueLimits:
    """Torque limits of the wheel motor.

    Attributes
    ----------
    max_torque_nm : float
        |T| limit [N m], > 0.
    max_slew_nmps : float
        |dT/dt| limit [N m/s], > 0 (inf: no slew limit).
    """

    max_torque_nm: float = param(15.0, unit='N m', doc='|torque| sent', range=(0.01, 1000.0))
    max_slew_nmps: float = param(300.0, unit='N m/s', doc='|dT/dt| sent', range=(0.01, 1e6))

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_torque_nm) and self.max_torque_nm > 0.0):
            raise ConfigError(f'max_torque_nm must be finite and > 0, got '
                              f'{self.max_torque_nm!r}; set it in the can_bridge parameters')
        if not self.max_slew_nmps > 0.0:
            raise ConfigError(f'max_slew_nmps must be > 0, got {self.max_slew_nmps!r}')


class TorqueLimiter:
    """Apply TorqueLimits to a stream of demands.

    Parameters
    ----------
    limits : TorqueLimits
        The limits.

    Attributes
    ----------
    saturated, slewed : int
        Outputs limited by magnitude / by slew rate so far.
    """

    def __init__(self, limits: TorqueLimits) -> None:
        self.limits = limits
        self.output_nm = 0.0
        self.saturated = self.slewed = 0

    def step(self, demand_nm: float, dt_s: float) -> float:
        """Next output for `demand_nm` after `dt_s` seconds [N m].

        Parameters
        ----------
        demand_nm : float
            Wanted torque; NaN counts as 0.
        dt_s : float
            Time since the previous output [s], >= 0.

        Returns
        -------
        float
            The torque to send.
        """
        lim = self.limits
        target = float(demand_nm) if math.isfinite(demand_nm) else 0.0
        if abs(target) > lim.max_torque_nm:
            target = math.copysign(lim.max_torque_nm, target)
            self.saturated += 1
        max_step = lim.max_slew_nmps * max(float(dt_s), 0.0)
        delta = target - self.output_nm
        if abs(delta) > max_step:
            delta = math.copysign(max_step, delta)
            self.slewed += 1
        self.output_nm += delta
        return self.output_nm

    def release(self) -> float:
        """Zero torque now (the safe state); returns 0.0."""
        self.output_nm = 0.0
        return 0.0
