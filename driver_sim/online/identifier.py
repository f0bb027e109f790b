# SPDX-License-Identifier: Apache-2.0
"""Identify the driver while the trial runs (issue 13): buffering, scheduling, the worker.

No ROS here: the ``driver_identifier`` node feeds an `OnlineIdentifier` the messages it
receives and publishes the `Estimate` s it returns; tests drive it with plain objects and
a controllable clock.

The one identification path
    Every update fits the trial's arrays with ``offline.batch.fit_trial``, the function
    ``driver-sim identify`` runs on a bag: the messages received become arrays by
    ``io.trial_data.streams_from_rows``, the function ``load_trial`` gives a bag's messages
    to. The same preprocessing (section 5.1.2-5.1.3), prediction, noise model and Nelder-Mead
    search; only the data differ.

When updates happen
    Every ``update_period_s`` of trial time after the warm-up (``t = warmup + k P``), once
    the vehicle states *and* the accepted steer have reached that instant. Each update is
    a function of the data stamped up to its instant only (``snapshot``), so an accelerated
    run with the same seed gives the same estimates. An update is warm-started from the
    model's previous estimate of the trial; the final one (the whole trial, when the
    vehicle's last state arrives) is cold-started with the offline defaults, so it equals
    ``driver-sim identify`` of the bag.

One fit at a time, never a backlog
    Fits run in a worker (`run_update`, a process pool of one in the node), one at a time
    in order. Accelerated: every update is fitted (the data are complete whatever the wall
    time). Real time: a due update replaces one of the same model still waiting, and the
    newer carries ``merged_updates``: at most one request per model ever waits.

Bad input never stops the trial: too little data yet, a steer source gone stale, a road the
preview runs off or a failed fit give an estimate with NaN values, a flag and a message.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.errors import ConfigError, DriverSimError
from driver_sim.io.node_schema import DRIVER_IDENTIFIER as _DEFAULTS

__all__ = ['ONLINE_FLAGS', 'Estimate', 'OnlineIdentifier', 'OnlineSpec', 'UpdateRequest',
           'load_estimates', 'replay_bag', 'run_update', 'worker_init']

#: Flags an online estimate may carry besides `identification.FIT_FLAGS`.
ONLINE_FLAGS = {
    'too_little_data': 'not yet enough data after the warm-up for a fit',
    'steer_stale': 'the accepted steer had not reached the update instant; fitted up to the '
                   'last steer received',
    'fit_failed': 'the fit raised an error (see the message)',
    'worker_died': 'the worker process died during the fit',
}

#: Wall time [s] the final update waits, after the vehicle's last state, for the last steer.
FINAL_STEER_WAIT_S = 2.0
#: Trial time [s] the vehicle may run past an update instant without the steer reaching it
#: before the update runs on what there is (flagged ``steer_stale``).
STALE_STEER_S = 1.0
_TOPICS = ('vehicle_state', 'steer_cmd')


@dataclass(frozen=True)
class OnlineSpec:
    """A session's ``online_identification:`` section (the defaults: the node's
    parameters, `io.node_schema.DRIVER_IDENTIFIER`).

    Attributes
    ----------
    models : tuple of str
        Models fitted at each update (``G_I`` ... ``G_VIII``).
    delay_s : float
        tau' [s], fixed (whole steps of T).
    noise_order : str
        ``nc/na`` (the thesis's [2/2]), ``aic``, ``bic`` or ``white``, as ``identify``.
    max_iterations : int
        Model/noise iterations of each fit (chapter 5: 10).
    update_period_s : float
        Trial time between updates [s].
    window_s : float
        Fit only the last `window_s` seconds (0: everything after the warm-up).
    """

    models: tuple[str, ...] = tuple(_DEFAULTS['models'].default.split(','))
    delay_s: float = _DEFAULTS['delay_s'].default
    noise_order: str = _DEFAULTS['noise_order'].default
    max_iterations: int = _DEFAULTS['max_iterations'].default
    update_period_s: float = _DEFAULTS['update_period_s'].default
    window_s: float = _DEFAULTS['window_s'].default

    def __post_init__(self) -> None:
        from driver_sim.core.driver_model import get_driver_model
        from driver_sim.offline.batch import parse_noise_order

        if isinstance(self.models, str) or not self.models:
            raise ConfigError(f'online_identification models must be a list of model names '
                              f'(e.g. [G_I, G_IV]), got {self.models!r}')
        object.__setattr__(self, 'models', tuple(get_driver_model(str(m)).name
                                                 for m in self.models))
        object.__setattr__(self, 'noise_order', parse_noise_order(self.noise_order))
        for name, low in (('delay_s', 0.0), ('update_period_s', 1.0), ('window_s', 0.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < low:
                raise ConfigError(f'online_identification {name} must be a number >= {low:g} '
                                  f'[s], got {v!r}')
            object.__setattr__(self, name, float(v))
        if 0.0 < self.window_s < 20.0:
            raise ConfigError(f'online_identification window_s must be 0 (all the data) or '
                              f'at least 20 s (a fit needs ~15 s), got {self.window_s:g}')
        it = self.max_iterations
        if isinstance(it, bool) or not isinstance(it, int) or it < 1:
            raise ConfigError(f'online_identification max_iterations must be an integer >= 1, '
                              f'got {it!r}')

    @classmethod
    def from_mapping(cls, doc: Any, where: str = 'online_identification') -> OnlineSpec:
        """From a session's mapping; ConfigError naming an unknown key or bad value."""
        if doc is None or doc is True:
            return cls()
        if not isinstance(doc, Mapping):
            raise ConfigError(f'{where} must be a mapping of '
                              f'{", ".join(f.name for f in dataclasses.fields(cls))}, got '
                              f'{doc!r}')
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(doc) - set(names))
        if unknown:
            raise ConfigError(f'{where}: unknown key(s) {", ".join(map(str, unknown))}; valid '
                              f'keys: {", ".join(names)}')
        values = dict(doc)
        if isinstance(values.get('models'), str):      # 'G_I, G_IV' (a node parameter)
            values['models'] = tuple(m.strip() for m in values['models'].split(',') if m.strip())
        try:
            return cls(**values)
        except ConfigError as err:
            raise ConfigError(f'{where}: {err}') from None

    def to_dict(self) -> dict[str, Any]:
        """Plain values (node parameters, trial metadata)."""
        return {**dataclasses.asdict(self), 'models': list(self.models)}

    def job(self, model: str) -> Any:
        """The ``offline.batch.FitJob`` of `model`: the options ``identify`` would use."""
        from driver_sim.offline.batch import FitJob

        return FitJob('', model, (self.delay_s,), noise_order=self.noise_order,
                      max_iterations=self.max_iterations)


