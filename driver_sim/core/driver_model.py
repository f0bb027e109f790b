# SPDX-License-Identifier: Apache-2.0
"""The eight internal models G_I...G_VIII of Sharp's LQR preview driver, Odhams (2006) ch. 3.

Each model is the plant the driver *believes* it controls, discretised at T (section 3.1.1)
and coupled to the road shift register by ``lqr_preview``:

=======  ==========================================  ===================================
model    internal model (state order)                 equation
=======  ==========================================  ===================================
G_I      [v, omega, y, theta], 2DOF bicycle           3.4, 3.5 (Sharp)
G_II     [y, theta], point mass, omega = k1 delta     3.18-3.20 (Prokop), k1 = -B2/A22
G_III    [omega, y, theta], 1DOF yaw (no sideslip)    3.21
G_IV     [delta_1..delta_Nd, v, omega, y, theta]      3.22 (Pick), delta_1 applied next
G_V      as G_I; NMS N(s) on the output, unmodelled  3.24, 3.34-3.37
G_VI     [delta, delta_dot, v, omega, y, theta]       3.25, 3.26; omega_n and xi free
G_VII    as G_VI                                      xi fixed at 0.45
G_VIII   as G_VI                                      omega_n fixed at 1 Hz
=======  ==========================================  ===================================

``y`` and ``theta`` are the lateral position and yaw of the vehicle in the ground frame;
the driver-frame controller (eq. 3.16) feeds back the remaining states ("feedback states").
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from driver_sim.core.nms import NmsParams, nms_simple_state_space
from driver_sim.core.param_meta import param, param_meta
from driver_sim.core.vehicle_model import (
    DEFAULT_VEHICLE,
    VehicleParams,
    bicycle_matrices,
    discretize_zoh,
)
from driver_sim.errors import ConfigError

__all__ = [
    'DRIVER_MODELS',
    'DriverModel',
    'DriverParams',
    'InternalModel',
    'get_driver_model',
    'parameter_unit',
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DriverParams:
    """Parameters of an LQR preview driver.

    Attributes
    ----------
    model : str
        One of ``DRIVER_MODELS`` (``'G_I'`` ... ``'G_VIII'``).
    q_y : float
        Cost on lateral error [1/m^2] (eq. 3.14). Section 3.3 uses 0.05.
    q_theta : float
        Cost on heading error [1/rad^2] (eq. 3.14). Section 3.3 uses 5.
    preview_time_s : float
        T_p [s]; the shift register holds ``n_p = T_p / T`` intervals, ``n_p + 1`` points
        (section 3.3: 4 s, 80 intervals).
    sample_period_s : float
        T [s] of the discrete LQR (section 3.4.1: 0.05 s).
    delay_states : int
        N_d, delay states of G_IV (section 3.3: 4, i.e. 0.2 s). Ignored by other models.
    nms_freq_hz : float
        NMS natural frequency omega_n [Hz] (section 3.3: 1 Hz).
    nms_damping : float or None
        NMS damping xi; None takes the model's default (0.707 for G_V, 0.45 for
        G_VI-G_VIII, section 3.3).
    lead_freq_hz, lead_damping : float
        Lead compensator of N(s), fixed at 9 Hz and 0.707 (section 3.2.5).
    steer_weight : float
        R2, cost on steering-wheel angle [1/rad^2]; Sharp keeps it at 1 (eq. 3.11).
    """

    model: str = param('G_I', unit='', doc='internal model, G_I ... G_VIII (chapter 3)')
    q_y: float = param(0.05, unit='1/m^2', doc='q_y, cost on lateral error (eq. 3.14)',
                       range=(0.0, 1e6))
    q_theta: float = param(5.0, unit='1/rad^2', doc='q_theta, cost on heading error '
                           '(eq. 3.14)', range=(0.0, 1e6))
    preview_time_s: float = param(4.0, unit='s', doc='T_p, preview; a whole number (>= 2) of '
                                  'sample periods (section 3.3)', range=(0.001, 60.0))
    sample_period_s: float = param(0.05, unit='s', doc='T of the discrete LQR '
                                   '(section 3.4.1)', range=(0.001, 0.5))
    delay_states: int = param(4, unit='-', doc='N_d, delay states of G_IV (section 3.3)',
                              range=(0, 1000))
    nms_freq_hz: float = param(1.0, unit='Hz', doc='NMS natural frequency omega_n '
                               '(section 3.3)', range=(0.001, 100.0))
    nms_damping: float | None = param(None, unit='-', doc='NMS damping xi; unset: the '
                                      "model's (0.707 G_V, 0.45 G_VI-G_VIII)",
                                      range=(0.001, 10.0))
    lead_freq_hz: float = param(9.0, unit='Hz', doc='lead compensator of N(s) '
                                '(section 3.2.5)', range=(0.001, 1000.0))
    lead_damping: float = param(0.707, unit='-', doc='lead compensator damping '
                                '(section 3.2.5)', range=(0.001, 10.0))
    steer_weight: float = param(1.0, unit='1/rad^2', doc='R2, cost on steering-wheel angle '
                                '(eq. 3.11)', range=(1e-9, 1e9))

    def __post_init__(self) -> None:
        object.__setattr__(self, 'model', get_driver_model(self.model).name)
        for name in ('q_y', 'q_theta'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ConfigError(f'{name} must be finite and >= 0, got {v!r}; set it in '
                                  'the driver parameter file (params/drivers/*.yaml)')
        if not (np.isfinite(self.sample_period_s) and 0.0 < self.sample_period_s <= 0.5):
            raise ConfigError(f'sample_period_s must be in (0, 0.5], got '
                              f'{self.sample_period_s!r}; the thesis uses 0.05')
        if not (np.isfinite(self.preview_time_s) and self.preview_time_s > 0.0):
            raise ConfigError(f'preview_time_s must be > 0, got {self.preview_time_s!r}')
        ratio = self.preview_time_s / self.sample_period_s
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 2:
            raise ConfigError(
                f'preview_time_s ({self.preview_time_s!r}) must be a whole number (>= 2) of '
                f'sample periods ({self.sample_period_s!r}); e.g. 4.0 s at 0.05 s')
        if not (isinstance(self.delay_states, (int, np.integer)) and self.delay_states >= 0):
            raise ConfigError(f'delay_states must be an integer >= 0, got '
                              f'{self.delay_states!r}')
        if self.model == 'G_IV' and self.delay_states >= self.preview_points:
            raise ConfigError(
                f'the preview ({self.preview_time_s} s, {self.preview_points} steps) must '
                f'be longer than the G_IV delay ({self.delay_states} steps); lengthen '
                'preview_time_s or reduce delay_states')
        if not np.isfinite(self.steer_weight) or self.steer_weight <= 0.0:
            raise ConfigError(f'steer_weight must be > 0, got {self.steer_weight!r}')
        if self.has_nms:
            self.nms  # noqa: B018  (validates the NMS values)

    @property
    def preview_points(self) -> int:
        """n_p, the number of preview intervals; the register has n_p + 1 points."""
        return int(round(self.preview_time_s / self.sample_period_s))

    @property
    def has_nms(self) -> bool:
        """True for G_V...G_VIII."""
        return get_driver_model(self.model).has_nms

    @property
    def nms(self) -> NmsParams:
        """The NMS of this driver (model default damping when `nms_damping` is None)."""
        model = get_driver_model(self.model)
        damping = model.default_nms_damping if self.nms_damping is None else self.nms_damping
        return NmsParams(freq_hz=self.nms_freq_hz, damping=damping,
                         lead_freq_hz=self.lead_freq_hz, lead_damping=self.lead_damping)

    def replace(self, **changes: object) -> DriverParams:
        """Return a copy with `changes` applied (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True)
