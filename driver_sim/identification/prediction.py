# SPDX-License-Identifier: Apache-2.0
"""Model prediction delta' of the direct method, Odhams (2006) eqs. 4.10, 4.16 and 5.1.3.

For a candidate driver ``G'(q_y, q_theta, ...)`` with gains ``K`` from the preview LQR, the
measured inputs give, sample by sample (``docs/design.md``, "Timing semantics")::

    u'(k)      = -(k_fb . x_fb(k) + k_p . y_p(k))          eq. 3.16, x_fb from the data
    G_I-G_III  delta'(t) = u'(t - N_tau)
    G_IV       delta'(t) = u'(t - N_d - N_tau),  register(k) = [delta(k) .. delta(k+N_d-1)]
    G_V-VIII   delta'(t) = N(q) u'(t - N_tau)            N(s) eq. 3.24 discretised by ZOH

The G_IV register holds the *measured* steer, so only steer strictly before t enters
delta'(t). The NMS states ``delta, delta_dot`` fed back by G_VI-G_VIII come from the data:
``nms_states='measured'`` uses the measured wheel angle and its rate (section 5.1.3,
what the thesis did with real drivers), ``'true'`` the driver's internal NMS states that
only a simulation knows (``IdentificationData.nms_states``; the chapter-4 validation).
With ``'measured'`` the rate is the data's ``steer_wheel_rate_radps``, the backward
difference ``(delta(k) - delta(k-1)) / T`` of ``core.driver_step.steer_rate_radps``: only
steer up to k enters it, as it would for an online driver.

``N(q)`` is run over the prediction window from the NMS state at its first sample (the
``'true'`` states, or ``[delta, d delta/dt]`` measured), so the noise-free prediction with
the true parameters and ``'true'`` states reproduces a simulation exactly.

`Predictor` precomputes, once per data set and model, the regressor ``Z = [x_fb, y_p]``
(so ``u' = -Z k`` is one matrix-vector product), the index arrays of the delay shifts and,
for G_I-G_V, the internal model; it caches nothing that depends on the parameters.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import signal

from driver_sim.core.driver_model import DriverParams, get_driver_model
from driver_sim.core.lqr_driver import whole_steps
from driver_sim.core.lqr_preview import driver_gains, preview_lqr
from driver_sim.core.nms import NmsParams, nms_lead_state_space
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams, discretize_zoh
from driver_sim.errors import ConfigError
from driver_sim.identification.data import IdentificationData

__all__ = [
    'LQR_SOLVERS',
    'NMS_STATE_SOURCES',
    'NmsFilter',
    'Predictor',
    'SteerPrediction',
    'nms_filter',
    'predict_steer',
]

FloatArray = npt.NDArray[np.float64]

NMS_STATE_SOURCES = ('measured', 'true')
#: The core's preview-LQR solvers (``core.lqr_preview``).
LQR_SOLVERS = ('structured', 'dense')


@dataclass(frozen=True, slots=True)
class NmsFilter:
    """N(q), eq. 3.24 discretised by ZOH: transfer function and state space.

    Attributes
    ----------
    b, a : (3,) ndarray
        ``lfilter`` numerator and denominator (``a[0] = 1``).
    Ad : (2, 2) ndarray
        Discrete state matrix of ``[delta, delta_dot]``.
    C : (2,) ndarray
        Output row of the lead, ``delta_out = C x + b[0] u``.
    """

    b: FloatArray
    a: FloatArray
    Ad: FloatArray
    C: FloatArray

    def initial_conditions(self, x0: FloatArray) -> FloatArray:
        """``lfilter`` state that continues the state-space state `x0`.

        Parameters
        ----------
        x0 : (2,) ndarray
            ``[delta, delta_dot]`` at the first filtered sample.

        Returns
        -------
        (2,) ndarray
            ``zi`` for ``scipy.signal.lfilter(b, a, u, zi=zi)``.
        """
        y0 = float(self.C @ x0)
        y1 = float(self.C @ (self.Ad @ x0))
        return np.array([y0, y1 + self.a[1] * y0])


def nms_filter(nms: NmsParams, sample_period_s: float) -> NmsFilter:
    """N(q) of eq. 3.24 (``core.nms.nms_lead_state_space`` + ZOH at T).

    Parameters
    ----------
    nms : NmsParams
        NMS parameters.
    sample_period_s : float
        T [s].

    Returns
    -------
    NmsFilter
        ``b, a`` (``lfilter`` form, ``a[0] = 1``), ``Ad`` and ``C`` of the states
        ``[delta, delta_dot]``.
    """
    A, B, C, D = nms_lead_state_space(nms)
    Ad, Bd = discretize_zoh(A, B, sample_period_s)
    c, bd, d = C[0], Bd[:, 0], float(D[0, 0])
    tr, det = Ad[0, 0] + Ad[1, 1], Ad[0, 0] * Ad[1, 1] - Ad[0, 1] * Ad[1, 0]
    adj0 = np.array([[-Ad[1, 1], Ad[0, 1]], [Ad[1, 0], -Ad[0, 0]]])
    # C adj(zI - Ad) Bd + D det(zI - Ad), in powers of 1/z
    b = np.array([d, float(c @ bd) - d * tr, float(c @ adj0 @ bd) + d * det])
    return NmsFilter(b, np.array([1.0, -tr, det]), Ad, c)


@dataclass(frozen=True, slots=True)
class SteerPrediction:
    """A model's prediction of one trial.

    Attributes
    ----------
    steer_wheel_angle_rad : (n,) ndarray
        delta' [rad]; NaN before `start_index`, where the delay has no input yet.
    lqr_output_rad : (n,) ndarray
        u'(k) [rad]; NaN where the G_IV register would need steer beyond the data.
    start_index : int
        First sample with a prediction.
    """

    steer_wheel_angle_rad: FloatArray
    lqr_output_rad: FloatArray
    start_index: int


def _check_compatible(data: IdentificationData, base: DriverParams) -> None:
    if abs(data.sample_period_s - base.sample_period_s) > 1e-9:
        raise ConfigError(f'the data are sampled at {data.sample_period_s} s but the driver '
                          f'model runs at {base.sample_period_s} s; resample the trial')
    if data.preview_points != base.preview_points:
        raise ConfigError(
            f'the data hold a preview of {data.preview_points} intervals '
            f'({data.preview_points * data.sample_period_s:g} s) but the model needs '
            f'{base.preview_points} ({base.preview_time_s:g} s at T={base.sample_period_s}); '
            'rebuild the preview offsets with preview_points=' f'{base.preview_points}')


class Predictor:
    """Fast delta' for one data set, one model and a set of delay shifts.

    Parameters
    ----------
    data : IdentificationData
        The trial.
    base : DriverParams
        Model, T, preview, N_d and the fixed NMS values; identified values are replaced
        per evaluation.
    delay_steps : sequence of int
        Candidate N_tau (whole steps of T).
    start_index : int
        First predicted sample t_start, common to all delays (>= the largest shift).
    nms_states : {'measured', 'true'}
        Source of the NMS states (module docstring).
    vehicle : VehicleParams
        The vehicle the driver model has learnt.
    solver : {'structured', 'dense'}
        LQR solver.
    reuse : bool
        False rebuilds every product at each evaluation (the naive reference path of
        ``bench/identify.py``); the numbers are the same.
    """

    def __init__(self, data: IdentificationData, base: DriverParams, *,
                 delay_steps: Sequence[int], start_index: int, nms_states: str = 'measured',
                 vehicle: VehicleParams = DEFAULT_VEHICLE, solver: str = 'structured',
                 reuse: bool = True) -> None:
        _check_compatible(data, base)
        if nms_states not in NMS_STATE_SOURCES:
            raise ConfigError(f'unknown nms_states {nms_states!r}; valid: '
                              f'{", ".join(NMS_STATE_SOURCES)}')
        if solver not in LQR_SOLVERS:
            raise ConfigError(f'unknown LQR solver {solver!r}; valid: {", ".join(LQR_SOLVERS)}')
        self.model = get_driver_model(base.model)
        if nms_states == 'true' and self.model.has_nms and data.nms_states is None:
            raise ConfigError(
                "nms_states='true' needs IdentificationData.nms_states (the driver's "
                'internal NMS states), which only a simulation provides; build the data '
                "with from_simulation(result, nms=...) or use nms_states='measured'")
        self.data, self.base, self.vehicle = data, base, vehicle
        self.solver, self.reuse, self.nms_states = solver, reuse, nms_states
        self.nd = int(base.delay_states) if self.model.name == 'G_IV' else 0
        self.delay_steps = tuple(int(s) for s in delay_steps)
        self.shifts = np.array([s + self.nd for s in self.delay_steps], dtype=int)
        self.start_index = int(start_index)
        n = data.n_samples
        self.n_window = n - self.start_index
        s_max, s_min = int(self.shifts.max()), int(self.shifts.min())
        if self.start_index < s_max or self.n_window < 1:
            raise ConfigError(f'start_index {start_index} must be in [{s_max}, {n})')
        self.k_lo, self.k_hi = self.start_index - s_max, n - s_min
        self.index = (s_max - self.shifts)[:, None] + np.arange(self.n_window)[None, :]
        self.target = np.asarray(data.steer_wheel_angle_rad[self.start_index:])
        self._internal = None
        if not self.model.has_nms or self.model.name == 'G_V':
            self._internal = self.model.internal_model(data.speed_mps, base, vehicle)
        self.feedback_names = (self._internal.feedback_names if self._internal is not None
                               else self.model.internal_model(data.speed_mps, base,
                                                              vehicle).feedback_names)
        self._Z = self._regressor() if reuse else None
        if self.model.has_nms:
            k0 = self.start_index
            if nms_states == 'true':
                assert data.nms_states is not None
                self._x0 = np.array(data.nms_states[k0])
            else:
                self._x0 = np.array([data.steer_wheel_angle_rad[k0],
                                     data.steer_wheel_rate_radps[k0]])

    def _column(self, name: str) -> FloatArray:
        d, lo, hi = self.data, self.k_lo, self.k_hi
        if name == 'v':
            return np.asarray(d.lateral_velocity_mps[lo:hi])
        if name == 'omega':
            return np.asarray(d.yaw_rate_radps[lo:hi])
        if name.startswith('delta_') and name[6:].isdigit():
            i = int(name[6:]) - 1            # delta_1 is delta(k), applied next
            return np.asarray(d.steer_wheel_angle_rad[lo + i:hi + i])
        if name in ('delta', 'delta_dot'):
            j = 0 if name == 'delta' else 1
            if self.nms_states == 'true':
                assert d.nms_states is not None
                return np.asarray(d.nms_states[lo:hi, j])
            src = d.steer_wheel_angle_rad if j == 0 else d.steer_wheel_rate_radps
            return np.asarray(src[lo:hi])
        raise ConfigError(f'{self.model.name} feeds back {name!r}, which the data lack')

    def _regressor(self) -> FloatArray:
        cols = [self._column(name) for name in self.feedback_names]
        yp = self.data.preview_offsets_m[self.k_lo:self.k_hi]
        return np.ascontiguousarray(np.column_stack([*cols, yp]) if cols else yp)

    def driver_params(self, values: Mapping[str, float]) -> DriverParams:
        """`base` with the identified `values` substituted."""
        return self.base.replace(**dict(values)) if values else self.base

    def gain_vector(self, params: DriverParams) -> FloatArray:
        """``[k_fb, k_p]`` of `params` at the data's speed.

        Raises
        ------
        ModelError
            If the LQR has no solution.
        """
        U = self.data.speed_mps
        if self.solver == 'dense' or not self.reuse:
            g = driver_gains(params, U, self.vehicle,
                             solver='dense' if self.solver == 'dense' else 'structured',
                             warn=False)
            return np.concatenate((g.feedback_gains, g.preview_gains))
        internal = (self._internal if self._internal is not None
                    else self.model.internal_model(U, params, self.vehicle))
        T, n_p, R = params.sample_period_s, params.preview_points, params.steer_weight
        sol = preview_lqr(internal, q_y=params.q_y, q_theta=params.q_theta, speed_mps=U,
                          sample_period_s=T, preview_points=n_p, steer_weight=R)
        k_fb = sol.state_gains[list(internal.feedback_indices)]
        return np.concatenate((k_fb, sol.preview_gains))

    def lqr_output(self, params: DriverParams) -> FloatArray:
        """u'(k) for k in [k_lo, k_hi)."""
        Z = self._Z if self._Z is not None else self._regressor()
        return -(Z @ self.gain_vector(params))

    def predictions(self, params: DriverParams) -> FloatArray:
        """delta' over the window, one row per delay candidate: (n_delays, n_window)."""
        u = self.lqr_output(params)
        shifted = u[self.index]
        if not self.model.has_nms:
            return shifted
        f = nms_filter(params.nms, params.sample_period_s)
        zi = np.broadcast_to(f.initial_conditions(self._x0), (shifted.shape[0], 2))
        out, _ = signal.lfilter(f.b, f.a, shifted, axis=1, zi=zi)
        return np.asarray(out)