@dataclass(frozen=True)
class Estimate:
    """One online fit: what ``driver_estimate`` carries (see ``DriverEstimate.msg``)."""

    trial_index: int
    model: str
    update: int
    final: bool
    stamp_s: float
    parameter_names: tuple[str, ...] = ()
    values: tuple[float, ...] = ()
    standard_errors: tuple[float, ...] = ()
    delay_s: float = float('nan')
    noise_order: tuple[int, int] = (0, 0)
    xi_upsilon_deg: float = float('nan')
    xi_eps_deg: float = float('nan')
    vaf_percent: float = float('nan')
    samples: int = 0
    iterations: int = 0
    flags: tuple[str, ...] = ()
    message: str = ''
    compute_s: float = 0.0
    data_start_s: float = float('nan')
    merged_updates: int = 0

    @classmethod
    def from_message(cls, msg: Any) -> Estimate:
        """The estimate of a ``DriverEstimate`` message (rclpy's, or rosbags' from a bag)."""
        st = msg.header.stamp
        return cls(
            trial_index=int(msg.trial_index), model=str(msg.model), update=int(msg.update),
            final=bool(msg.final), stamp_s=st.sec + st.nanosec * 1e-9,
            parameter_names=tuple(str(n) for n in msg.parameter_names),
            values=tuple(float(v) for v in msg.values),
            standard_errors=tuple(float(v) for v in msg.standard_errors),
            delay_s=float(msg.delay_s), noise_order=(int(msg.noise_nc), int(msg.noise_na)),
            xi_upsilon_deg=float(msg.xi_upsilon_deg), xi_eps_deg=float(msg.xi_eps_deg),
            vaf_percent=float(msg.vaf_percent), samples=int(msg.samples),
            iterations=int(msg.iterations), flags=tuple(str(f) for f in msg.flags),
            message=str(msg.message), compute_s=float(msg.compute_s),
            data_start_s=float(msg.data_start_s), merged_updates=int(msg.merged_updates))

    @property
    def ok(self) -> bool:
        """Values to show (the fit ran, whatever its flags)."""
        return bool(self.values) and all(math.isfinite(v) for v in self.values)

    @property
    def parameters(self) -> dict[str, float]:
        """name -> value."""
        return dict(zip(self.parameter_names, self.values, strict=True))


