# SPDX-License-Identifier: Apache-2.0
"""Road generators: random PSD roads (eq. 4.24, App. E), 180-degree curves (section 2.1.7).

* `random_road`: track angle with one-sided PSD ``Phi(chi) = kappa chi^gamma``
  [rad^2/(cycles/m)], flat below ``chi_flat`` = 3e-4 cycles/m, shaped by the magnitude of
  a 10th-order Butterworth low-pass at ``chi_cut`` (section 4.2.2.3), at 4 m spacing.
  The variance of the track angle is ``integral_0^inf Phi(chi) |H(chi)|^2 d chi``; this
  normalisation gives Xi(delta_e=0) = 11.5 deg for G_I {0.05, 5} at 20 m/s (Tables 4.1,
  5.1), checked by ``test/core/test_closed_loop.py``.
* `curve_180`: inward straight, linear-curvature transition turning 15 deg, 150 deg at
  constant radius, outward transition and straight (Figure 2.4).
* `chapter2_experiment`: all 25 (width, radius) combinations of section 2.1.7 in random
  order, 180-degree curves of alternating direction separated by 400 m straights; the
  width changes where each curve's inward transition begins.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from itertools import product

import numpy as np
import numpy.typing as npt

from driver_sim.core.road import Road
from driver_sim.errors import ConfigError

__all__ = [
    'CH2_RADII_M',
    'CH2_WIDTHS_M',
    'ROAD_GENERATORS',
    'RandomRoadParams',
    'chapter2_experiment',
    'curve_180',
    'random_road',
    'straight_road',
]

FloatArray = npt.NDArray[np.float64]

#: Section 2.1.7: five lane widths and five radii, all 25 combinations.
CH2_WIDTHS_M = (2.4, 2.8, 3.2, 3.6, 4.2)
CH2_RADII_M = (66.0, 94.0, 129.0, 190.0, 262.0)


@dataclass(frozen=True, slots=True)
class RandomRoadParams:
    """Random road of section 4.2.2 (defaults: Table 5.1 caption).

    Attributes
    ----------
    psd_magnitude : float
        kappa [rad^2/(cycles/m)^(gamma+1)] (5e-5).
    psd_exponent : float
        gamma [-] (-2: white curvature, Appendix E).
    cutoff_cycles_per_m : float
        chi_cut of the 10th-order Butterworth [cycles/m] (0.1 in chapter 5; 0.05 in the
        chapter-4 validation, Table 4.1).
    flat_below_cycles_per_m : float
        The PSD is constant below this wavenumber [cycles/m] (3e-4).
    spacing_m : float
        Node spacing [m] (4 m, section 4.2.2.3).
    filter_order : int
        Butterworth order (10).
    width_m : float
        Lane width [m] (2.5 or 3.5 in Table 5.1).
    """

    psd_magnitude: float = 5.0e-5
    psd_exponent: float = -2.0
    cutoff_cycles_per_m: float = 0.1
    flat_below_cycles_per_m: float = 3.0e-4
    spacing_m: float = 4.0
    filter_order: int = 10
    width_m: float = 3.5

    def __post_init__(self) -> None:
        for name in ('psd_magnitude', 'cutoff_cycles_per_m', 'flat_below_cycles_per_m',
                     'spacing_m', 'width_m'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ConfigError(f'{name} must be finite and > 0, got {v!r}')
        if not np.isfinite(self.psd_exponent):
            raise ConfigError(f'psd_exponent must be finite, got {self.psd_exponent!r}')
        if not (isinstance(self.filter_order, (int, np.integer)) and self.filter_order >= 1):
            raise ConfigError(f'filter_order must be an integer >= 1, got '
                              f'{self.filter_order!r}')
        if self.cutoff_cycles_per_m >= 0.5 / self.spacing_m:
            raise ConfigError(
                f'cutoff_cycles_per_m ({self.cutoff_cycles_per_m}) must be below the Nyquist '
                f'wavenumber 1/(2 spacing) = {0.5 / self.spacing_m:.4g} cycles/m; reduce '
                'spacing_m or the cut-off')


def _psd(params: RandomRoadParams, chi: FloatArray) -> FloatArray:
    base = params.psd_magnitude * np.maximum(chi, params.flat_below_cycles_per_m) ** \
        params.psd_exponent
    butter = 1.0 / (1.0 + (chi / params.cutoff_cycles_per_m) ** (2 * params.filter_order))
    return np.asarray(base * butter)


def random_road(length_m: float, params: RandomRoadParams = RandomRoadParams(), *,
                rng: np.random.Generator) -> Road:
    """A random road whose track angle has the PSD of eq. 4.24.

    Parameters
    ----------
    length_m : float
        Spine length [m], > 0 (4000 in chapter 5).
    params : RandomRoadParams, optional
        Spectrum, filter, spacing and width.
    rng : numpy.random.Generator
        Randomness; the same seed gives the identical road.

    Returns
    -------
    Road
        Starting at the origin heading along +x (the heading offset is removed).

    Raises
    ------
    ConfigError
        If `length_m` is not > 0.
    """
    if not (np.isfinite(length_m) and length_m > 0.0):
        raise ConfigError(f'road length_m must be > 0, got {length_m!r}')
    dx = params.spacing_m
    n = int(np.ceil(length_m / dx)) + 1
    # long enough to carry the flat low-wavenumber part of the spectrum
    n_fft = 1 << int(np.ceil(np.log2(max(2 * n, 4.0 / (params.flat_below_cycles_per_m * dx)))))
    chi = np.asarray(np.fft.rfftfreq(n_fft, d=dx), dtype=np.float64)
    dchi = chi[1]
    amp = np.sqrt(_psd(params, chi) * dchi)
    amp[0] = 0.0
    coeff = 0.5 * n_fft * amp * (rng.standard_normal(chi.size)
                                 - 1j * rng.standard_normal(chi.size))
    coeff[-1] = coeff[-1].real * np.sqrt(2.0)   # the Nyquist term is a single cosine
    psi = np.fft.irfft(coeff, n=n_fft)[:n]
    psi = psi - psi[0]
    s = np.asarray(dx * np.arange(n), dtype=np.float64)
    return Road(s, psi, np.full(n, params.width_m), name='random_psd',
                metadata={'generator': 'random', 'length_m': float(length_m),
                          **asdict(params)})


def _curve_nodes(radius_m: float, direction: int, transition_deg: float,
                 node_spacing_m: float) -> tuple[FloatArray, FloatArray]:
    """(s, psi) of one 180-degree curve without its straights, starting at s=0, psi=0."""
    k = direction / radius_m
    trans_rad = np.deg2rad(transition_deg)
    l_t = 2.0 * radius_m * trans_rad            # curvature rises linearly: psi = k s^2/(2 L_t)
    l_c = radius_m * (np.pi - 2.0 * trans_rad)  # 150 deg at constant radius
    n_t = max(int(np.ceil(l_t / node_spacing_m)), 4)
    n_c = max(int(np.ceil(l_c / node_spacing_m)), 2)
    s1 = np.linspace(0.0, l_t, n_t + 1)
    psi1 = k * s1 ** 2 / (2.0 * l_t)
    s2 = np.linspace(0.0, l_c, n_c + 1)[1:]
    psi2 = psi1[-1] + k * s2
    s3 = np.linspace(0.0, l_t, n_t + 1)[1:]
    psi3 = psi2[-1] + k * (s3 - s3 ** 2 / (2.0 * l_t))
    s = np.concatenate((s1, l_t + s2, l_t + l_c + s3))
    return s, np.concatenate((psi1, psi2, psi3))


def curve_180(radius_m: float, width_m: float, *, direction: int = 1,
              straight_in_m: float = 100.0, straight_out_m: float = 100.0,
              transition_deg: float = 15.0, node_spacing_m: float = 0.5) -> Road:
    """One 180-degree test curve of section 2.1.7 (Figure 2.4).

    Parameters
    ----------
    radius_m : float
        Radius of the 150-degree constant-curvature part [m].
    width_m : float
        Lane width [m].
    direction : {1, -1}, optional
        1 turns left, -1 right.
    straight_in_m, straight_out_m : float, optional
        Lengths of the inward and outward straights [m].
    transition_deg : float, optional
        Heading change over each linear-curvature transition [deg] (15).
    node_spacing_m : float, optional
        Node spacing on the curved parts [m]; the transitions (clothoids) are represented
        by arcs of this length.

    Returns
    -------
    Road
        The curve, starting at the origin heading along +x.
    """
    _check_curve(radius_m, width_m, direction, transition_deg, node_spacing_m)
    for name, v in (('straight_in_m', straight_in_m), ('straight_out_m', straight_out_m)):
        if not (np.isfinite(v) and v > 0.0):
            raise ConfigError(f'{name} must be > 0, got {v!r}')
    sc, psic = _curve_nodes(radius_m, direction, transition_deg, node_spacing_m)
    s = np.concatenate(([0.0], straight_in_m + sc, [straight_in_m + sc[-1] + straight_out_m]))
    psi = np.concatenate(([0.0], psic, [psic[-1]]))
    return Road(s, psi, np.full(s.size, float(width_m)), name='curve_180',
                metadata={'generator': 'curve_180', 'radius_m': float(radius_m),
                          'direction': int(direction), 'straight_in_m': float(straight_in_m),
                          'straight_out_m': float(straight_out_m),
                          'transition_deg': float(transition_deg)})


def _check_curve(radius_m: float, width_m: float, direction: int, transition_deg: float,
                 node_spacing_m: float) -> None:
    if not (np.isfinite(radius_m) and radius_m > 0.0):
        raise ConfigError(f'radius_m must be > 0, got {radius_m!r}')
    if not (np.isfinite(width_m) and width_m > 0.0):
        raise ConfigError(f'width_m must be > 0, got {width_m!r}')
    if direction not in (1, -1):
        raise ConfigError(f'direction must be 1 (left) or -1 (right), got {direction!r}')
    if not 0.0 < transition_deg < 90.0:
        raise ConfigError(f'transition_deg must be in (0, 90), got {transition_deg!r}')
    if not (np.isfinite(node_spacing_m) and node_spacing_m > 0.0):
        raise ConfigError(f'node_spacing_m must be > 0, got {node_spacing_m!r}')


def chapter2_experiment(*, rng: np.random.Generator, widths_m: tuple[float, ...] = CH2_WIDTHS_M,
                        radii_m: tuple[float, ...] = CH2_RADII_M, straight_m: float = 400.0,
                        transition_deg: float = 15.0, node_spacing_m: float = 1.0) -> Road:
    """The 25-curve speed-choice experiment of section 2.1.7.

    Parameters
    ----------
    rng : numpy.random.Generator
        Orders the (width, radius) combinations; the same seed gives the same road.
    widths_m, radii_m : tuple of float, optional
        The lane widths and radii; every combination is driven once.
    straight_m : float, optional
        Straight before each curve and after the last [m] (400).
    transition_deg, node_spacing_m : float, optional
        As `curve_180`.

    Returns
    -------
    Road
        Curves alternate left and right; ``metadata['curves']`` lists, in driving order,
        each curve's ``radius_m``, ``width_m``, ``direction`` and the ``s_start_m`` /
        ``s_end_m`` of its curved part.
    """
    combos = list(product(widths_m, radii_m))
    order = rng.permutation(len(combos))
    s_nodes, psi_nodes, w_nodes = [0.0], [0.0], []
    s_end, psi_end = 0.0, 0.0
    curves = []
    for j, idx in enumerate(order):
        width, radius = combos[int(idx)]
        direction = 1 if j % 2 == 0 else -1
        _check_curve(radius, width, direction, transition_deg, node_spacing_m)
        sc, psic = _curve_nodes(radius, direction, transition_deg, node_spacing_m)
        start = s_end + straight_m
        if j == 0:
            w_nodes.append(width)   # the first straight; later straights keep the width
            # of the curve before them, so the width changes where each curve begins
        s_nodes.extend(start + sc)
        psi_nodes.extend(psi_end + psic)
        w_nodes.extend([width] * sc.size)
        curves.append({'radius_m': float(radius), 'width_m': float(width),
                       'direction': direction, 's_start_m': float(start),
                       's_end_m': float(start + sc[-1])})
        s_end, psi_end = start + sc[-1], psi_end + psic[-1]
    s_nodes.append(s_end + straight_m)
    psi_nodes.append(psi_end)
    w_nodes.append(w_nodes[-1])
    return Road(np.array(s_nodes), np.array(psi_nodes), np.array(w_nodes),
                name='chapter2_experiment',
                metadata={'generator': 'chapter2', 'straight_m': float(straight_m),
                          'transition_deg': float(transition_deg), 'curves': curves})


def straight_road(length_m: float, width_m: float) -> Road:
    """A straight road of `length_m` [m] along +x.

    Parameters
    ----------
    length_m : float
        Spine length [m], > 0.
    width_m : float
        Lane width [m].

    Returns
    -------
    Road
        Two nodes, from the origin heading along +x.

    Raises
    ------
    ConfigError
        If `length_m` is not > 0.
    """
    if not (np.isfinite(length_m) and length_m > 0.0):
        raise ConfigError(f'road length_m must be > 0, got {length_m!r}')
    return Road(np.array([0.0, length_m]), np.zeros(2), np.full(2, float(width_m)),
                name='straight',
                metadata={'generator': 'straight', 'length_m': float(length_m)})


#: Generator names usable from YAML and the command line.
ROAD_GENERATORS = ('random', 'curve_180', 'chapter2', 'straight', 'file')
