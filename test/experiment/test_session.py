# SPDX-License-Identifier: Apache-2.0
"""The shipped session files against the thesis (Table 5.1, section 2.1.7) and bad sessions."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from driver_sim.errors import ConfigError
from driver_sim.experiment.session import load_session

REPO = Path(__file__).resolve().parents[2]
EXPERIMENTS = REPO / 'params' / 'experiments'

#: Table 5.1: speeds of tracks 1-15; sessions 1-5 on 2.5 m, 6-10 on 3.5 m; subject 1-5 twice.
TABLE_5_1_SPEEDS = {2.5: [20, 20, 20, 25, 25, 25, 30, 30, 30, 35, 35, 35, 40, 40, 40],
                    3.5: [30, 30, 30, 35, 35, 35, 40, 40, 40, 45, 45, 45, 50, 50, 50]}


@pytest.mark.parametrize('path', sorted(EXPERIMENTS.glob('*.yaml')), ids=lambda p: p.stem)
def test_every_shipped_session_loads(path: Path) -> None:
    session = load_session(path)
    assert session.trials
    for f in (session.driver, session.vehicle, session.speed_choice):
        assert not f or Path(f).exists(), f


@pytest.mark.parametrize('number', range(1, 11))
def test_table_5_1_sessions(number: int) -> None:
    s = load_session(EXPERIMENTS / f'table5_1_session_{number:02d}.yaml')
    width = 2.5 if number <= 5 else 3.5
    assert s.subject == str((number - 1) % 5 + 1)
    fixed = [t for t in s.trials if t.speed_mps > 0]
    assert [t.speed_mps for t in fixed] == TABLE_5_1_SPEEDS[width]
    for t in fixed:
        assert t.width_m == width and t.warmup_s == 10.0      # section 5.1.2
        assert t.road.kind == 'random' and t.road.length_m == 4000.0
        # Table 5.1 caption: chi_cut = 0.1 /m, kappa = 5e-5, gamma = -2
        assert (t.road.cutoff_cycles_per_m, t.road.psd_magnitude,
                t.road.psd_exponent) == (0.1, 5e-5, -2.0)
    assert sum(t.duration_s for t in fixed) / 60 == pytest.approx(
        sum(4000 / u for u in TABLE_5_1_SPEEDS[width]) / 60)     # ~40 min with the breaks
    # every track a different road: 150 over the programme
    assert len({t.road.seed for t in s.trials}) == len(s.trials)
    # the free-speed track that ended each session (section 5.1.2), same width
    (free,) = [t for t in s.trials if t.speed_mps == 0.0]
    assert free.track == 16 and free.width_m == width and free is s.trials[-1]


def test_the_25_curve_sessions() -> None:
    human = load_session(EXPERIMENTS / 'chapter2_speed_choice.yaml')
    virtual = load_session(EXPERIMENTS / 'chapter2_speed_choice_virtual.yaml')
    for s in (human, virtual):
        (t,) = s.trials
        assert t.speed_mps == 0.0 and t.road.kind == 'chapter2'
        assert s.vehicle.endswith('vehicle_table_a61.yaml')       # chapter 2's vehicle
    assert human.steering == 'human' and human.clock_mode == 'realtime'
    assert virtual.clock_mode == 'accelerated' and virtual.speed_choice


def _write(tmp: Path, body: str) -> Path:
    p = tmp / 's.yaml'
    p.write_text(textwrap.dedent(body))
    return p


def test_free_speed_in_accelerated_time_needs_a_speed_choice(tmp_path: Path) -> None:
    body = """\
        steering: virtual
        clock_mode: accelerated
        trials: [{speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 1}}]
        """
    with pytest.raises(ConfigError, match='need a virtual driver that chooses its speed; add '
                                          'speed_choice: params/drivers/speed_choice_table'):
        load_session(_write(tmp_path, body))
    ok = load_session(_write(tmp_path, body + 'speed_choice: params/drivers/'
                                              'speed_choice_table_2_1.yaml\n'))
    assert Path(ok.speed_choice).exists()


def test_speed_choice_needs_a_virtual_driver(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match='speed_choice is for a virtual driver'):
        load_session(_write(tmp_path, """\
            steering: human
            clock_mode: realtime
            speed_choice: params/drivers/speed_choice_table_2_1.yaml
            trials: [{speed_mps: 0.0, width_m: 3.2, road: {seed: 1}}]
            """))


def test_unknown_trial_key_lists_the_valid_ones(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"trial 0: unknown key\(s\) max_time_s; valid: "
                                          r'track, .*max_duration_s'):
        load_session(_write(tmp_path, """\
            trials: [{speed_mps: 0.0, width_m: 3.2, max_time_s: 5.0}]
            clock_mode: realtime
            """))


@pytest.mark.parametrize(('trial', 'message'), [
    ("{speed_mps: fast, width_m: 3.5, road: {seed: 1}}", r"trial 0 speed_mps .* must be a "
                                                         r"number, got 'fast'"),
    ("{speed_mps: .nan, width_m: 3.5, road: {seed: 1}}", r'speed_mps .* finite number'),
    ("{speed_mps: 20.0, width_m: -3.5, road: {seed: 1}}", r'width_m \[m\] must be a finite '
                                                          r'number > 0'),
    ("{speed_mps: 20.0, width_m: 1.8, road: {seed: 1}}", r'width_m 1.8 m is not wider than '
                                                         r'the vehicle \(2 m, vehicle_width_m'),
    ("{speed_mps: 20.0, width_m: 3.5, road: {seed: abc}}", r"road seed must be an integer, "
                                                           r"got 'abc'"),
    ("{speed_mps: 20.0, width_m: 3.5}", r'trial 0 road: no seed; every random road needs'),
    ("{speed_mps: 20.0, width_m: 3.5, road: {seed: 1, length_m: 50.0}}",
     r'50 m road lasts 2.5 s at 20 m/s, not longer than its 10 s warm-up; lengthen road '
     r'length_m beyond 200 m'),
    ("{speed_mps: 20.0, width_m: 3.5, road: {seed: 1, lenght_m: 50.0}}",
     r'road: unknown key\(s\) lenght_m; valid keys: kind, seed, length_m'),
])
def test_bad_trial_values_are_named_before_anything_starts(tmp_path: Path, trial: str,
                                                           message: str) -> None:
    body = f"""\
        steering: virtual
        clock_mode: accelerated
        trials: [{trial}]
        """
    with pytest.raises(ConfigError, match=message):
        load_session(_write(tmp_path, body))


def test_a_binary_session_file_is_named_not_a_unicode_traceback(tmp_path: Path) -> None:
    p = tmp_path / 's.yaml'
    p.write_bytes(bytes(range(256)))
    with pytest.raises(ConfigError, match='is not a text'):
        load_session(p)
