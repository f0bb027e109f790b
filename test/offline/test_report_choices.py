# SPDX-License-Identifier: Apache-2.0
"""What the report draws at which delay, and the validation table as a table."""

from __future__ import annotations

from driver_sim.offline.report import _markdown_tables, choose_delays


def _row(bag: str, delay: float, xi_eps: float, *, flagged: bool = False) -> dict:
    return {'bag_path': bag, 'bag_fingerprint': bag, 'model': 'G_I', 'delay_s': delay,
            'xi_eps_deg': xi_eps, 'xi_upsilon_deg': 10 * xi_eps,
            'status': 'flagged' if flagged else 'ok'}


def test_each_model_gets_its_delay_of_lowest_xi_eps_on_the_same_trials():
    rows = [_row('a', 0.05, 2.0), _row('a', 0.2, 1.5), _row('b', 0.05, 2.1),
            _row('b', 0.2, 1.6),
            # c: flagged at 0.2 and very low at 0.05: not a trial of every delay, left out
            _row('c', 0.05, 0.1), _row('c', 0.2, 9.0, flagged=True)]
    (delay, why), = choose_delays({'G_I': rows}).values()
    assert delay == 0.2 and 'over the 2 trials fitted unflagged at every delay' in why
    assert '0.05 s: 2.050 / 20.500' in why and '0.2 s: 1.550 / 15.500' in why
    assert choose_delays({'G_I': rows}, 0.05)['G_I'] == (0.05, "tau' = 0.05 s as asked "
                                                               '(--delay-s)')
    assert choose_delays({'G_I': [_row('a', 0.2, 1.0)]})['G_I'][0] == 0.2


def test_the_validation_markdown_becomes_html_tables():
    text = ('# Validation\n\nsome words\n\n| model | U |\n|---|---|\n| G_I | 20 |\n'
            '|  | 50 |\n\nafter')
    out = _markdown_tables(text)
    assert '<table><tr><th>model</th><th>U</th></tr><tr><td>G_I</td><td>20</td></tr>' in out
    assert '<tr><td></td><td>50</td></tr></table>' in out and '---' not in out
    assert '<h3>Validation</h3>' in out and '<p>after</p>' in out


def test_the_weights_figure_draws_each_fit_with_its_se_the_unflagged_means_and_the_truth():
    import json

    import numpy as np
    import pytest
    pytest.importorskip('matplotlib')
    from driver_sim import plotting
    truth = json.dumps({'q_y': 0.05})
    rows = [{'speed_mps': 20.0, 'width_m': 3.5, 'q_y': v, 'se_q_y': se, 'truth_json': truth,
             'status': st, 'flags': 'at_bound' if st == 'flagged' else ''}
            for v, se, st in ((0.04, 0.01, 'ok'), (0.06, 0.02, 'ok'), (0.5, 0.1, 'flagged'))]
    ax = plotting.plot_weights_vs_speed(rows, 'q_y')
    assert ax.get_ylabel() == 'identified q_y (1/m^2)'
    (bars,) = ax.containers                                   # the unflagged fits
    np.testing.assert_allclose(np.asarray(bars.lines[0].get_ydata(), dtype=float), [0.04, 0.06])
    segments = bars.lines[2][0].get_segments()                 # +- SE, not the spread
    np.testing.assert_allclose([s[1][1] - s[0][1] for s in segments], [0.02, 0.04])
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert np.asarray(lines['flagged fit (not in the means)'].get_ydata(), float).tolist() == \
        [0.5]
    assert np.asarray(lines['truth 0.05'].get_ydata(), float).tolist() == [0.05, 0.05]
    means = [ln for ln in ax.get_lines() if ln.get_linestyle() == '-' and
             ln.get_label().startswith('_')]
    assert [np.asarray(m.get_ydata(), float).tolist() for m in means] == \
        [[pytest.approx(0.05)]]