@dataclass(frozen=True)
class UpdateRequest:
    """One fit for the worker: a snapshot of the trial and how to fit it."""

    trial: Any                  # io.trial_data.TrialData
    spec: OnlineSpec
    model: str
    update: int
    final: bool
    stamp_s: float
    skip_s: float | None = None
    initial: dict[str, float] | None = None
    merged_updates: int = 0
    extra_flags: tuple[str, ...] = ()


def worker_init(nice: int = 0) -> None:
    """Initialiser of a fit worker process: one BLAS thread, `nice` added to its
    niceness (real time: the vehicle's loop comes first)."""
    from driver_sim.offline.batch import SINGLE_THREAD_ENV

    os.environ.update(SINGLE_THREAD_ENV)
    if nice:
        os.nice(nice)


def run_update(request: UpdateRequest) -> Estimate:
    """Fit one request (in the worker process); never raises for bad data."""
    from driver_sim.offline.batch import fit_trial

    started = time.perf_counter()
    base = {'trial_index': request.trial.metadata.trial_index, 'model': request.model,
            'update': request.update, 'final': request.final, 'stamp_s': request.stamp_s,
            'merged_updates': request.merged_updates}
    try:
        results, data, _ = fit_trial(request.trial, request.spec.job(request.model),
                                     skip_s=request.skip_s, initial=request.initial)
    except ConfigError as err:
        text = str(err)
        flag = 'too_little_data' if ('remain after' in text or 'the fit needs' in text) \
            else 'fit_failed'
        return Estimate(**base, flags=(flag, *request.extra_flags), message=text,
                        compute_s=time.perf_counter() - started)
    except (DriverSimError, ValueError, np.linalg.LinAlgError) as err:
        return Estimate(**base, flags=('fit_failed', *request.extra_flags),
                        message=f'{type(err).__name__}: {err}',
                        compute_s=time.perf_counter() - started)
    r = results[0]
    names = tuple(r.parameters)
    return Estimate(
        **base, parameter_names=names, values=tuple(float(r.parameters[n]) for n in names),
        standard_errors=tuple(float(r.standard_errors.get(n, float('nan'))) for n in names),
        delay_s=float(r.delay_s), noise_order=tuple(int(v) for v in r.noise_model.order),
        xi_upsilon_deg=float(r.xi_upsilon_deg), xi_eps_deg=float(r.xi_eps_deg),
        vaf_percent=float(r.vaf_percent), samples=int(r.n_samples),
        iterations=int(r.iterations), flags=(*r.flags, *request.extra_flags),
        message=r.message, compute_s=time.perf_counter() - started,
        data_start_s=float(data.metadata.get('t0_s', float('nan'))))


@dataclass
class _Trial:
    info: Any                                   # TrialInfo
    road: Any = None                            # core Road
    rows: dict[str, list[tuple[float, Any]]] = field(
        default_factory=lambda: {t: [] for t in _TOPICS})
    t0_s: float | None = None                   # the first vehicle state (as offline)
    next_update: int = 1                        # k of the next t = t0 + warmup + k P
    final_stamp_s: float | None = None
    final_wall_s: float | None = None
    final_queued: bool = False
    last: dict[str, Estimate] = field(default_factory=dict)


