# SPDX-License-Identifier: Apache-2.0
"""Batches of identifications: bags x models x delays, in processes or on a Dask cluster.

A *job* is one bag and one model, with one fixed delay, a delay search, or a list of delays
swept (the section 5.2 study: fits at several delays of one trial share its data and its
cost window). Each worker reads its bag once. Results go to the store as each job
finishes, so an interrupted batch resumes where it stopped, and a failing bag or a crashed
worker costs only its own job (an ``error`` row), never other results.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing
import os
import time
import traceback
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from driver_sim.errors import ConfigError, DriverSimError
from driver_sim.io.bag_paths import storage_files
from driver_sim.io.results_store import ResultsStore, fit_row
from driver_sim.provenance import software_version
from driver_sim.trial_info import TrialInfo

__all__ = ['BatchSummary', 'FitJob', 'bag_fingerprint', 'fit_trial', 'make_jobs',
           'parse_noise_order', 'run_batch', 'run_job', 'split_free_speed']

#: Environment for worker processes: one BLAS thread each (the fits are small products).
SINGLE_THREAD_ENV = {'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1',
                     'MKL_NUM_THREADS': '1', 'NUMEXPR_NUM_THREADS': '1'}


@dataclass(frozen=True)
class FitJob:
    """One bag, one model, the delays to fit.

    Attributes
    ----------
    bag : str
        Bag directory.
    model : str
        ``G_I`` ... ``G_VIII``.
    delays_s : tuple of float
        One delay (fixed), or several (swept, or searched when `search` is True).
    search : bool
        Choose the delay among `delays_s` by shifting, for every evaluated point (eq. 4.17).
    noise_order : str
        ``'2/2'``-style order, ``'aic'``/``'bic'``, or ``'white'`` (H' = 1).
    max_iterations : int
        Iterations of model selection and noise fitting (thesis: 10 in chapter 5).
    fingerprint : str
        `bag_fingerprint` of the bag (the job's identity, with the options).
    allow_applied_steer : bool
        Fit the vehicle's applied angle when the bag has no ``steer_cmd`` (flagged).
    """

    bag: str
    model: str
    delays_s: tuple[float, ...]
    search: bool = False
    noise_order: str = '2/2'
    max_iterations: int = 10
    fingerprint: str = field(default='', compare=False)
    allow_applied_steer: bool = False

    @property
    def mode(self) -> str:
        """fixed | sweep | search."""
        if self.search:
            return 'search'
        return 'fixed' if len(self.delays_s) == 1 else 'sweep'

    def keys(self) -> list[str]:
        """The store job_key of each row this job writes."""
        base = [self.fingerprint or self.bag, self.model, self.noise_order,
                str(self.max_iterations), self.mode]
        if self.allow_applied_steer:    # may fit another signal: another result
            base.append('applied_steer')
        if self.mode == 'sweep':
            return [_key(*base, f'{d:.4f}') for d in self.delays_s]
        return [_key(*base, ','.join(f'{d:.4f}' for d in self.delays_s))]


def _key(*parts: str) -> str:
    return hashlib.sha256('|'.join(parts).encode()).hexdigest()[:32]


def bag_fingerprint(bag: Path) -> str:
    """Content hash of a bag: sha256 over each storage file's name and every byte.

    Two bags share a fingerprint only if their storage files are byte-identical, so a
    re-recorded trial is never mistaken for one already fitted (``bench/identify.py``
    measures the cost: hashing runs at disk/memory speed, ~1 ms per MB here).
    """
    h = hashlib.sha256()
    for f in storage_files(bag):
        h.update(f'{f.name}:{f.stat().st_size}'.encode())
        with f.open('rb') as fh:
            h.update(hashlib.file_digest(fh, 'sha256').digest())
    return h.hexdigest()[:32]


def split_free_speed(bags: Iterable[Path]) -> tuple[list[Path], list[Path]]:
    """(fixed-speed bags, free-speed bags): a free-speed trial (``speed_mps`` 0 in its
    metadata, e.g. track 16 of a Table 5.1 session) has no single U to identify a driver
    at; it belongs to ``driver-sim speed-choice``. Bags whose metadata cannot be read stay
    with the first list, so that they become error rows naming the problem."""
    from driver_sim.io.bag import read_bag_metadata

    fixed, free = [], []
    for bag in bags:
        try:
            info = read_bag_metadata(bag).trial
        except (DriverSimError, ValueError):
            info = None
        (free if info is not None and info.speed_mps <= 0.0 else fixed).append(bag)
    return fixed, free


def parse_delays(text: str) -> tuple[float, ...]:
    """``'0.2'``, ``'0.1,0.2'`` or ``'0.05:0.3:0.05'`` (start:stop:step, stop included)."""
    try:
        if ':' in text:
            start, stop, step = (float(v) for v in text.split(':'))
            n = int(round((stop - start) / step)) + 1
            return tuple(round(start + i * step, 10) for i in range(n))
        return tuple(float(v) for v in text.split(','))
    except ValueError:
        raise ConfigError(f'cannot read delays {text!r}; write 0.2, 0.1,0.2 or '
                          '0.05:0.3:0.05') from None


def parse_noise_order(text: str) -> str:
    """Check a noise-model option: ``nc/na`` (e.g. ``2/2``: H' = C/A of orders nc, na),
    ``aic``/``bic`` (the order chosen by that criterion) or ``white`` (H' = 1).

    Returns the normalised text; ConfigError naming the valid forms otherwise (``3`` was
    once accepted and turned every job into an error row).
    """
    t = str(text).strip().lower()
    if t in ('aic', 'bic', 'white'):
        return t
    nc, slash, na = t.partition('/')
    if slash and nc.isdigit() and na.isdigit():
        return f'{int(nc)}/{int(na)}'
    raise ConfigError(f'noise order {text!r} is not nc/na (e.g. 2/2, 4/4), aic, bic or white')


def make_jobs(bags: Sequence[Path], models: Sequence[str], delays_s: Sequence[float], *,
              sweep: bool, search: bool = False, noise_order: str = '2/2',
              max_iterations: int = 10, allow_applied_steer: bool = False) -> list[FitJob]:
    """Jobs for every bag and model; each bag is fingerprinted once."""
    noise_order = parse_noise_order(noise_order)
    jobs = []
    for bag in bags:
        common = {'noise_order': noise_order, 'max_iterations': max_iterations,
                  'fingerprint': bag_fingerprint(bag),
                  'allow_applied_steer': allow_applied_steer}
        for model in models:
            if sweep or search:
                jobs.append(FitJob(str(bag), model, tuple(delays_s), search=search, **common))
            else:
                jobs.extend(FitJob(str(bag), model, (d,), **common) for d in delays_s)
    return jobs


def _bag_columns(info: TrialInfo | None, job: FitJob) -> dict[str, Any]:
    columns: dict[str, Any] = {'bag_path': job.bag, 'bag_fingerprint': job.fingerprint}
    if info is None:      # the bag could not be read
        return {**columns, **dict.fromkeys(('session', 'subject', 'track', 'trial_index',
                                            'speed_mps', 'width_m', 'road_seed', 'steering',
                                            'truth_json'))}
    truth = info.driver.get('truth')
    return {**columns, 'session': info.session, 'subject': info.subject,
            'track': info.track, 'trial_index': info.trial_index,
            'speed_mps': info.speed_mps, 'width_m': info.width_m,
            'road_seed': info.road_seed, 'steering': info.steering,
            'truth_json': json.dumps(truth) if truth else None}


def noise_order_changes(noise_order: str) -> dict[str, Any]:
    """FitOptions fields of a checked `parse_noise_order` text (``identify`` and
    ``validate`` both take ``--noise-order``)."""
    if noise_order == 'white':
        return {'noise_model': 'white', 'max_iterations': 1}
    if '/' in noise_order:
        nc, na = noise_order.split('/')
        return {'noise_order': (int(nc), int(na))}
    return {'noise_order': noise_order}


def _options(job: FitJob, initial: dict[str, float] | None = None) -> Any:
    from driver_sim.identification import FitOptions

    changes: dict[str, Any] = {'max_iterations': job.max_iterations,
                               **noise_order_changes(job.noise_order)}
    if initial:                # a warm start (FitOptions fills in the other defaults)
        changes['initial'] = dict(initial)
    return FitOptions(**changes)


def fit_trial(trial: Any, job: FitJob, *, skip_s: float | None = None,
              initial: dict[str, float] | None = None,
              data: Any = None) -> tuple[list[Any], Any, Any]:
    """Fit `job`'s model to a trial's arrays: the one identification path.

    ``driver-sim identify`` (`run_job`, a bag read by ``io.trial_data.load_trial``) and the
    online identifier (``driver_sim.online``, the messages it received) both call this, so
    the same data give the same estimate.

    Parameters
    ----------
    trial : io.trial_data.TrialData
        The trial's streams, road and metadata.
    job : FitJob
        Model, delays and options (its ``bag`` is not read).
    skip_s : float, optional
        Leading data to leave out [s] (default the trial's warm-up; a moving window gives
        more).
    initial : dict, optional
        Start the search here instead of the options' defaults (a warm start).
    data : identification.IdentificationData, optional
        The trial already prepared by ``identification_data_from_trial(trial, skip_s=...,
        allow_applied_steer=job.allow_applied_steer)`` (`run_job` keeps the last ones of a
        worker, so the models of one bag prepare it once).

    Returns
    -------
    (results, data, options)
        The FitResults (one per delay of a sweep), the IdentificationData fitted and the
        FitOptions used.
    """
    from driver_sim.analysis.trial_identification import identification_data_from_trial
    from driver_sim.identification import fit_delay_sweep, fit_driver_model

    if data is None:
        data = identification_data_from_trial(trial, skip_s=skip_s,
                                              allow_applied_steer=job.allow_applied_steer)
    options = _options(job, initial)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')   # doubtful fits are flagged in the results
        if job.mode == 'sweep':
            results = list(fit_delay_sweep(data, job.model, job.delays_s, options=options))
        elif job.mode == 'search':
            results = [fit_driver_model(data, job.model, delay_candidates_s=job.delays_s,
                                        options=options)]
        else:
            results = [fit_driver_model(data, job.model, delay_s=job.delays_s[0],
                                        options=options)]
    return results, data, options


#: Bags a worker keeps read and prepared (`_kept_bag`): the jobs of one bag (one per model)
#: are submitted together, so with a few workers each sees a bag several times in a row.
PREPARED_TRIALS_KEPT = 2


@dataclass
class _KeptBag:
    trial: Any                  # io.trial_data.TrialData
    data: Any = None            # its IdentificationData, once prepared


_KEPT: OrderedDict[tuple[str, bool], _KeptBag] = OrderedDict()


def _kept_bag(job: FitJob) -> _KeptBag:
    """The job's bag, read once per worker for its last `PREPARED_TRIALS_KEPT` bags, with
    its prepared data once `run_job` has made it. Reading a Table 5.1 bag and preparing it
    (filter, resample, preview offsets) takes ~0.8 s here, against ~1.3 s for a model's
    six-delay sweep. The key is the bag's content hash, so a re-recorded bag is read again;
    a job without one is never kept."""
    from driver_sim.io.trial_data import load_trial

    key = (job.fingerprint, job.allow_applied_steer)
    if job.fingerprint and key in _KEPT:
        _KEPT.move_to_end(key)
        return _KEPT[key]
    kept = _KeptBag(load_trial(job.bag))
    if job.fingerprint:
        _KEPT[key] = kept
        while len(_KEPT) > PREPARED_TRIALS_KEPT:
            _KEPT.popitem(last=False)
    return kept


def run_job(job: FitJob) -> list[dict[str, Any]]:
    """Run one job in this process; returns its store rows (an error row on failure)."""
    from driver_sim.analysis.trial_identification import identification_data_from_trial

    for k, v in SINGLE_THREAD_ENV.items():
        os.environ.setdefault(k, v)
    keys = job.keys()
    meta: TrialInfo | None = None
    try:
        kept = _kept_bag(job)
        meta = kept.trial.metadata          # named in the error rows from here on
        if kept.data is None:
            kept.data = identification_data_from_trial(
                kept.trial, allow_applied_steer=job.allow_applied_steer)
        results, data, options = fit_trial(kept.trial, job, data=kept.data)
        software = software_version()
        opts = asdict(options) if hasattr(options, '__dataclass_fields__') else {}
        # the cost window of a sweep or search starts after the longest delay (compare and
        # the report's histories score a stored fit over the same window)
        opts['window_delay_s'] = max(job.delays_s)
        rows = [fit_row(r, job_key=k, bag=_bag_columns(meta, job), delay_mode=job.mode,
                        noise_order=job.noise_order, options=opts, software=software)
                for k, r in zip(keys, results)]
        if data.metadata.get('steer_source') == 'applied':   # not the driver's own command
            for row in rows:
                row['flags'] = ','.join(f for f in (row['flags'], 'applied_steer') if f)
                row['status'] = 'flagged'
        return rows
    except (DriverSimError, OSError, ValueError) as err:
        return error_rows(job, f'{type(err).__name__}: {err}', meta)
    except Exception as err:   # a bug must not stop the batch; keep the traceback
        return error_rows(job, f'{type(err).__name__}: {err}\n{traceback.format_exc()}', meta)


def error_rows(job: FitJob, message: str, meta: TrialInfo | None = None,
               ) -> list[dict[str, Any]]:
    """Store rows recording that `job` failed."""
    delays = job.delays_s if job.mode == 'sweep' else job.delays_s[:1]
    return [{'job_key': k, **_bag_columns(meta, job), 'model': job.model,
             'delay_s': d, 'delay_mode': job.mode, 'noise_order': job.noise_order,
             'status': 'error', 'message': message[:4000]}
            for k, d in zip(job.keys(), delays)]


@dataclass(frozen=True)
class BatchSummary:
    """What a batch did."""

    jobs: int
    skipped: int
    rows: int
    errors: int
    flagged: int
    wall_time_s: float
    crashed_workers: int


def run_batch(jobs: Sequence[FitJob], store: ResultsStore, *, workers: int = 0,
              scheduler: str | None = None,
              progress: Callable[[int, int, float], None] | None = None,
              job_fn: Callable[[FitJob], list[dict[str, Any]]] = run_job) -> BatchSummary:
    """Run the jobs not yet in `store`, writing rows as they finish.

    Parameters
    ----------
    jobs : sequence of FitJob
        From `make_jobs`.
    store : ResultsStore
        Where rows go (and which jobs are already done).
    workers : int, optional
        Local worker processes (0: one per core). Ignored with `scheduler`.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``) to run on instead.
    progress : callable, optional
        ``progress(done, total, elapsed_s)`` after each job.
    job_fn : callable, optional
        What runs one job (a picklable module-level function; `run_job` by default).

    Returns
    -------
    BatchSummary
        Counts and timing.
    """
    done = store.done_keys()
    todo = [j for j in jobs if not set(j.keys()) <= done]
    t0 = time.monotonic()
    counts = {'rows': 0, 'errors': 0, 'flagged': 0, 'jobs': 0, 'crashed': 0}

    def record(rows: list[dict[str, Any]]) -> None:
        store.add(rows)
        counts['rows'] += len(rows)
        counts['errors'] += sum(r['status'] == 'error' for r in rows)
        counts['flagged'] += sum(r['status'] == 'flagged' for r in rows)
        counts['jobs'] += 1
        if progress is not None:
            progress(counts['jobs'], len(todo), time.monotonic() - t0)

    if scheduler:
        _run_dask(todo, scheduler, record, job_fn)
    else:
        counts['crashed'] = _run_local(todo, workers or os.cpu_count() or 1, record, job_fn)
    return BatchSummary(len(jobs), len(jobs) - len(todo), counts['rows'], counts['errors'],
                        counts['flagged'], time.monotonic() - t0, counts['crashed'])


def _run_local(todo: list[FitJob], workers: int,
               record: Callable[[list[dict[str, Any]]], None],
               job_fn: Callable[[FitJob], list[dict[str, Any]]]) -> int:
    """Process pool; a crashed worker loses only its own job.

    When a worker dies the pool breaks and every job still running in it fails with it, so
    it cannot tell whose crash it was. Those jobs are run again one by one, each in a fresh
    process of its own: a job that crashes there is the culprit (an error row), the others
    succeed. Returns the number of crashes seen.
    """
    if workers == 1:
        for job in todo:
            record(job_fn(job))
        return 0
    for k, v in SINGLE_THREAD_ENV.items():      # inherited by the spawned workers
        os.environ.setdefault(k, v)
    ctx = multiprocessing.get_context('spawn')
    crashed = 0
    retry: list[FitJob] = []
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = {pool.submit(job_fn, j): j for j in todo}
        for fut in cf.as_completed(futures):
            try:
                record(fut.result())
            except cf.process.BrokenProcessPool:
                retry.append(futures[fut])
    if retry:
        crashed += 1
    for job in retry:           # one process per job: a crash now is this job's own
        with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
            try:
                record(pool.submit(job_fn, job).result())
            except cf.process.BrokenProcessPool:
                crashed += 1
                record(error_rows(job, 'the worker process running this job died; see the '
                                       'system log'))
    return crashed


def _run_dask(todo: list[FitJob], scheduler: str,
              record: Callable[[list[dict[str, Any]]], None],
              job_fn: Callable[[FitJob], list[dict[str, Any]]]) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError as err:
        raise ConfigError('--scheduler needs dask.distributed: pip install "dask[distributed]"') \
            from err
    with Client(scheduler, timeout=30) as client:
        futures = client.map(job_fn, todo, pure=False)
        for fut in as_completed(futures):
            try:
                record(fut.result())
            except Exception as err:   # the worker died or the task was lost
                record(error_rows(todo[futures.index(fut)], f'dask: {err}'))
