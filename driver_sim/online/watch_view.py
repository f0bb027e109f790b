# SPDX-License-Identifier: Apache-2.0
"""What ``driver-sim watch`` shows of a running session (no ROS here; the CLI feeds it).

The experimenter's view: the trial, its time and speed, the p95 lateral error and the time
out of the lane so far (the lateral-error monitor's running figures, section 2.1.6), and the
latest online estimate of each model with its standard errors as they converge (issue 13).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from driver_sim.online.identifier import Estimate

__all__ = ['WatchState']


@dataclass
class WatchState:
    """The latest of everything watched; `lines` and `table` render it."""

    session: str = ''
    trial_index: int = -1
    trial_count: int = 0
    track: int | None = None
    trial_speed_mps: float = 0.0
    width_m: float | None = None
    t0_s: float | None = None
    time_s: float = 0.0
    speed_mps: float = float('nan')
    p95_lateral_error_m: float = float('nan')
    out_of_lane_s: float = float('nan')
    ended: bool = False
    estimates: dict[str, Estimate] = field(default_factory=dict)
    history: list[Estimate] = field(default_factory=list)

    def on_trial(self, info: Any) -> None:
        """A trial event (`TrialInfo`)."""
        if info.event == 'start' and info.trial_index != self.trial_index:
            self.trial_index, self.trial_count = info.trial_index, info.trial_count
            self.track, self.trial_speed_mps, self.width_m = info.track, info.speed_mps, \
                info.width_m
            self.session, self.t0_s, self.ended = info.session, None, False
            self.estimates = {}
            self.speed_mps = self.p95_lateral_error_m = self.out_of_lane_s = float('nan')
        elif info.event == 'end' and info.trial_index == self.trial_index:
            self.ended = True

    def on_state(self, trial_index: int, t_s: float, speed_mps: float) -> None:
        """A vehicle state of the trial."""
        if trial_index != self.trial_index:
            return
        if self.t0_s is None:
            self.t0_s = t_s
        self.time_s, self.speed_mps = t_s - self.t0_s, speed_mps

    def on_lateral(self, p95_m: float, out_of_lane_s: float) -> None:
        """The monitor's running p95 |e_y| and buzzer time (after the warm-up)."""
        self.p95_lateral_error_m, self.out_of_lane_s = p95_m, out_of_lane_s

    def on_estimate(self, est: Estimate) -> None:
        """An online estimate."""
        self.history.append(est)
        if est.trial_index == self.trial_index:
            self.estimates[est.model] = est

    # -- rendering ----------------------------------------------------------------------
    def header(self) -> str:
        """One line: trial, time, speed, p95 |e|, time out of lane."""
        if self.trial_index < 0:
            return 'waiting for a trial (is a session running on this ROS_DOMAIN_ID?)'
        speed = 'free speed' if self.trial_speed_mps <= 0 else f'{self.trial_speed_mps:g} m/s'
        return (f'{self.session} trial {self.trial_index + 1}/{self.trial_count or "?"} '
                f'(track {self.track}, {speed}, {self.width_m} m): t {self.time_s:6.1f} s, '
                f'U {_num(self.speed_mps, 1)} m/s, p95 |e| {_num(self.p95_lateral_error_m, 3)} '
                f'm, out of lane {_num(self.out_of_lane_s, 1)} s'
                + (' [ended]' if self.ended else ''))

    @staticmethod
    def estimate_line(est: Estimate) -> str:
        """One estimate: its values +- standard errors, Xi(upsilon), flags."""
        if est.ok:
            values = ', '.join(f'{n} {v:.4g} +- {_num(s, 2, g=True)}' for n, v, s in
                               zip(est.parameter_names, est.values, est.standard_errors,
                                   strict=True))
        else:
            values = est.message or 'no values'
        what = 'final' if est.final else f'update {est.update}'
        flags = f' [{", ".join(est.flags)}]' if est.flags else ''
        merged = f' (+{est.merged_updates} merged)' if est.merged_updates else ''
        xi = f', Xi(ups) {est.xi_upsilon_deg:.2f} deg' if est.ok else ''
        return (f'trial {est.trial_index} {est.model} {what}{merged} at t {est.stamp_s:.1f} s '
                f'({est.samples} samples): {values}{xi}{flags}')

    def lines(self) -> list[str]:
        """The view as plain text lines."""
        return [self.header(), *(self.estimate_line(e) for _, e in sorted(
            self.estimates.items()))]

    def table(self) -> Any:
        """The view as a rich renderable (rich is imported here only)."""
        from rich.console import Group
        from rich.table import Table
        from rich.text import Text

        tab = Table(title='online estimates', expand=False)
        for col in ('model', 'update', 'data to', 'parameters (+- s.e.)', "Xi(ups) deg",
                    'VAF %', 'flags'):
            tab.add_column(col)
        for model, e in sorted(self.estimates.items()):
            params = ('\n'.join(f'{n} {v:.4g} +- {_num(s, 2, g=True)}' for n, v, s in
                                zip(e.parameter_names, e.values, e.standard_errors,
                                    strict=True)) if e.ok else (e.message or '-'))
            tab.add_row(model, 'final' if e.final else str(e.update), f'{e.stamp_s:.1f} s',
                        params, _num(e.xi_upsilon_deg, 2), _num(e.vaf_percent, 1),
                        ', '.join(e.flags))
        return Group(Text(self.header(), style='bold'), tab)


def _num(v: float, digits: int, *, g: bool = False) -> str:
    if not math.isfinite(v):
        return '-'
    return f'{v:.{digits}g}' if g else f'{v:.{digits}f}'