class OnlineIdentifier:
    """Buffer one trial at a time, decide when to fit, hand fits to `submit`.

    Parameters
    ----------
    spec : OnlineSpec
        What to fit and how often.
    submit : callable
        ``submit(request) -> future`` (a ``concurrent.futures`` future, or anything with
        ``done()`` and ``result()``); the node gives a one-process pool's ``submit`` of
        `run_update`. At most one is outstanding.
    realtime : bool
        Merge updates a busy worker could not start in time (else fit every one).
    clock : callable
        Wall time [s] (`time.monotonic`); tests drive it.
    """

    def __init__(self, spec: OnlineSpec, submit: Callable[[UpdateRequest], Any], *,
                 realtime: bool, clock: Callable[[], float] = time.monotonic) -> None:
        from driver_sim.io.trial_data import compact_row

        self.spec, self._submit, self.realtime, self._clock = spec, submit, realtime, clock
        self._compact = compact_row     # a buffer keeps the fields, not the messages
        self._trial: _Trial | None = None
        self._road: tuple[int, Any] | None = None       # the newest road, by trial index
        self._queue: deque[UpdateRequest] = deque()
        self._running: tuple[UpdateRequest, Any] | None = None
        self.counts = {'updates': 0, 'merged': 0, 'flagged': 0, 'failed': 0}
        self.last_compute_s = 0.0

    # -- input ------------------------------------------------------------------------
    def start_trial(self, info: Any) -> None:
        """A new trial (its start event): forget the previous one's data."""
        road = self._road[1] if self._road and self._road[0] == info.trial_index else None
        self._trial = _Trial(info, road)
        self._queue = deque(r for r in self._queue if r.final)   # an old trial's finals run

    def on_road(self, trial_index: int, road: Any) -> None:
        """The trial's road (latched: it may come before or after the start event)."""
        self._road = (trial_index, road)
        if self._trial is not None and self._trial.info.trial_index == trial_index:
            self._trial.road = road

    def add(self, topic: str, stamp_s: float, msg: Any, *, trial_index: int | None = None,
            ) -> None:
        """A message of the running trial (`topic`: vehicle_state or steer_cmd; a message
        without a trial index, the steer, belongs to the current trial)."""
        tr = self._trial
        if tr is None or tr.final_queued or (trial_index is not None
                                             and trial_index != tr.info.trial_index):
            return
        tr.rows[topic].append((stamp_s, self._compact(topic, msg)))
        if topic == 'vehicle_state' and tr.t0_s is None:
            tr.t0_s = stamp_s
        if topic == 'vehicle_state' and getattr(msg, 'trial_done', False):
            self.end_trial(stamp_s)

    def end_trial(self, stamp_s: float | None = None) -> None:
        """The trial's data end at `stamp_s` (the vehicle's last state; default the last
        one received): the final fit runs once the last steer is in (or
        `FINAL_STEER_WAIT_S` of wall time later). Once per trial; without data, nothing."""
        tr = self._trial
        if stamp_s is None:
            stamp_s = self._latest('vehicle_state')
        if tr is not None and tr.final_stamp_s is None and math.isfinite(stamp_s):
            tr.final_stamp_s, tr.final_wall_s = stamp_s, self._clock()

    # -- scheduling ---------------------------------------------------------------------
    def _latest(self, topic: str) -> float:
        rows = self._trial.rows[topic] if self._trial else []
        return rows[-1][0] if rows else -math.inf

    def _due_instant(self) -> float:
        tr = self._trial
        assert tr is not None and tr.t0_s is not None
        return tr.t0_s + tr.info.warmup_s + tr.next_update * self.spec.update_period_s

    def poll(self) -> list[Estimate]:
        """Queue what is due, start the next fit, return the fits finished since the last
        call (in the order they were asked for)."""
        done: list[Estimate] = []
        if self._running is not None and self._running[1].done():
            done.append(self._finish(*self._running))
            self._running = None
        self._schedule()
        if self._running is None and self._queue:
            req = self._warm(self._queue.popleft())
            self._running = (req, self._submit(req))
        return done

    def _schedule(self) -> None:
        tr = self._trial
        if tr is None or tr.road is None or tr.final_queued or tr.t0_s is None:
            return
        half = 0.5 * (tr.info.driver_period_s or 0.05)
        while True:
            t_u = self._due_instant()
            if tr.final_stamp_s is not None and t_u >= tr.final_stamp_s - half:
                break                        # the final fit covers it
            if self._latest('vehicle_state') < t_u - 1e-9:
                break
            stale = self._latest('steer_cmd') < t_u - half
            if stale and self._latest('vehicle_state') < t_u + STALE_STEER_S:
                break                        # the steer at t_u may still come
            self._enqueue(t_u, final=False, stale=stale)
            tr.next_update += 1
        if tr.final_stamp_s is not None:
            # the last steer answers the last driver instant before the final state
            stale = self._latest('steer_cmd') < tr.final_stamp_s - 2 * half - 1e-6
            waited = self._clock() - (tr.final_wall_s or 0.0)
            if not stale or waited > FINAL_STEER_WAIT_S:
                self._enqueue(tr.final_stamp_s, final=True, stale=stale)
                tr.final_queued = True

    def _enqueue(self, t_u: float, *, final: bool, stale: bool) -> None:
        tr = self._trial
        assert tr is not None
        snap = self._snapshot(None if final else t_u)
        info = tr.info
        skip = None
        if self.spec.window_s > 0.0 and not final:
            assert tr.t0_s is not None
            skip = max(info.warmup_s, t_u - tr.t0_s - self.spec.window_s)
        for model in self.spec.models:
            merged = 0
            if self.realtime and not final:
                old = [r for r in self._queue if r.model == model and not r.final]
                for r in old:
                    self._queue.remove(r)
                    merged += 1 + r.merged_updates
                self.counts['merged'] += len(old)
            self._queue.append(UpdateRequest(
                trial=snap, spec=self.spec, model=model,
                update=tr.next_update - 1,
                final=final, stamp_s=t_u, skip_s=skip, merged_updates=merged,
                extra_flags=('steer_stale',) if stale else ()))

    def _snapshot(self, until_s: float | None) -> Any:
        """The trial's data stamped up to `until_s` (all of it if None) as TrialData."""
        from driver_sim.io.trial_data import TrialData, streams_from_rows

        tr = self._trial
        assert tr is not None
        rows = {t: (r if until_s is None else [x for x in r if x[0] <= until_s + 1e-9])
                for t, r in tr.rows.items()}
        return TrialData(Path(f'online:trial_{tr.info.trial_index:02d}'), tr.info, tr.road,
                         streams_from_rows(rows), {t: len(r) for t, r in rows.items()})

    def _warm(self, req: UpdateRequest) -> UpdateRequest:
        """Warm-start a non-final update from the model's previous estimate of the trial."""
        tr = self._trial
        if req.final or tr is None or req.trial.metadata.trial_index != tr.info.trial_index:
            return req
        prev = tr.last.get(req.model)
        if prev is None or not prev.ok:
            return req
        return dataclasses.replace(req, initial=prev.parameters)

    def _finish(self, req: UpdateRequest, future: Any) -> Estimate:
        try:
            est: Estimate = future.result()
        except Exception as err:    # the worker died (BrokenProcessPool) or a bug in it
            est = Estimate(trial_index=req.trial.metadata.trial_index, model=req.model,
                           update=req.update, final=req.final, stamp_s=req.stamp_s,
                           flags=('worker_died',), message=f'{type(err).__name__}: {err}',
                           merged_updates=req.merged_updates)
        self.counts['updates'] += 1
        self.counts['flagged'] += bool(est.flags)
        self.counts['failed'] += not est.ok
        self.last_compute_s = est.compute_s
        tr = self._trial
        if tr is not None and est.trial_index == tr.info.trial_index and est.ok:
            tr.last[est.model] = est
        return est

    # -- state ------------------------------------------------------------------------
    @property
    def busy(self) -> bool:
        """A fit is running or waiting."""
        return self._running is not None or bool(self._queue)

    @property
    def waiting(self) -> int:
        """Requests waiting for the worker."""
        return len(self._queue)

    def status(self) -> dict[str, Any]:
        """Counts for /diagnostics."""
        tr = self._trial
        return {**self.counts, 'waiting': self.waiting, 'running': self._running is not None,
                'last_compute_s': round(self.last_compute_s, 4),
                'trial': -1 if tr is None else tr.info.trial_index,
                'vehicle_states': 0 if tr is None else len(tr.rows['vehicle_state']),
                'steer_cmds': 0 if tr is None else len(tr.rows['steer_cmd'])}