class InternalModel:
    """A driver's discrete internal model, ready for the preview LQR.

    Attributes
    ----------
    Ad : (n, n) ndarray
        Discrete state matrix at T.
    Bd : (n, 1) ndarray
        Discrete input matrix for the LQR output (delta, delta_Nd or delta_nms).
    state_names : tuple of str
        Names of the n states, e.g. ``('v', 'omega', 'y', 'theta')``.
    y_index, theta_index : int
        Positions of y and theta, the states the cost (eq. 3.13) couples to the road.
    """

    Ad: FloatArray
    Bd: FloatArray
    state_names: tuple[str, ...]
    y_index: int
    theta_index: int

    @property
    def feedback_indices(self) -> tuple[int, ...]:
        """Indices of the states fed back in the driver frame (all but y and theta)."""
        return tuple(i for i in range(len(self.state_names))
                     if i not in (self.y_index, self.theta_index))

    @property
    def feedback_names(self) -> tuple[str, ...]:
        """Names of the driver-frame feedback states."""
        return tuple(self.state_names[i] for i in self.feedback_indices)


class DriverModel(ABC):
    """One of G_I...G_VIII: its internal model and what it feeds back.

    Subclasses set the class attributes and implement `internal_model`; register a new
    model by adding it to ``DRIVER_MODELS`` (see README, "Adding a driver model").
    """

    name: ClassVar[str]
    #: NMS filter N(s) between the LQR output and the steering wheel.
    has_nms: ClassVar[bool] = False
    #: NMS damping used when DriverParams.nms_damping is None.
    default_nms_damping: ClassVar[float] = 0.45
    #: Parameters an identification adjusts (section 4.2.6).
    identified: ClassVar[tuple[str, ...]] = ('q_y', 'q_theta')
    #: Where driver noise enters by default: 'steer' (added to the wheel angle) or
    #: 'nms_input' (added to delta_nms); see README, "Where driver noise enters".
    default_noise_entry: ClassVar[str] = 'steer'

    @abstractmethod
    def internal_model(self, speed_mps: float, params: DriverParams,
                       vehicle: VehicleParams = DEFAULT_VEHICLE) -> InternalModel:
        """Return the discrete internal model at `speed_mps`.

        Parameters
        ----------
        speed_mps : float
            Forward speed U [m/s].
        params : DriverParams
            Driver parameters (T, N_d, NMS).
        vehicle : VehicleParams, optional
            The vehicle the driver has learnt.

        Returns
        -------
        InternalModel
            Discrete (Ad, Bd) and state bookkeeping.
        """


