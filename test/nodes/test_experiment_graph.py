# SPDX-License-Identifier: Apache-2.0
"""The whole graph as processes: runner, lock-step, bags, agreement with the offline core."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from numpy.testing import assert_allclose
from ros_helpers import PARAMS, new_domain_id

from driver_sim.analysis.trial_summary import trial_summary
from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.lateral_error import lane_departure
from driver_sim.core.trial_summary import abs_percentile, counted_samples
from driver_sim.errors import DriverSimError
from driver_sim.experiment.runner import ExperimentRunner
from driver_sim.experiment.session import load_session
from driver_sim.io.params_file import params_for, virtual_driver_from_mapping
from driver_sim.io.road_spec import build_road
from driver_sim.io.trial_data import load_trial
from driver_sim.topics import bag_name

pytestmark = pytest.mark.ros

LENGTH_M, SPEED, SEED = 240.0, 20.0, 11


def _session(tmp: Path, *, driver: str = 'typical.yaml', trials: int = 1,
             state_rate_hz: float = 100.0) -> Path:
    rows = '\n'.join(f'  - {{track: {i + 1}, speed_mps: {SPEED}, width_m: 3.5, '
                     f'road: {{seed: {SEED + i}}}}}' for i in range(trials))
    path = tmp / 'session.yaml'
    path.write_text(textwrap.dedent(f"""\
        session: test_graph
        steering: virtual
        clock_mode: accelerated
        driver: {PARAMS / 'drivers' / driver}
        vehicle: {PARAMS / 'vehicle.yaml'}
        warmup_s: 2.0
        state_rate_hz: {state_rate_hz}
        road: {{kind: random, length_m: {LENGTH_M}, cutoff_cycles_per_m: 0.1}}
        trials:
        """) + rows + '\n')
    return path


def _run(tmp: Path, out: str, *, said: list[str] | None = None, **kw: object) -> list:
    session = load_session(_session(tmp, **kw))
    return ExperimentRunner(session, tmp / out, domain_id=new_domain_id(),
                            progress=None if said is None else said.append).run()


@pytest.fixture(scope='module')
def graph_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list]:
    tmp = tmp_path_factory.mktemp('graph')
    return tmp, _run(tmp, 'run1', trials=2)


def test_every_published_state_is_recorded_in_lock_step(graph_run):
    """Accelerated mode drops nothing: a state and a lateral error every 5 ticks (100 Hz)."""
    _, outcomes = graph_run
    assert len(outcomes) == 2
    for o in outcomes:
        data = load_trial(o.bag_path)
        n_ticks = int(round(o.trial.duration_s / 0.002))
        vs, le = data.stream('vehicle_state'), data.stream('lateral_error')
        assert vs['tick'].tolist() == list(range(0, n_ticks + 1, 5))
        assert le['time_s'].size == vs['tick'].size
        assert data.stream('steer_cmd')['time_s'].size == n_ticks // 25
        assert np.all(np.diff(vs['time_s']) > 0)
        assert data.metadata.road_seed == SEED + o.trial.index
        assert data.metadata.driver['truth']['q_theta'] == 19.4   # Table 5.4
        assert data.metadata.git_revision and data.metadata.node_parameters


def test_bags_decode_with_an_independent_reader_and_no_type_registration(graph_run):
    """mcap + mcap-ros2-support read every message from the embedded schemas alone."""
    _, outcomes = graph_run
    bag = outcomes[0].bag_path
    counts: dict[str, int] = {}
    with next(bag.glob('*.mcap')).open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/vehicle_state':           # absolute names in the bag
                assert np.isfinite(msg.x_m)
    own = load_trial(bag).message_counts
    assert counts == {bag_name(t): n for t, n in own.items() if n}
    assert counts['/vehicle_state'] == counts['/lateral_error'] > 1000


def _live_figures(bag: Path) -> np.ndarray:
    """Rows (t, e_y, heading error, departure, warm-up, p95 e_y, p95 heading, buzzer time) of
    the monitor's lateral errors, decoded by mcap_ros2 from the bag's own schemas."""
    rows = []
    with next(bag.glob('*.mcap')).open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, _c, _m, msg in reader.iter_decoded_messages(topics=['/lateral_error']):
            rows.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                         msg.lateral_error_m, msg.heading_error_rad, msg.lane_departure,
                         msg.warmup, msg.p95_lateral_error_m, msg.p95_heading_error_rad,
                         msg.buzzer_time_s))
    out = np.array(rows, dtype=float)
    return out[np.argsort(out[:, 0], kind='stable')]


def test_the_monitors_live_figures_follow_the_one_trial_summary(graph_run):
    """The monitor's warm-up flags, running buzzer time and p95 (refreshed every 250 samples)
    are core.trial_summary's of the samples so far, and its last buzzer time is the bag
    summary's."""
    _, outcomes = graph_run
    for o in outcomes:
        data = load_trial(o.bag_path)
        live = _live_figures(o.bag_path)
        t = live[:, 0]
        keep = counted_samples(t, data.stream('vehicle_state')['time_s'][0],
                               data.metadata.warmup_s)
        assert live[:, 4].astype(bool).tolist() == (~keep).tolist()
        assert 250 < np.count_nonzero(keep) < t.size
        tk, e, h, out = t[keep], live[keep, 1], live[keep, 2], live[keep, 3].astype(bool)
        assert out.tolist() == lane_departure(
            e, data.stream('lateral_error')['lane_width_m'][keep], 2.0).tolist()
        # time out of lane so far: each sample held until the next one arrived
        so_far = np.concatenate(([0.0], np.cumsum(np.diff(tk) * out[:-1])))
        assert_allclose(live[keep, 7], so_far, rtol=1e-9, atol=1e-12)
        for m in range(250, tk.size + 1, 250):
            assert live[keep, 5][m - 1] == pytest.approx(abs_percentile(e[:m]), rel=1e-12)
            assert live[keep, 6][m - 1] == pytest.approx(abs_percentile(h[:m]), rel=1e-12)
        summary = trial_summary(data, vehicle_width_m=2.0)
        assert live[-1, 7] == pytest.approx(summary['buzzer_time_s'], rel=1e-9, abs=1e-12)
        assert summary['duration_s'] == pytest.approx(tk[-1] - tk[0], rel=1e-12)