def predict_steer(data: IdentificationData, params: DriverParams, *, delay_s: float,
                  nms_states: str = 'measured',
                  vehicle: VehicleParams = DEFAULT_VEHICLE) -> SteerPrediction:
    """Predict the steer of one trial with a fully specified driver model.

    Parameters
    ----------
    data : IdentificationData
        The trial.
    params : DriverParams
        Model and every parameter (q_y, q_theta, NMS, N_d).
    delay_s : float
        tau', a whole number of T [s].
    nms_states : {'measured', 'true'}, optional
        Source of the NMS states (module docstring).
    vehicle : VehicleParams, optional
        The vehicle the driver has learnt.

    Returns
    -------
    SteerPrediction
        delta' from the first sample the delay allows.

    Raises
    ------
    ConfigError
        If the delay is not whole steps or the trial is shorter than the delay.
    ModelError
        If the LQR has no solution.
    """
    steps = whole_steps(delay_s, data.sample_period_s, 'delay_s')
    nd = int(params.delay_states) if get_driver_model(params.model).name == 'G_IV' else 0
    n = data.n_samples
    if steps + nd >= n:
        raise ConfigError(f'the trial has {n} samples but the delay ({steps} steps) plus '
                          f'the G_IV register ({nd}) needs more; use a longer trial')
    pred = Predictor(data, params, delay_steps=(steps,), start_index=steps + nd,
                     nms_states=nms_states, vehicle=vehicle)
    steer = np.full(n, np.nan)
    steer[pred.start_index:] = pred.predictions(params)[0]
    u = np.full(n, np.nan)
    u[pred.k_lo:pred.k_hi] = pred.lqr_output(params)
    return SteerPrediction(steer, u, pred.start_index)