class ModelI(DriverModel):
    """G_I, Sharp's driver with the full 2DOF bicycle model (eqs. 3.4, 3.5)."""

    name = 'G_I'

    def internal_model(self, speed_mps: float, params: DriverParams,
                       vehicle: VehicleParams = DEFAULT_VEHICLE) -> InternalModel:
        A, B = bicycle_matrices(speed_mps, vehicle)
        Ad, Bd = discretize_zoh(A, B, params.sample_period_s)
        return InternalModel(Ad, Bd, ('v', 'omega', 'y', 'theta'), 2, 3)


class ModelII(DriverModel):
    """G_II, Prokop's point mass: ``y' = U theta``, ``theta' = k1 delta`` (eq. 3.20).

    k1 is the steady yaw-rate gain of the 1DOF yaw model of G_III, ``-B2/A22`` of eq. 3.5
    (equal to the 2DOF steady gain only for a neutral-steer vehicle, as Table A.6.1's).
    """

    name = 'G_II'

    def internal_model(self, speed_mps: float, params: DriverParams,
                       vehicle: VehicleParams = DEFAULT_VEHICLE) -> InternalModel:
        A2, B2 = bicycle_matrices(speed_mps, vehicle)
        k1 = -B2[1, 0] / A2[1, 1]
        A = np.array([[0.0, speed_mps], [0.0, 0.0]])
        B = np.array([[0.0], [k1]])
        Ad, Bd = discretize_zoh(A, B, params.sample_period_s)
        return InternalModel(Ad, Bd, ('y', 'theta'), 0, 1)


class ModelIII(DriverModel):
    """G_III, 1DOF yaw model without sideslip (eq. 3.21)."""

    name = 'G_III'

    def internal_model(self, speed_mps: float, params: DriverParams,
                       vehicle: VehicleParams = DEFAULT_VEHICLE) -> InternalModel:
        A2, B2 = bicycle_matrices(speed_mps, vehicle)
        A = np.array([[A2[1, 1], 0.0, 0.0], [0.0, 0.0, speed_mps], [1.0, 0.0, 0.0]])
        B = np.array([[B2[1, 0]], [0.0], [0.0]])
        Ad, Bd = discretize_zoh(A, B, params.sample_period_s)
        return InternalModel(Ad, Bd, ('omega', 'y', 'theta'), 1, 2)