def test_full_rate_lock_step_records_every_tick(tmp_path):
    """With state_rate_hz = rate_hz, one state and one lateral error per 2 ms tick; the
    runner says how far the trial is every 10 % of it."""
    said: list[str] = []
    o = _run(tmp_path, 'full', said=said, state_rate_hz=500.0)[0]
    within = [line for line in said if line.startswith('  trial 0: ')]
    assert len(within) >= 5 and within[-1].endswith(' s wall'), said
    assert '(100 %)' in within[-1] or '(90 %)' in within[-1], within
    data = load_trial(o.bag_path)
    n_ticks = int(round(o.trial.duration_s / 0.002))
    assert data.stream('vehicle_state')['tick'].tolist() == list(range(n_ticks + 1))
    assert data.stream('lateral_error')['time_s'].size == n_ticks + 1


def test_same_seed_gives_identical_recorded_data(graph_run, tmp_path):
    """Lock-step accelerated runs are reproducible to the bit (design.md)."""
    _, first = graph_run
    second = _run(tmp_path, 'run2', trials=1)
    a, b = load_trial(first[0].bag_path), load_trial(second[0].bag_path)
    for topic in ('vehicle_state', 'steer_cmd', 'lateral_error', 'driver_internals'):
        for name, col in a.stream(topic).items():
            np.testing.assert_array_equal(col, b.stream(topic)[name], err_msg=f'{topic}.{name}')


