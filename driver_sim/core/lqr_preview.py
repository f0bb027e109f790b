# SPDX-License-Identifier: Apache-2.0
"""Sharp's preview LQR: road shift register, cost and gains, Odhams (2006) eqs. 3.6-3.16.

The augmented plant (eq. 3.8) is ``z(k+1) = blkdiag(Ad, D) z(k) + [Bd; 0] u(k)`` with the
road shift register ``y_r = [y_r0 .. y_rn]`` (eqs. 3.6, 3.7: ``y_ri(k+1) = y_r,i+1(k)``)
and the cost ``sum z' C' Q C z + R2 u^2`` (eqs. 3.9-3.14) where::

    C z = [ y - y_r0 ,  theta - (y_r1 - y_r0) / (U T) ]        Q = diag(q_y, q_theta)

Two solvers give ``u = -K z`` (the ``dlqr`` sign):

``'dense'``
    ``scipy.linalg.solve_discrete_are`` on the whole augmented system, what MATLAB
    ``dlqr`` does; O((n + n_p)^3). The reference.
``'structured'``
    Exploits that the register is nilpotent and uncontrollable. Partition the Riccati
    matrix ``P = [[P11, P12], [P12', P22]]``. P11 solves the DARE of the vehicle alone
    (cost ``C_v' Q C_v``); P12 solves the Stein equation ``P12 = Acl' P12 D + Q12`` with
    ``Acl = Ad - Bd K_v``, whose solution is the finite sum
    ``P12[:, m] = Acl'^m q_0 + Acl'^(m-1) q_1`` because ``Q12`` has only two non-zero
    columns and ``D^(n+1) = 0``. Then ``K_v = S^-1 Bd' P11 Ad`` and
    ``k_r,m = S^-1 Bd' P12[:, m-1]`` (``k_r0 = 0``), ``S = R2 + Bd' P11 Bd``.
    O(n^3 + n n_p). The default.

The gains are rewritten in the driver frame (eq. 3.16) with ``y_pi = y_ri - y - i U T
theta``: the preview gains are unchanged and the gains on y and theta become the
*residuals* ``k_y' = k_y + sum k_ri`` and ``k_theta' = k_theta + U T sum i k_ri``, which
vanish only when the preview gains have decayed inside the preview (Cole et al. 2006).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.core.driver_model import DriverParams, InternalModel, get_driver_model
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE, VehicleParams
from driver_sim.errors import ConfigError, DriverSimWarning, ModelError

__all__ = [
    'LQR_SOLVERS',
    'RESIDUAL_WARN_FRACTION',
    'DriverGains',
    'PreviewLqrSolution',
    'augmented_system',
    'driver_gains',
    'preview_lqr',
]

FloatArray = npt.NDArray[np.float64]

LQR_SOLVERS = ('structured', 'dense')

#: Warn when a dropped driver-frame gain exceeds this fraction of its ground-frame value.
#: At the thesis's defaults (G_I {0.05, 5}, 20 m/s, 4 s preview) the residual is about 9 %:
#: reported, but the preview gains have decayed to under 1 % of their peak by 4 s.
RESIDUAL_WARN_FRACTION = 0.10


@dataclass(frozen=True, slots=True)
class PreviewLqrSolution:
    """Ground-frame preview LQR gains ``u = -(k_x x + k_r y_r)``.

    Attributes
    ----------
    state_gains : (n,) ndarray
        Gains on the internal-model states.
    preview_gains : (n_p + 1,) ndarray
        Gains k_r0..k_rn on the road register [rad/m]; k_r0 is 0 in this formulation.
    riccati_vehicle : (n, n) ndarray
        P11, the vehicle block of the Riccati solution.
    solver : str
        ``'structured'`` or ``'dense'``.
    """

    state_gains: FloatArray
    preview_gains: FloatArray
    riccati_vehicle: FloatArray
    solver: str


def _cost_columns(internal: InternalModel, q_y: float, q_theta: float, ut: float,
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Q11 and the two non-zero columns q0, q1 of Q12 of ``C' Q C`` (eq. 3.12)."""
    n = internal.Ad.shape[0]
    iy, ith = internal.y_index, internal.theta_index
    q11 = np.zeros((n, n))
    q11[iy, iy] = q_y
    q11[ith, ith] = q_theta
    q0 = np.zeros(n)
    q0[iy] = -q_y
    q0[ith] = q_theta / ut
    q1 = np.zeros(n)
    q1[ith] = -q_theta / ut
    return q11, q0, q1