class ModelIV(DriverModel):
    """G_IV, Pick's delay-state model (eq. 3.22).

    States ``[delta_1, ..., delta_Nd, v, omega, y, theta]``: the LQR output enters
    ``delta_Nd`` and moves down the register; ``delta_1`` is applied to the vehicle at
    this step, so the LQR output reaches the vehicle N_d steps later.
    """

    name = 'G_IV'

    def internal_model(self, speed_mps: float, params: DriverParams,
                       vehicle: VehicleParams = DEFAULT_VEHICLE) -> InternalModel:
        A, B = bicycle_matrices(speed_mps, vehicle)
        Av, Bv = discretize_zoh(A, B, params.sample_period_s)
        nd = int(params.delay_states)
        if nd == 0:
            return InternalModel(Av, Bv, ('v', 'omega', 'y', 'theta'), 2, 3)
        n = nd + 4
        Ad = np.zeros((n, n))
        Ad[:nd - 1, 1:nd] = np.eye(nd - 1)     # delta_i(k+1) = delta_{i+1}(k)
        Ad[nd:, 0] = Bv[:, 0]                  # the vehicle is driven by delta_1
        Ad[nd:, nd:] = Av
        Bd = np.zeros((n, 1))
        Bd[nd - 1, 0] = 1.0                    # delta_Nd(k+1) = LQR output
        names = tuple(f'delta_{i + 1}' for i in range(nd)) + ('v', 'omega', 'y', 'theta')
        return InternalModel(Ad, Bd, names, nd + 2, nd + 3)


class ModelV(ModelI):
    """G_V: the G_I controller followed by an NMS it does not know about (section 3.2.5)."""

    name = 'G_V'
    has_nms = True
    default_nms_damping = 0.707
    identified = ('q_y', 'q_theta', 'nms_freq_hz')


class ModelVI(DriverModel):
    """G_VI: LQR on the vehicle coupled to the simple NMS N1 (eqs. 3.25, 3.26)."""

    name = 'G_VI'
    has_nms = True
    identified: ClassVar[tuple[str, ...]] = ('q_y', 'q_theta', 'nms_freq_hz', 'nms_damping')
    default_noise_entry = 'nms_input'

    def internal_model(self, speed_mps: float, params: DriverParams,
                       vehicle: VehicleParams = DEFAULT_VEHICLE) -> InternalModel:
        Av, Bv = bicycle_matrices(speed_mps, vehicle)
        An, Bn = nms_simple_state_space(params.nms)
        A = np.zeros((6, 6))
        A[:2, :2] = An
        A[2:, 2:] = Av
        A[2:, 0] = Bv[:, 0]                    # the vehicle is driven by the NMS output
        B = np.zeros((6, 1))
        B[:2] = Bn
        Ad, Bd = discretize_zoh(A, B, params.sample_period_s)
        return InternalModel(Ad, Bd, ('delta', 'delta_dot', 'v', 'omega',
                                      'y', 'theta'), 4, 5)


class ModelVII(ModelVI):
    """G_VII: as G_VI with xi fixed at 0.45 during identification (section 3.2.6)."""

    name = 'G_VII'
    identified = ('q_y', 'q_theta', 'nms_freq_hz')


class ModelVIII(ModelVI):
    """G_VIII: as G_VI with omega_n fixed at 1 Hz during identification (section 3.2.6)."""

    name = 'G_VIII'
    identified = ('q_y', 'q_theta', 'nms_damping')


#: Name -> model. The order is the thesis's.
DRIVER_MODELS: dict[str, DriverModel] = {
    m.name: m for m in (ModelI(), ModelII(), ModelIII(), ModelIV(), ModelV(), ModelVI(),
                        ModelVII(), ModelVIII())}


def get_driver_model(name: str) -> DriverModel:
    """Return the registered model called `name`.

    Parameters
    ----------
    name : str
        ``'G_I'`` ... ``'G_VIII'`` (``'g_i'`` and ``'GI'`` are accepted too).

    Returns
    -------
    DriverModel
        The model.

    Raises
    ------
    ConfigError
        If no model has that name; the message lists the valid names.
    """
    key = str(name).strip().upper().replace('-', '_')
    if key.startswith('G') and not key.startswith('G_'):
        key = 'G_' + key[1:]
    try:
        return DRIVER_MODELS[key]
    except KeyError:
        raise ConfigError(f'unknown driver model {name!r}; valid models: '
                          f'{", ".join(DRIVER_MODELS)}') from None


def parameter_unit(name: str) -> str:
    """The unit of a DriverParams field, from its own metadata (``q_y`` -> ``1/m^2``).

    Parameters
    ----------
    name : str
        A field of DriverParams (``q_y``, ``q_theta``, ``nms_freq_hz``, ...).

    Returns
    -------
    str
        Its unit; ``''`` for a name DriverParams does not have.
    """
    for f in dataclasses.fields(DriverParams):
        if f.name == name:
            meta = param_meta(f)
            return meta.unit if meta is not None else ''
    return ''
