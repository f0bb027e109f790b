# SPDX-License-Identifier: Apache-2.0
"""The online identifier's core, without ROS: a real bag's messages fed in stamp order.

The bag is a ``driver-sim simulate``-style trial (G_I, q_y 0.05, q_theta 5, tau' 0.2 s,
coloured noise); its messages are decoded by rosbags and handed to `OnlineIdentifier` as
the node hands it rclpy messages. Fits run inline (a done future) or, for the merge rule,
behind a future the test completes when it wants: wall time is the test's.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.conventions import rad
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.errors import ConfigError
from driver_sim.io.bag import iter_raw, typestore
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.io.trial_data import load_trial
from driver_sim.offline.batch import fit_trial, make_jobs, run_job
from driver_sim.online.identifier import OnlineIdentifier, OnlineSpec, UpdateRequest, run_update

TRUTH = VirtualDriverParams(DriverParams('G_I', q_y=0.05, q_theta=5.0), loop_delay_s=0.2,
                            noise=NoiseParams(rms_rad=rad(2.0), colour='M'))
DURATION_S = 50.0


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    road = random_road(20.0 * (DURATION_S + 10.0), RandomRoadParams(cutoff_cycles_per_m=0.05),
                       rng=np.random.default_rng(7)).with_metadata(seed=7)
    sim = simulate_closed_loop(road, TRUTH, speed_mps=20.0, duration_s=DURATION_S,
                               rng=np.random.default_rng(107))
    return write_simulation_bag(sim, road, TRUTH, tmp_path_factory.mktemp('b') / 'trial',
                                metadata={'session': 'online', 'trial_index': 0})


def _messages(bag):
    """(topic, stamp, message) of the bag in stamp order, decoded by rosbags."""
    store = typestore()
    out = []
    for topic, msgtype, _t, raw in iter_raw(bag):
        msg = store.deserialize_cdr(raw, msgtype)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        out.append((topic.lstrip('/'), stamp, msg))
    return sorted(out, key=lambda m: m[1])


class _Inline:
    """submit() running each fit at once (a done future); keeps what it was asked."""

    def __init__(self) -> None:
        self.requests = []

    def __call__(self, request):
        self.requests.append(request)
        fut: cf.Future = cf.Future()
        fut.set_result(run_update(request))
        return fut


def _drive(bag, spec, submit, *, realtime=False, until_s=None, drop_steer_after_s=None,
           end=True):
    trial = load_trial(bag)
    wall = iter(range(10**9))         # the wall clock: one second per look
    ident = OnlineIdentifier(spec, submit, realtime=realtime, clock=lambda: float(next(wall)))
    ident.start_trial(trial.metadata)
    ident.on_road(trial.metadata.trial_index, trial.road)
    estimates = []
    last = None
    for topic, stamp, msg in _messages(bag):
        if topic not in ('vehicle_state', 'steer_cmd'):
            continue
        if until_s is not None and stamp > until_s:
            break
        if topic == 'steer_cmd' and drop_steer_after_s is not None \
                and stamp > drop_steer_after_s:
            continue
        ident.add(topic, stamp, msg, trial_index=0)
        estimates += ident.poll()
        last = stamp
    if end:
        ident.end_trial(last)
    for _ in range(100):
        if not (ident.busy or (end and not any(e.final for e in estimates))):
            break
        estimates += ident.poll()
    return ident, estimates


def test_updates_come_every_period_after_the_warm_up_and_the_last_equals_identify(bag):
    spec = OnlineSpec(models=('G_I',), update_period_s=10.0)
    _, estimates = _drive(bag, spec, _Inline())
    steps = [e for e in estimates if not e.final]
    final = [e for e in estimates if e.final]
    t0 = load_trial(bag).metadata.start_time_s
    # warm-up 10 s, then t = 20, 30, 40 s (the 50 s end is the final fit's)
    assert [round(e.stamp_s - t0, 6) for e in steps] == [20.0, 30.0, 40.0]
    assert [e.update for e in estimates] == [0, 1, 2, 3]
    assert len(final) == 1 and estimates[-1].final
    # the first (10 s of data) is too short to fit and says so; the others fit
    assert steps[0].flags == ('too_little_data',) and not steps[0].ok
    assert 'warm-up' in steps[0].message
    assert all(e.ok for e in steps[1:])
    # the final estimate is `driver-sim identify`'s fit of the same bag, to the digit
    [row] = run_job(make_jobs([bag], ['G_I'], [0.2], sweep=False)[0])
    assert row['status'] in ('ok', 'flagged'), row.get('message')
    assert final[0].parameters['q_y'] == row['q_y']
    assert final[0].parameters['q_theta'] == row['q_theta']
    assert final[0].xi_upsilon_deg == pytest.approx(row['xi_upsilon_deg'], abs=1e-12)
    assert final[0].samples == row['n_samples']
    # and near the truth: within three of its standard errors (40 s of a noisy driver)
    se = dict(zip(final[0].parameter_names, final[0].standard_errors, strict=True))
    assert abs(final[0].parameters['q_y'] - 0.05) < 3 * se['q_y']
    assert abs(final[0].parameters['q_theta'] - 5.0) < 3 * se['q_theta']


def test_an_estimate_depends_on_the_data_up_to_its_stamp_only_and_is_reproducible(bag):
    spec = OnlineSpec(update_period_s=10.0)
    _, full = _drive(bag, spec, _Inline())
    _, again = _drive(bag, spec, _Inline())
    assert [repr(dataclasses.replace(e, compute_s=0.0)) for e in full] == \
        [repr(dataclasses.replace(e, compute_s=0.0)) for e in again]
    # fed only up to 31 s, the 30 s update is the same as when the whole trial was fed
    t0 = load_trial(bag).metadata.start_time_s
    _, short = _drive(bag, spec, _Inline(), until_s=t0 + 31.0, end=False)
    at_30 = [e for e in short if round(e.stamp_s - t0, 6) == 30.0]
    ref = [e for e in full if round(e.stamp_s - t0, 6) == 30.0]
    assert at_30 and repr(dataclasses.replace(at_30[0], compute_s=0.0)) == \
        repr(dataclasses.replace(ref[0], compute_s=0.0))


def test_updates_are_warm_started_from_the_previous_estimate_and_the_final_is_cold(bag):
    submit = _Inline()
    _, estimates = _drive(bag, OnlineSpec(update_period_s=10.0), submit)
    reqs = submit.requests
    assert reqs[0].initial is None and reqs[1].initial is None   # nothing to start from
    assert reqs[2].initial == estimates[1].parameters            # 40 s starts at the 30 s fit
    assert reqs[-1].final and reqs[-1].initial is None           # as offline


def test_a_moving_window_fits_only_the_last_window_s(bag):
    t0 = load_trial(bag).metadata.start_time_s
    _, estimates = _drive(bag, OnlineSpec(update_period_s=10.0, window_s=20.0), _Inline())
    at_40 = [e for e in estimates if round(e.stamp_s - t0, 6) == 40.0][0]
    assert at_40.ok and at_40.data_start_s - t0 == pytest.approx(20.0, abs=0.051)


class _Held:
    """submit() whose futures finish only when the test says (a slow worker)."""

    def __init__(self) -> None:
        self.pending: list[tuple[object, cf.Future]] = []

    def __call__(self, request):
        fut: cf.Future = cf.Future()
        self.pending.append((request, fut))
        return fut

    def finish_all(self):
        for req, fut in self.pending:
            if not fut.done():
                fut.set_result(run_update(req))


def test_in_real_time_a_slow_fit_merges_the_updates_behind_it_never_a_backlog(bag):
    held = _Held()
    spec = OnlineSpec(models=('G_I',), update_period_s=10.0)
    ident, estimates = _drive(bag, spec, held, realtime=True, end=False)
    # the 20 s update is running the whole time; 30 s and 40 s came due behind it:
    # one request waits, carrying the one it replaced
    assert len(held.pending) == 1 and ident.waiting == 1
    assert ident.counts['merged'] == 1
    held.finish_all()
    estimates += ident.poll()
    held.finish_all()
    estimates += ident.poll()
    assert [e.merged_updates for e in estimates] == [0, 1]
    assert not ident.busy
    # accelerated: the same slow worker fits every update in order
    held2 = _Held()
    ident2, _ = _drive(bag, spec, held2, realtime=False, end=False)
    assert ident2.waiting == 2 and ident2.counts['merged'] == 0


def test_a_steer_source_gone_stale_is_fitted_up_to_its_last_steer_and_flagged(bag):
    t0 = load_trial(bag).metadata.start_time_s
    _, estimates = _drive(bag, OnlineSpec(update_period_s=10.0), _Inline(),
                          drop_steer_after_s=t0 + 35.0)
    at_40 = [e for e in estimates if round(e.stamp_s - t0, 6) == 40.0][0]
    assert 'steer_stale' in at_40.flags and at_40.ok
    final = estimates[-1]
    assert final.final and 'steer_stale' in final.flags


def test_a_fit_that_raises_or_a_dead_worker_gives_a_flagged_estimate(bag):
    def broken(request):
        fut: cf.Future = cf.Future()
        fut.set_exception(BrokenProcessPool("worker killed"))
        return fut

    ident, estimates = _drive(bag, OnlineSpec(update_period_s=10.0), broken)
    assert estimates and all(e.flags == ('worker_died',) and not e.ok for e in estimates)
    assert ident.counts['failed'] == len(estimates)
    # the wrong road (40 m of it; the trial drove 1 km): flagged with why, nothing raised
    trial = load_trial(bag)
    short_road = dataclasses.replace(trial, road=type(trial.road)(
        trial.road.s_m[:40], trial.road.heading_rad[:40], trial.road.width_m[:40]))
    est = run_update(UpdateRequest(short_road, OnlineSpec(), 'G_I', 0, True, 0.0))
    assert est.flags and est.message
    assert set(est.flags) & {'fit_failed', 'too_little_data', 'at_bound',
                             'xi_upsilon_over_25deg'}


def test_the_spec_names_what_is_wrong():
    with pytest.raises(ConfigError, match='unknown key.*update_perod_s.*update_period_s'):
        OnlineSpec.from_mapping({'update_perod_s': 5})
    with pytest.raises(ConfigError, match='G_IX'):
        OnlineSpec.from_mapping({'models': ['G_IX']})
    with pytest.raises(ConfigError, match='noise order'):
        OnlineSpec.from_mapping({'noise_order': '3'})
    with pytest.raises(ConfigError, match='update_period_s'):
        OnlineSpec.from_mapping({'update_period_s': 0})
    with pytest.raises(ConfigError, match='window_s'):
        OnlineSpec.from_mapping({'window_s': 5})
    spec = OnlineSpec.from_mapping({'models': 'G_I, G_IV', 'noise_order': '4/4'})
    assert spec.models == ('G_I', 'G_IV') and spec.noise_order == '4/4'
    assert OnlineSpec.from_mapping(None) == OnlineSpec()   # the defaults
    assert OnlineSpec().models == ('G_I',) and OnlineSpec().delay_s == 0.2
    assert OnlineSpec().noise_order == '2/2' and OnlineSpec().update_period_s == 10.0


def test_fit_trial_is_the_path_identify_runs(bag):
    """One path: run_job's row equals fit_trial on the loaded bag."""
    job = make_jobs([bag], ['G_I'], [0.2], sweep=False)[0]
    [row] = run_job(job)
    results, _, _ = fit_trial(load_trial(bag), job)
    assert results[0].parameters['q_y'] == row['q_y']


def test_the_road_may_come_before_the_start_event(bag):
    trial = load_trial(bag)
    ident = OnlineIdentifier(OnlineSpec(), _Inline(), realtime=False, clock=lambda: 0.0)
    ident.on_road(0, trial.road)           # latched: before the start event
    ident.start_trial(trial.metadata)
    out = []
    for topic, stamp, msg in _messages(bag):
        if topic in ('vehicle_state', 'steer_cmd'):
            ident.add(topic, stamp, msg, trial_index=0)
            out += ident.poll()
    assert len(out) == 3
