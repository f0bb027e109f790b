# SPDX-License-Identifier: Apache-2.0
"""A recorded trial -> `IdentificationData` at the model period (Odhams 2006, 5.1.2-5.1.3).

1. The sample instants are ``t_k = t_0 + skip + k T``: the first `skip` seconds (the trial's
   warm-up, 10 s in section 5.1.2) are dropped.
2. Vehicle states (500 Hz in real time, ``state_rate_hz`` when accelerated) are resampled at
   ``t_k`` after a zero-phase 8th-order Butterworth low-pass at 0.4/T (8 Hz for T = 0.05 s),
   so nothing above the model's Nyquist frequency aliases. Where a recorded stream already
   has a sample at every ``t_k`` (a virtual driver's commands, the states at its instants)
   those samples are used as they are.
3. The steering-wheel angle is the accepted source's ``steer_cmd`` (the human wheel or the
   virtual driver): the driver's own command is what is identified. A bag without it is an
   error unless ``allow_applied_steer``, which takes the angle the vehicle applied instead
   and says so in the metadata (``steer_source: applied``; identify flags such fits
   ``applied_steer``). Its rate is the causal backward difference at T
   (``core.driver_step.steer_rate_radps``), as the virtual driver and the simulations give it.
4. The preview offsets a driver would have seen are computed from the recorded pose and the
   recorded road with the core's preview algorithm (section 3.4.2): a human publishes none.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import signal

from driver_sim.core.driver_step import steer_rate_radps
from driver_sim.core.preview import next_search_hint_m, preview_offsets
from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.identification.data import IdentificationData
from driver_sim.io.trial_data import TrialData

__all__ = ['identification_data_from_trial', 'resample_at']

FloatArray = npt.NDArray[np.float64]

_SOURCE = {'human': 0, 'virtual': 1}


def resample_at(t: FloatArray, x: FloatArray, t_new: FloatArray, *,
                sample_period_s: float) -> FloatArray:
    """Anti-aliased resampling of `x(t)` at `t_new` (exact samples when they exist).

    Parameters
    ----------
    t : (n,) ndarray
        Increasing sample times [s].
    x : (n,) ndarray
        Values.
    t_new : (m,) ndarray
        Times wanted [s], inside ``[t[0], t[-1]]``.
    sample_period_s : float
        The new period T; the low-pass corner is 0.4/T.

    Returns
    -------
    (m,) ndarray
        ``x`` at `t_new`.
    """
    idx = np.searchsorted(t, t_new)
    idx = np.clip(idx, 0, t.size - 1)
    near = np.minimum(np.abs(t[idx] - t_new),
                      np.abs(t[np.maximum(idx - 1, 0)] - t_new))
    if np.all(near < 1e-6):                     # every instant was recorded: take it
        pick = np.where(np.abs(t[idx] - t_new) < 1e-6, idx, np.maximum(idx - 1, 0))
        return np.asarray(x[pick], dtype=float)
    dt = float(np.median(np.diff(t)))
    nyq = 0.5 / dt
    corner = 0.4 / sample_period_s
    y = x
    if corner < 0.95 * nyq and x.size > 60:
        sos = signal.butter(8, corner / nyq, output='sos')
        y = signal.sosfiltfilt(sos, x)
    return np.asarray(np.interp(t_new, t, y), dtype=float)


def identification_data_from_trial(trial: TrialData, *, sample_period_s: float = 0.05,
                                   preview_time_s: float = 4.0,
                                   skip_s: float | None = None,
                                   allow_applied_steer: bool = False) -> IdentificationData:
    """The driver's inputs and output of a recorded trial, ready for identification.

    Parameters
    ----------
    trial : TrialData
        From ``io.trial_data.load_trial``.
    sample_period_s : float, optional
        Model period T [s] (0.05).
    preview_time_s : float, optional
        Preview computed for each sample [s] (4.0; the models use at most this).
    skip_s : float, optional
        Leading data to drop [s]; default the trial's ``warmup_s`` (10 s, section 5.1.2).
    allow_applied_steer : bool, optional
        Without a usable ``steer_cmd`` of the accepted source, fit the angle the vehicle
        applied (``metadata['steer_source'] = 'applied'``) instead of raising.

    Returns
    -------
    IdentificationData
        With the trial metadata (and the bag path) in ``metadata``.

    Raises
    ------
    BagFormatError
        If the bag lacks the vehicle states or the road (the message lists what it has), or
        the accepted source's ``steer_cmd`` (unless `allow_applied_steer`).
    ConfigError
        If the trial is not at a fixed speed, or too short for the preview and warm-up.
    """
    info = trial.metadata
    speed = info.speed_mps
    if speed <= 0.0:
        raise ConfigError(f'{trial.path}: identification needs a fixed-speed trial '
                          f'(speed_mps > 0), got {speed!r}; free-speed trials have no single U')
    if trial.road is None:
        raise BagFormatError(f'{trial.path} has no road message; it is needed for the '
                             'preview offsets')
    vs = trial.stream('vehicle_state')
    period = float(sample_period_s)
    skip = info.warmup_s if skip_s is None else float(skip_s)
    t = vs['time_s']
    t0, t_end = float(t[0]), float(t[-1])
    cmd = _accepted_steer(trial)
    if cmd is not None:        # the last state (trial done) has no command: stop before it
        t_end = min(t_end, float(cmd[0][-1]))
    n = int(np.floor((t_end - t0 - skip) / period + 1e-9)) + 1
    need_s = 2.0 * preview_time_s + 5.0
    if n * period < need_s:
        raise ConfigError(f'{trial.path}: only {max(n, 0) * period:.1f} s remain after the '
                          f'{skip:g} s warm-up, but at least {need_s:g} s are needed '
                          f'(twice the {preview_time_s:g} s preview plus 5 s)')
    tk = t0 + skip + period * np.arange(n)
    tk = tk[tk <= t_end + 1e-9]
    states = {k: resample_at(t, vs[k].astype(float), tk, sample_period_s=period)
              for k in ('lateral_velocity_mps', 'yaw_rate_radps')}
    # the pose is smooth: interpolate it (unwrapped yaw) without filtering
    x = np.interp(tk, t, vs['x_m'])
    y = np.interp(tk, t, vs['y_m'])
    yaw = np.interp(tk, t, np.unwrap(vs['yaw_rad']))
    if cmd is not None and cmd[0][0] <= tk[0] + 1e-6:
        src_t, src = cmd
        steer_source = 'steer_cmd'
    elif allow_applied_steer:   # no usable command stream: the angle the vehicle applied
        src_t, src = t, vs['steer_wheel_angle_rad'].astype(float)
        steer_source = 'applied'
    else:
        why = ('has no steer_cmd of the accepted source' if cmd is None else
               f'has steer_cmd only from t = {cmd[0][0] - t0:.2f} s, after the warm-up ends '
               f'at {skip:g} s')
        raise BagFormatError(
            f'{trial.path} {why} ({info.steering or "?"} steering); the driver\'s own '
            'command is what is identified. To fit the angle the vehicle applied instead '
            '(it differs when the vehicle held or refused commands), pass '
            '--allow-applied-steer; such fits are flagged applied_steer')
    # the rate is the driver's backward difference: it needs the instant before t_0 + skip
    # (none at the very start: the wheel is centred before the first instant)
    prev = tk[0] - period >= src_t[0] - 1e-6
    tq = np.concatenate(([tk[0] - period], tk)) if prev else tk
    steer_q = resample_at(src_t, src, tq, sample_period_s=period)
    steer = steer_q[1:] if prev else steer_q
    rate = steer_rate_radps(steer, period, initial_rad=float(steer_q[0]) if prev else 0.0)
    n_p = int(round(preview_time_s / period))
    offsets = np.empty((tk.size, n_p + 1))
    s_p0 = np.empty(tk.size)
    hint = None
    for k in range(tk.size):
        pv = preview_offsets(trial.road, float(x[k]), float(y[k]), float(yaw[k]),
                             speed_mps=speed, sample_period_s=period, preview_points=n_p,
                             s_hint_m=hint)
        offsets[k] = pv.offsets_m
        s_p0[k] = pv.s_p0_m
        hint = next_search_hint_m(pv.s_p0_m, speed, period)
    meta: dict[str, Any] = {**info.to_dict(), 'bag_path': str(trial.path), 'skip_s': skip,
                            't0_s': float(tk[0]), 'steer_source': steer_source}
    return IdentificationData(
        steer_wheel_angle_rad=steer, steer_wheel_rate_radps=rate,
        lateral_velocity_mps=states['lateral_velocity_mps'],
        yaw_rate_radps=states['yaw_rate_radps'], preview_offsets_m=offsets,
        speed_mps=speed, sample_period_s=period, metadata=meta, s_m=s_p0)


def _accepted_steer(trial: TrialData) -> tuple[FloatArray, FloatArray] | None:
    """(times, angles) of the steer_cmd source the vehicle accepted, if recorded."""
    cmd = trial.streams.get('steer_cmd')
    if cmd is None or cmd['time_s'].size < 10:
        return None
    source = _SOURCE.get(trial.metadata.steering)
    keep = (cmd['source'] == source) if source is not None else np.ones(cmd['time_s'].size,
                                                                        dtype=bool)
    if np.sum(keep) < 10:
        return None
    return (np.asarray(cmd['time_s'][keep], dtype=float),
            np.asarray(cmd['steer_wheel_angle_rad'][keep], dtype=float))