def augmented_system(internal: InternalModel, *, q_y: float, q_theta: float,
                     speed_mps: float, sample_period_s: float, preview_points: int,
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Dense augmented plant and state cost of eqs. 3.8, 3.12-3.14.

    Parameters
    ----------
    internal : InternalModel
        The driver's internal model.
    q_y, q_theta : float
        Cost weights [1/m^2], [1/rad^2].
    speed_mps : float
        U [m/s].
    sample_period_s : float
        T [s].
    preview_points : int
        n_p; the register has n_p + 1 points.

    Returns
    -------
    A : (N, N) ndarray
        ``blkdiag(Ad, D)`` with ``N = n + n_p + 1``.
    B : (N, 1) ndarray
        ``[Bd; 0]``.
    Q : (N, N) ndarray
        ``C' diag(q_y, q_theta) C``.
    """
    n, nr = internal.Ad.shape[0], preview_points + 1
    ut = speed_mps * sample_period_s
    A = np.zeros((n + nr, n + nr))
    A[:n, :n] = internal.Ad
    A[n:, n:] = np.eye(nr, k=1)
    B = np.zeros((n + nr, 1))
    B[:n] = internal.Bd
    C = np.zeros((2, n + nr))
    C[0, internal.y_index], C[0, n] = 1.0, -1.0
    C[1, internal.theta_index], C[1, n], C[1, n + 1] = 1.0, 1.0 / ut, -1.0 / ut
    return A, B, C.T @ np.diag([q_y, q_theta]) @ C


def _check_weights(q_y: float, q_theta: float) -> None:
    # With q_y = 0 the lateral position is invisible to the cost, so its integrator mode is
    # undetectable and no stabilising Riccati solution exists (whatever q_theta is).
    if not (q_y > 0.0 and q_theta >= 0.0):
        raise ModelError(f'q_y must be > 0 and q_theta >= 0, got q_y={q_y!r}, '
                         f'q_theta={q_theta!r}; with no cost on lateral error there is no '
                         'stabilising controller')


def preview_lqr(internal: InternalModel, *, q_y: float, q_theta: float, speed_mps: float,
                sample_period_s: float, preview_points: int, steer_weight: float = 1.0,
                solver: str = 'structured') -> PreviewLqrSolution:
    """Solve the preview LQR of eqs. 3.8-3.15 for one internal model.

    Parameters
    ----------
    internal : InternalModel
        The driver's internal model (from ``DriverModel.internal_model``).
    q_y, q_theta : float
        Cost weights [1/m^2], [1/rad^2].
    speed_mps : float
        U [m/s].
    sample_period_s : float
        T [s].
    preview_points : int
        n_p >= 2.
    steer_weight : float, optional
        R2 [1/rad^2] (eq. 3.11: 1).
    solver : {'structured', 'dense'}
        See the module docstring.

    Returns
    -------
    PreviewLqrSolution
        Gains for ``u = -K z``.

    Raises
    ------
    ConfigError
        If `solver` is unknown.
    ModelError
        If both weights are zero or the Riccati equation has no stabilising solution.
    """
    _check_weights(q_y, q_theta)
    if solver not in LQR_SOLVERS:
        raise ConfigError(f'unknown LQR solver {solver!r}; valid solvers: '
                          f'{", ".join(LQR_SOLVERS)}')
    Ad, Bd, n = internal.Ad, internal.Bd, internal.Ad.shape[0]
    R = np.array([[steer_weight]])
    try:
        if solver == 'dense':
            A, B, Q = augmented_system(internal, q_y=q_y, q_theta=q_theta,
                                       speed_mps=speed_mps, sample_period_s=sample_period_s,
                                       preview_points=preview_points)
            P = _solve_dare(A, B, Q, R)
            K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)[0]
            return PreviewLqrSolution(K[:n].copy(), K[n:].copy(), P[:n, :n].copy(), solver)
        ut = speed_mps * sample_period_s
        q11, q0, q1 = _cost_columns(internal, q_y, q_theta, ut)
        P11 = _small_dare(Ad, Bd, q11, float(steer_weight))
    except (np.linalg.LinAlgError, ValueError) as err:
        raise ModelError(f'the Riccati equation of {internal.state_names} at '
                         f'U={speed_mps!r} m/s has no stabilising solution ({err}); check '
                         'the weights and the vehicle parameters') from err
    S = R[0, 0] + float(Bd[:, 0] @ P11 @ Bd[:, 0])
    g = Bd[:, 0] / S                                   # S^-1 Bd'
    k_state = g @ P11 @ Ad
    acl_t = (Ad - np.outer(Bd[:, 0], k_state)).T
    # k_r,m = g' P12[:, m-1] with P12[:, j] = Acl'^j q_0 + Acl'^(j-1) q_1, i.e.
    # k_r,m = r_(m-1) q_0 + r_(m-2) q_1 with the rows r_j = g' Acl'^j
    rows = _power_rows(g, acl_t, preview_points)
    k_road = np.zeros(preview_points + 1)
    k_road[1:] = rows @ q0
    k_road[2:] += rows[:-1] @ q1
    return PreviewLqrSolution(k_state, k_road, P11, solver)


def _power_rows(v: FloatArray, M: FloatArray, count: int) -> FloatArray:
    """Rows ``v' M^j`` for j = 0..count-1, by doubling (O(log count) products)."""
    rows = v[None, :]
    power = M
    while rows.shape[0] < count:
        rows = np.vstack((rows, rows @ power))
        power = power @ power
    return np.asarray(rows[:count])


#: Iteration limit of the doubling DARE solver (it converges like rho^(2^k)).
_SDA_MAX_ITER = 50


def _small_dare(A: FloatArray, B: FloatArray, Q: FloatArray, r: float) -> FloatArray:
    """Stabilising solution P of ``P = A'PA - A'PB (r + B'PB)^-1 B'PA + Q``, single input.

    Every identification evaluation solves one of these (2-8 states), so three solvers are
    tried from the cheapest, each result checked by `_checked_dare` (DARE residual, stable
    closed loop) before it is accepted:

    1. the eigenvectors of the symplectic matrix (Vaughan 1970; Laub 1979 section 3):
       one 2n x 2n ``eig`` when Ad is invertible, as a ZOH discretisation always is;
    2. structure-preserving doubling (Chu, Fan and Lin 2005), quadratically convergent,
       for a singular Ad (G_IV's delay register) or a badly conditioned pencil;
    3. ``scipy.linalg.solve_discrete_are`` (QZ), which decides and reports a failure.

    1 and 2 agree to ~1e-12 relative and cost ~0.1 and ~0.3 ms here against ~1 ms for 3
    (``bench/identify.py`` reports fit times).
    """
    for solver in (_dare_eigen, _dare_doubling):
        P = solver(A, B[:, 0], Q, r)
        if P is not None and _checked_dare(P, A, B[:, 0], Q, r):
            return P
    return np.asarray(_solve_dare(A, B, Q, np.array([[r]])))


def _checked_dare(P: FloatArray, A: FloatArray, b: FloatArray, Q: FloatArray,
                  r: float) -> bool:
    """P solves the DARE to 1e-10 (1-norms) and its closed loop is stable."""
    with np.errstate(over='ignore', invalid='ignore'):
        pb = P @ b
        acl = A - np.outer(b, (pb @ A) / (r + float(b @ pb)))
        residual = A.T @ P @ acl + Q - P
        error, size = float(np.abs(residual).sum()), float(np.abs(P).sum())
    if not (np.all(np.isfinite(acl)) and np.isfinite(error) and np.isfinite(size)):
        return False
    return bool(error <= 1e-10 * size and np.max(np.abs(np.linalg.eigvals(acl))) < 1.0 - 1e-9)


def _dare_eigen(A: FloatArray, b: FloatArray, Q: FloatArray, r: float) -> FloatArray | None:
    """P from the stable eigenvectors [U1; U2] of the symplectic matrix, ``P = U2 U1^-1``;
    None if Ad or U1 is singular or the eigenproblem fails (non-finite weights)."""
    n = A.shape[0]
    with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
        try:
            ai_t = np.linalg.inv(A).T
            g_ai_t = np.outer(b, b @ ai_t) / r          # G A^-T, G = b r^-1 b'
            Z = np.empty((2 * n, 2 * n))
            Z[:n, :n] = A + g_ai_t @ Q
            Z[:n, n:] = -g_ai_t
            Z[n:, :n] = -ai_t @ Q
            Z[n:, n:] = ai_t
            w, V = np.linalg.eig(Z)
            stable = np.argsort(np.abs(w))[:n]          # eigenvalues pair up as (l, 1/l)
            P = np.linalg.solve(V[:n, stable].T, V[n:, stable].T).T.real
        except np.linalg.LinAlgError:
            return None
    return np.asarray(0.5 * (P + P.T))


def _dare_doubling(A: FloatArray, b: FloatArray, Q: FloatArray,
                   r: float) -> FloatArray | None:
    """P by structure-preserving doubling, written for few small-array calls (LAPACK
    ``dgesv`` directly, 1-norms as absolute sums); None if it does not converge."""
    dgesv = _lapack_dgesv()
    n = A.shape[0]
    eye = np.eye(n)
    a, g, h = A, np.outer(b, b) / r, Q
    rhs = np.empty((n, 2 * n))
    with np.errstate(over='ignore', invalid='ignore'):   # a diverging pencil: None
        for _ in range(_SDA_MAX_ITER):
            rhs[:, :n] = a
            rhs[:, n:] = g
            _, _, s, info = dgesv(eye + g @ h, rhs)
            if info != 0:
                return None
            dh = a.T @ h @ s[:, :n]
            g = g + a @ s[:, n:] @ a.T
            a = a @ s[:, :n]
            h = h + dh
            step, size = float(np.abs(dh).sum()), float(np.abs(h).sum())
            if not (np.isfinite(step) and np.isfinite(size)):
                return None
            if step <= 1e-13 * size:
                return np.asarray(0.5 * (h + h.T))
    return None


@functools.cache
def _lapack_dgesv() -> Any:
    """LAPACK ``dgesv`` from scipy, imported on first use (see `_solve_dare`)."""
    from scipy.linalg import lapack

    return lapack.dgesv


@dataclass(frozen=True, slots=True)
class DriverGains:
    """A driver's controller, in the ground frame (eq. 3.15) and driver frame (eq. 3.16).

    Attributes
    ----------
    params : DriverParams
        The driver the gains belong to.
    speed_mps : float
        U [m/s] the gains were computed for.
    internal : InternalModel
        The internal model they were computed with.
    ground_state_gains : (n,) ndarray
        Gains on every internal-model state, y and theta included (eq. 3.15).
    preview_gains : (n_p + 1,) ndarray
        k_p0..k_pn [rad/m], nearest first; identical in both frames.
    preview_times_s : (n_p + 1,) ndarray
        ``i T`` for each preview gain [s].
    feedback_names : tuple of str
        Driver-frame feedback states (eq. 3.16), e.g. ``('v', 'omega')``.
    feedback_gains : (m,) ndarray
        Their gains (``delta = -(k . x + k_p . y_p)``).
    residual_k_y : float
        ``k_y + sum k_ri`` [rad/m], dropped by the driver-frame form.
    residual_k_theta : float
        ``k_theta + U T sum i k_ri`` [rad/rad], dropped by the driver-frame form.
    solver : str
        Which solver ran.
    """

    params: DriverParams
    speed_mps: float
    internal: InternalModel
    ground_state_gains: FloatArray
    preview_gains: FloatArray
    preview_times_s: FloatArray
    feedback_names: tuple[str, ...]
    feedback_gains: FloatArray
    residual_k_y: float
    residual_k_theta: float
    solver: str

    @property
    def relative_residual(self) -> float:
        """Largest dropped gain as a fraction of its ground-frame value [-]."""
        ky = self.ground_state_gains[self.internal.y_index]
        kth = self.ground_state_gains[self.internal.theta_index]
        ry = abs(self.residual_k_y) / abs(ky) if ky != 0.0 else 0.0
        rth = abs(self.residual_k_theta) / abs(kth) if kth != 0.0 else 0.0
        return float(max(ry, rth))

    def feedback_gain(self, name: str) -> float:
        """The driver-frame gain on state `name` (e.g. ``'omega'``)."""
        try:
            return float(self.feedback_gains[self.feedback_names.index(name)])
        except ValueError:
            raise ConfigError(f'{self.params.model} has no state {name!r}; its feedback '
                              f'states are {", ".join(self.feedback_names) or "none"}') from None


def driver_gains(params: DriverParams, speed_mps: float,
                 vehicle: VehicleParams = DEFAULT_VEHICLE, *, solver: str = 'structured',
                 warn: bool = True) -> DriverGains:
    """Compute a driver's LQR preview controller at `speed_mps`.

    Parameters
    ----------
    params : DriverParams
        Model and weights.
    speed_mps : float
        U [m/s], > 0.
    vehicle : VehicleParams, optional
        The vehicle the driver has learnt.
    solver : {'structured', 'dense'}
        Riccati solver (module docstring).
    warn : bool, optional
        Emit a ``DriverSimWarning`` when the driver-frame residual exceeds
        ``RESIDUAL_WARN_FRACTION`` of the ground-frame gain (the preview is too short).

    Returns
    -------
    DriverGains
        Ground- and driver-frame gains.

    Raises
    ------
    ConfigError
        If `speed_mps` is not > 0 or `solver` is unknown.
    ModelError
        If the LQR has no solution.

    Examples
    --------
    >>> g = driver_gains(DriverParams('G_I', q_y=0.05, q_theta=5.0), 20.0)
    >>> round(g.feedback_gain('omega'), 3) > 0
    True
    """
    model = get_driver_model(params.model)
    internal = model.internal_model(speed_mps, params, vehicle)
    T, n_p = params.sample_period_s, params.preview_points
    sol = preview_lqr(internal, q_y=params.q_y, q_theta=params.q_theta, speed_mps=speed_mps,
                      sample_period_s=T, preview_points=n_p,
                      steer_weight=params.steer_weight, solver=solver)
    k = sol.state_gains
    idx = np.arange(n_p + 1)
    res_y = float(k[internal.y_index] + sol.preview_gains.sum())
    res_th = float(k[internal.theta_index] + speed_mps * T * (idx * sol.preview_gains).sum())
    gains = DriverGains(params=params, speed_mps=float(speed_mps), internal=internal,
                        ground_state_gains=k, preview_gains=sol.preview_gains,
                        preview_times_s=np.asarray(idx * T, dtype=np.float64),
                        feedback_names=internal.feedback_names,
                        feedback_gains=k[list(internal.feedback_indices)],
                        residual_k_y=res_y, residual_k_theta=res_th, solver=sol.solver)
    if warn and gains.relative_residual > RESIDUAL_WARN_FRACTION:
        warnings.warn(
            f'{params.model} at {speed_mps} m/s: the driver-frame form drops k_y\'={res_y:.3g}'
            f' and k_theta\'={res_th:.3g} ({100 * gains.relative_residual:.1f}% of the '
            f'ground-frame gains); the preview ({params.preview_time_s} s) is too short for '
            'the preview gains to decay, lengthen preview_time_s', DriverSimWarning,
            stacklevel=2)
    return gains


def _solve_dare(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray) -> FloatArray:
    """``scipy.linalg.solve_discrete_are``, imported when first needed (a node that never
    synthesises a controller starts ~0.2 s sooner without scipy.linalg)."""
    from scipy.linalg import solve_discrete_are

    return np.asarray(solve_discrete_are(A, B, Q, R))
