# SPDX-License-Identifier: Apache-2.0
"""One fit of a results store, as MATLAB's ``present`` shows a model (``results show --id``).

Parameters with their standard errors and units, the truth and bias for virtual drivers,
the parameter correlation, the noise polynomials, the fit figures (Xi(upsilon), Xi(eps),
VAF, AIC), the residual tests and how the fit ended.
"""

from __future__ import annotations

import json
import math
from typing import Any

from driver_sim.core.driver_model import parameter_unit as unit_of
from driver_sim.identification.diagnostics import ResidualDiagnostics

__all__ = ['IDENTIFIED', 'aic', 'present', 'unit_of']

#: Parameters a fit may identify, in display order (store columns of the same names).
IDENTIFIED = ('q_y', 'q_theta', 'nms_freq_hz', 'nms_damping')


def _json(text: Any, default: Any) -> Any:
    return json.loads(text) if text else default


def aic(row: dict[str, Any]) -> float:
    """Akaike's criterion of a fit, ``N ln(mean eps^2) + 2 d`` with d = identified
    parameters + noise polynomial coefficients. Without the constant N (ln 2 pi + 1) of
    MATLAB's raw ``aic``: compare it between fits of one trial, not with MATLAB's value."""
    n, xi = row.get('n_samples'), row.get('xi_eps_deg')
    if not n or xi is None or not xi > 0:
        return math.nan
    d = sum(row.get(p) is not None for p in IDENTIFIED)
    d += max(len(_json(row.get('noise_ar_json'), [1])) - 1, 0)
    d += max(len(_json(row.get('noise_ma_json'), [1])) - 1, 0)
    return float(n * math.log(math.radians(xi) ** 2) + 2 * d)


def _num(value: Any, fmt: str) -> str:
    """`value` formatted, or ``n/a`` (the store keeps NaN as NULL)."""
    return format(value, fmt) if isinstance(value, (int, float)) and value == value else 'n/a'


def _poly(coeffs: list[float]) -> str:
    terms = ['1'] + [f'{"-" if c < 0 else "+"} {abs(c):.4g} q^-{k}'
                     for k, c in enumerate(coeffs[1:], 1)]
    return ' '.join(terms)


def present(row: dict[str, Any]) -> str:
    """The text of one fit (a store row, `ResultsStore.rows`)."""
    where = (f"session {row.get('session') or '-'}, trial {row.get('trial_index')}, track "
             f"{row.get('track')}, {row.get('speed_mps')} m/s")
    lines = [f"fit {row.get('id')}: {row.get('model')} at tau' = {row.get('delay_s')} s "
             f"({row.get('delay_mode')}), {row.get('status')}; {where}",
             f"  bag {row.get('bag_path')}"]
    if row.get('status') == 'error':
        return '\n'.join(lines + [f"  error: {row.get('message')}"])
    truth = _json(row.get('truth_json'), {})
    if truth.get('model') not in (None, row.get('model')):
        truth = {}                # another model's truth: no bias to speak of
    for p in IDENTIFIED:
        v = row.get(p)
        if v is None:
            continue
        se = row.get(f'se_{p}')
        text = f'  {p:<12} = {v:10.4g} +- {se:.3g}' if se is not None else \
            f'  {p:<12} = {v:10.4g} +- (no SE)'
        text += f'  {unit_of(p)}'
        t = truth.get(p)
        if isinstance(t, (int, float)) and t:
            text += f'   truth {t:g}, bias {100.0 * (v - t) / t:+.1f} %'
        lines.append(text)
    cov = _json(row.get('covariance_json'), {})
    names = [p for p in IDENTIFIED if p in cov]
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            den = math.sqrt(cov[a][a] * cov[b][b]) if cov[a][a] > 0 and cov[b][b] > 0 else 0
            if den:
                lines.append(f'  correlation {a}-{b}: {cov[a][b] / den:+.3f}')
    ar, ma = _json(row.get('noise_ar_json'), [1.0]), _json(row.get('noise_ma_json'), [1.0])
    lines.append(f"  noise model H'(q) = C(q)/A(q), {row.get('noise_order')}: "
                 f'A(q) = {_poly(ar)}; C(q) = {_poly(ma)}')
    lines.append(f"  Xi(upsilon) = {_num(row.get('xi_upsilon_deg'), '.3f')} deg, Xi(eps) = "
                 f"{_num(row.get('xi_eps_deg'), '.3f')} deg, VAF = "
                 f"{_num(row.get('vaf_percent'), '.1f')} %, N = {row.get('n_samples')}, "
                 f"AIC = {_num(aic(row), '.1f')}")
    diag = row.get('diagnostics_json')
    if diag:
        d = ResidualDiagnostics.from_dict(json.loads(diag))
        xc = ', '.join(f'{k} {100 * d.xcorr_outside(k):.0f} %' for k in d.xcorr)
        lines.append(f'  residuals: ACF {100 * d.acf_outside:.0f} % of lags 1..{d.max_lag} '
                     f'outside the 99 % bounds (+-{d.bound_99:.3f}); cross-correlation with '
                     f'the inputs, lags 1..{d.max_lag} outside: {xc}')
    lines.append(f"  Ljung-Box p = {_num(row.get('ljung_box_pvalue'), '.3g')}; "
                 f"{row.get('iterations')} iterations, {row.get('n_evals')} evaluations, "
                 f"{'converged' if row.get('converged') else 'NOT converged'}; flags: "
                 f"{row.get('flags') or 'none'}")
    return '\n'.join(lines)
