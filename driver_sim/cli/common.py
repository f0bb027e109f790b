# SPDX-License-Identifier: Apache-2.0
"""Options and output shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from typing import IO, Any, TypeVar

import numpy as np

from driver_sim.core.driver_model import DRIVER_MODELS, DriverParams
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError
from driver_sim.io.params_file import params_for, vehicle_from_mapping

_T = TypeVar('_T')


def arg_type(parse: Callable[[str], _T]) -> Callable[[str], _T]:
    """An argparse ``type=`` from a library parser: its ConfigError becomes argparse's
    error (usage, the message, exit 2) before anything runs."""
    def convert(text: str) -> _T:
        try:
            return parse(text)
        except ConfigError as err:
            raise argparse.ArgumentTypeError(str(err)) from None

    convert.__name__ = parse.__name__        # argparse names the type in some messages
    return convert

__all__ = ['Progress', 'add_driver_arguments', 'arg_type', 'driver_params_from', 'emit',
           'load_vehicle', 'to_jsonable']


def add_driver_arguments(p: argparse.ArgumentParser, *, model_default: str = 'G_I') -> None:
    """--model, --q-y, --q-theta and the model options (same names as the YAML keys)."""
    p.add_argument('--model', default=model_default, choices=list(DRIVER_MODELS),
                   help='driver model (default %(default)s)')
    p.add_argument('--q-y', type=float, default=0.05, help='cost on lateral error [1/m^2]')
    p.add_argument('--q-theta', type=float, default=5.0,
                   help='cost on heading error [1/rad^2]')
    p.add_argument('--preview-time-s', type=float, default=4.0, help='preview T_p [s]')
    p.add_argument('--sample-period-s', type=float, default=0.05, help='driver period T [s]')
    p.add_argument('--delay-steps', type=int, default=4,
                   help='G_IV delay states N_d (default %(default)s)')
    p.add_argument('--nms-freq-hz', type=float, default=1.0, help='NMS natural frequency [Hz]')
    p.add_argument('--nms-damping', type=float, default=None,
                   help='NMS damping (default: 0.707 for G_V, 0.45 for G_VI-G_VIII)')
    p.add_argument('--vehicle', metavar='YAML', default=None,
                   help='vehicle parameter file (default: Table A.6.2, params/vehicle.yaml)')


def driver_params_from(args: argparse.Namespace) -> DriverParams:
    """DriverParams from the options of `add_driver_arguments`."""
    return DriverParams(model=args.model, q_y=args.q_y, q_theta=args.q_theta,
                        preview_time_s=args.preview_time_s,
                        sample_period_s=args.sample_period_s, delay_states=args.delay_steps,
                        nms_freq_hz=args.nms_freq_hz, nms_damping=args.nms_damping)


def load_vehicle(path: str | None) -> VehicleParams:
    """The vehicle of --vehicle, or Table A.6.2."""
    if path is None:
        return DEFAULT_VEHICLE
    return vehicle_from_mapping(params_for(path), source=str(path))


def to_jsonable(value: Any) -> Any:
    """numpy -> plain Python, recursively."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value


def emit(data: dict[str, Any], *, as_json: bool, text: str) -> None:
    """Print `data` as one JSON line, or `text` for people."""
    if as_json:
        print(json.dumps(to_jsonable(data)))
    else:
        sys.stdout.write(text if text.endswith('\n') else text + '\n')


class Progress:
    """Progress of a long command: one redrawn bar on a terminal, a plain line every 10 %
    elsewhere (logs, pipes). The one implementation every command uses.

    Parameters
    ----------
    total : int
        Units of work.
    unit : str, optional
        What they are (``frames``, ``jobs``, ``trials``, ``figures``).
    label : str, optional
        The command, at the start of each plain line.
    stream : file, optional
        Where it goes (default stderr).
    """

    def __init__(self, total: int, *, unit: str = 'steps', label: str = 'driver-sim',
                 stream: IO[str] | None = None) -> None:
        self.total, self.unit, self.label = total, unit, label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())
        self.start = time.monotonic()
        self._next_tenth = 1

    def rate(self, done: int) -> float:
        """Units per second so far."""
        elapsed = time.monotonic() - self.start
        return done / elapsed if elapsed > 0.0 else 0.0

    def __call__(self, done: int) -> None:
        """Report that `done` of the units are done."""
        rate = self.rate(done)
        eta = (self.total - done) / rate if rate > 0.0 else 0.0
        if self.tty:
            bar = '#' * int(30 * done / max(self.total, 1))
            self.stream.write(f'\r[{bar:<30}] {done}/{self.total} {self.unit}  {rate:5.2f} '
                              f'{self.unit}/s  ETA {eta:4.0f} s')
            if done == self.total:
                self.stream.write('\n')
        elif done == self.total or done * 10 >= self._next_tenth * self.total:
            self._next_tenth = done * 10 // max(self.total, 1) + 1
            self.stream.write(f'{self.label}: {done}/{self.total} {self.unit} '
                              f'({100 * done // max(self.total, 1)} %), {rate:.2f} '
                              f'{self.unit}/s, ETA {eta:.0f} s\n')
        self.stream.flush()