def load_estimates(path: str | Path) -> list[Estimate]:
    """The ``driver_estimate`` s a trial's bag recorded, in stamp order (no ROS: rosbags).

    Raises
    ------
    BagFormatError
        If the bag cannot be read (as ``io.trial_data.load_trial``).
    """
    from driver_sim.io.trial_data import iter_messages

    out = [Estimate.from_message(msg)
           for _, _, msg in iter_messages(path, {'driver_estimate'})]
    return sorted(out, key=lambda e: (e.stamp_s, e.final, e.model))


def replay_bag(path: str | Path, spec: OnlineSpec | None = None) -> list[Estimate]:
    """The estimates the online identifier would have published for a recorded trial: the
    bag's vehicle states and steer fed in stamp order, each fit run at once in this process
    (the node runs the same `OnlineIdentifier` with a worker process). No ROS.

    Raises
    ------
    BagFormatError
        If the bag cannot be read.
    """
    import concurrent.futures as cf

    from driver_sim.io.trial_data import iter_messages, load_trial

    def submit(request: UpdateRequest) -> cf.Future[Estimate]:
        fut: cf.Future[Estimate] = cf.Future()
        fut.set_result(run_update(request))
        return fut

    trial = load_trial(path)
    msgs = sorted(((stamp, topic, msg) for topic, stamp, msg in
                   iter_messages(path, set(_TOPICS))), key=lambda m: m[0])
    ident = OnlineIdentifier(spec or OnlineSpec(), submit, realtime=False)
    ident.start_trial(trial.metadata)
    ident.on_road(trial.metadata.trial_index, trial.road)
    out: list[Estimate] = []
    for stamp, topic, msg in msgs:
        ident.add(topic, stamp, msg, trial_index=trial.metadata.trial_index
                  if topic == 'vehicle_state' else None)
        out += ident.poll()
    states = [m[0] for m in msgs if m[1] == 'vehicle_state']
    if not states or trial.road is None:
        return out                  # nothing to fit (load_trial/identify say why)
    ident.end_trial(max(states))
    while ident.busy or not any(e.final for e in out):   # the final waits <= 2 s for steer
        out += ident.poll()
    return out