def test_graph_matches_the_offline_simulation_of_the_same_seed(graph_run):
    """Through the graph and offline in the core, the same driver, road and noise agree.

    The node holds its steer for 25 ticks of 2 ms exactly as ``simulate_closed_loop`` with
    ``substeps=25``, draws its noise sample by sample from ``default_rng([seed, trial])``
    (``noise_scale='expected'``), and all values cross ROS as float64, so the agreement is
    to rounding. The last T_p of the trial is left out: the graph's road ends at LENGTH_M and
    is continued straight, the offline road continues randomly.
    """
    _, outcomes = graph_run
    o = outcomes[0]
    data = load_trial(o.bag_path)
    vdp, extra = virtual_driver_from_mapping(params_for(PARAMS / 'drivers' / 'typical.yaml'),
                                             source='typical')
    long_road = build_road(dataclasses.replace(o.trial.road, length_m=LENGTH_M + 200.0))
    sim = simulate_closed_loop(long_road, vdp, speed_mps=SPEED, duration_s=o.trial.duration_s,
                               rng=np.random.default_rng([extra['seed'], 0]), substeps=25,
                               noise_scale='expected', nms_coupling='held')
    n = int((o.trial.duration_s - vdp.driver.preview_time_s) / 0.05)
    steer = data.stream('steer_cmd')['steer_wheel_angle_rad'][:n]
    np.testing.assert_allclose(steer, sim.steer_wheel_angle_rad[:n], rtol=0, atol=1e-9)
    vs = data.stream('vehicle_state')
    sampled = {k: v[::5][:n] for k, v in vs.items()}     # 100 Hz recorded -> 20 Hz
    np.testing.assert_allclose(sampled['x_m'], sim.x_m[:n], rtol=0, atol=1e-8)
    np.testing.assert_allclose(sampled['yaw_rate_radps'], sim.yaw_rate_radps[:n], atol=1e-9)
    noise = data.stream('driver_internals')['noise_rad'][:n]
    np.testing.assert_allclose(noise, sim.noise_rad[:n], rtol=0, atol=1e-12)
    # online Appendix D at 100 Hz vs the exact projection at the samples
    e = data.stream('lateral_error')['lateral_error_m'][::5][:n]
    np.testing.assert_allclose(e, sim.lateral_error_m[:n], atol=2e-3)


def test_a_node_that_fails_at_start_fails_the_run_with_its_error(tmp_path):
    bad = tmp_path / 'bad_driver.yaml'
    bad.write_text('virtual_driver:\n  ros__parameters:\n    model: G_IX\n'
                   '    q_y: 0.1\n    q_theta: 5.0\n')
    session = load_session(_session(tmp_path, driver=str(bad)))
    runner = ExperimentRunner(session, tmp_path / 'out', domain_id=new_domain_id())
    with pytest.raises(DriverSimError, match=r"virtual_driver exited with code 2(.|\n)*"
                                             r"unknown driver model 'G_IX'"):
        runner.run()
    assert runner.processes is not None and runner.processes.nodes
    assert all(n.popen.poll() is not None for n in runner.processes.nodes), 'orphans left'


def test_a_node_killed_mid_trial_fails_the_run_and_leaves_no_process(tmp_path):
    """A crash during a trial (here SIGKILL of the monitor) fails the run with that node's
    name and exit code, and every other node is stopped."""
    import os
    import signal
    import threading
    import time

    session = load_session(_session(tmp_path))
    runner = ExperimentRunner(session, tmp_path / 'out', domain_id=new_domain_id())
    killed: list[int] = []

    def kill_monitor_when_driving() -> None:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            group = runner.processes
            bags = list((tmp_path / 'out').glob('test_graph/trial_*'))
            if group is not None and bags:
                for n in group.nodes:
                    if n.name == 'lateral_error_monitor' and n.popen.poll() is None:
                        os.kill(n.popen.pid, signal.SIGKILL)
                        killed.append(n.popen.pid)
                        return
            time.sleep(0.05)

    t = threading.Thread(target=kill_monitor_when_driving, daemon=True)
    t.start()
    with pytest.raises(DriverSimError, match=r'node lateral_error_monitor exited with code -9'):
        runner.run()
    t.join(timeout=5)
    assert killed
    assert all(n.popen.poll() is not None for n in runner.processes.nodes), 'orphans left'
