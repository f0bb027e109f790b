# SPDX-License-Identifier: Apache-2.0
"""The chapter-5 programme with virtual subjects, end to end: drive, identify, report.

A room of its own (README, "Architecture"): it composes the experiment runner (for the
graph route, which needs ROS and is imported only then) with the offline identification
and report, which need none.

Thesis chapter 5: five subjects drove the ten sessions of Table 5.1 (subject k the sessions
k and k + 5, a 2.5 m and a 3.5 m lane, 15 fixed-speed tracks of 4 km each), and every
track was identified with each model at six delays (the delay study of section 5.2: 6 x 7
x 150 = 6300 fits; "96 days" of computing then). Here the subjects are virtual drivers of
the chapter-5 shape (Table 5.4): subject 1 the novice (G_II {0.0546, 8.48}), subjects 2-5
the typical driver (G_I {0.140, 19.4}), each with its own noise seed.

`run_study` does the three steps and times each:

1. **drive** the 150 fixed-speed tracks (track 16, the free-speed one, is not part of the
   study), either ``'offline'``: each track by `closed_loop.simulate_closed_loop` and
   written as a trial bag in the recorder's format (`io.simulation_file`), in a process
   pool; or ``'graph'``: each session accelerated through the ROS node graph
   (`experiment.runner.ExperimentRunner`, one session after another);
2. **identify** every bag with every model, the delays swept (`offline.batch`: the same
   jobs as ``driver-sim identify --delays``, resumable from the store);
3. **report**: `offline.report.write_report` on the store.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from driver_sim.errors import ConfigError, DriverSimWarning

__all__ = ['STUDY_DELAYS_S', 'STUDY_MODELS', 'StudyResult', 'drive_offline', 'offline_tracks',
           'run_study', 'subject_driver', 'table_5_1_sessions']

#: Section 5.2: the delays swept, and the models (no G_VI: section 5.1.3).
STUDY_DELAYS_S = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
STUDY_MODELS = ('G_I', 'G_II', 'G_III', 'G_IV', 'G_V', 'G_VII', 'G_VIII')
#: Table 5.4: subject 1 the novice, subjects 2-5 typical.
SUBJECT_DRIVERS = {'1': 'novice.yaml', '2': 'typical.yaml', '3': 'typical.yaml',
                   '4': 'typical.yaml', '5': 'typical.yaml'}


def table_5_1_sessions(params_dir: str | Path = 'params') -> list[Path]:
    """The ten session files of Table 5.1 (``params/experiments/table5_1_session_NN``)."""
    paths = sorted(Path(params_dir, 'experiments').glob('table5_1_session_*.yaml'))
    if len(paths) != 10:
        raise ConfigError(f'expected the 10 Table 5.1 sessions under {params_dir}/experiments, '
                          f'found {len(paths)}; run from the repository or give --params')
    return paths


def subject_driver(subject: str, params_dir: str | Path = 'params') -> Path:
    """The virtual driver file standing in for Table 5.1's subject `subject`."""
    if subject not in SUBJECT_DRIVERS:
        raise ConfigError(f'Table 5.1 has subjects 1-5, got {subject!r}')
    return Path(params_dir, 'drivers', SUBJECT_DRIVERS[subject])


def _drive_track(job: tuple[str, str, int, str, str, int]) -> str:
    """One fixed-speed track offline, into a bag (a process-pool task)."""
    from driver_sim.core.closed_loop import simulate_closed_loop
    from driver_sim.experiment.session import load_session
    from driver_sim.io.params_file import (
        params_for,
        vehicle_from_mapping,
        virtual_driver_from_mapping,
    )
    from driver_sim.io.road_spec import build_road
    from driver_sim.io.simulation_file import write_simulation_bag

    session_file, driver_file, index, out, vehicle_file, seed = job
    warnings.simplefilter('ignore', DriverSimWarning)
    session = load_session(session_file)
    trial = session.trials[index]
    vdp = virtual_driver_from_mapping(params_for(driver_file), source=driver_file)[0]
    vehicle = vehicle_from_mapping(params_for(vehicle_file), source=vehicle_file)
    road = build_road(trial.road)
    u = trial.speed_mps
    duration = (road.length_m - u * (vdp.driver.preview_time_s + 1.0)) / u
    result = simulate_closed_loop(road, vdp, speed_mps=u, duration_s=duration,
                                  rng=np.random.default_rng([seed, index]), vehicle=vehicle,
                                  noise_scale='expected')
    meta = {'session': session.name, 'subject': session.subject, 'track': trial.track,
            'trial_index': index, 'trial_count': len(session.trials), 'width_m': trial.width_m,
            'warmup_s': trial.warmup_s, 'noise_seed': seed, 'steering': 'virtual',
            'source': 'driver-sim study (offline)', 'session_file': str(session_file),
            'vehicle_file': vehicle_file}
    path = write_simulation_bag(result, road, vdp, out, metadata=meta,
                                vehicle_width_m=vehicle.vehicle_width_m,
                                warmup_s=trial.warmup_s)
    return str(path)


def offline_tracks(session_file: str | Path, driver_file: str | Path, out_dir: Path, *,
                   seed: int, limit: int = 0) -> tuple[list[Path], list[tuple[Any, ...]]]:
    """Step 1 offline, planned: the bags of the session's fixed-speed tracks (the first
    `limit`, if > 0) under `out_dir`, and the jobs that drive those not there yet (a re-run
    resumes). Track k's noise is ``default_rng([seed, k])``, as the virtual driver node
    draws it."""
    from driver_sim.experiment.session import load_session

    session = load_session(session_file)
    fixed = [t for t in session.trials if t.speed_mps > 0.0][:limit or None]
    jobs: list[tuple[Any, ...]] = []
    bags = []
    for t in fixed:
        bag = out_dir / session.name / f'trial_{t.index:02d}_track_{t.track:02d}'
        bags.append(bag)
        if not bag.exists():
            jobs.append((str(session_file), str(driver_file), t.index, str(bag),
                         session.vehicle, seed))
    return bags, jobs


def drive_offline(jobs: Sequence[tuple[Any, ...]], *, workers: int = 0) -> None:
    """Drive `offline_tracks` jobs, in one process pool (spawned: no forked state)."""
    n = min(workers or os.cpu_count() or 1, max(len(jobs), 1))
    if n == 1:
        for j in jobs:
            _drive_track(j)
        return
    import multiprocessing
    ctx = multiprocessing.get_context('spawn')
    with cf.ProcessPoolExecutor(n, mp_context=ctx) as pool:
        list(pool.map(_drive_track, jobs))


def _drive_session_graph(session_file: Path, driver_file: Path, out_dir: Path,
                         limit: int = 0) -> list[Path]:
    """Step 1 through the graph: the session's fixed-speed tracks, accelerated (the noise
    seed is the driver file's: subjects 2-5 share the typical driver's noise stream)."""
    from driver_sim.experiment.runner import ExperimentRunner
    from driver_sim.experiment.session import load_session

    session = load_session(session_file)
    fixed = tuple(t for t in session.trials if t.speed_mps > 0.0)[:limit or None]
    session = session.replace(steering='virtual', clock_mode='accelerated',
                              driver=str(driver_file), trials=fixed)
    outcomes = ExperimentRunner(session, out_dir).run()
    return [o.bag_path for o in outcomes]


@dataclass
class StudyResult:
    """What `run_study` did and how long each step took.

    Attributes
    ----------
    via : str
        ``'offline'`` or ``'graph'``.
    bags : list of Path
        The fixed-speed tracks driven.
    fits : int
        Fit rows in the store for these bags.
    errors, flagged : int
        Of those rows.
    times_s : dict
        Wall time of ``drive``, ``identify``, ``report`` and ``total`` [s].
    store : Path
        The results store.
    report : Path
        The report's index.html.
    """

    via: str
    bags: list[Path] = field(default_factory=list)
    fits: int = 0
    errors: int = 0
    flagged: int = 0
    times_s: dict[str, float] = field(default_factory=dict)
    store: Path = Path()
    report: Path = Path()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {'via': self.via, 'tracks': len(self.bags), 'fits': self.fits,
                'errors': self.errors, 'flagged': self.flagged,
                'times_s': {k: round(v, 1) for k, v in self.times_s.items()},
                'store': str(self.store), 'report': str(self.report)}


def run_study(out_dir: str | Path, *, via: str = 'offline', subjects: Sequence[str] = (),
              models: Sequence[str] = STUDY_MODELS,
              delays_s: Sequence[float] = STUDY_DELAYS_S, noise_order: str = '2/2',
              max_iterations: int = 10, workers: int = 0, params_dir: str | Path = 'params',
              tracks_per_session: int = 0,
              progress: Callable[[str], None] | None = None) -> StudyResult:
    """Drive, identify and report the chapter-5 programme with virtual subjects.

    Parameters
    ----------
    out_dir : str or Path
        Bags under ``out_dir/bags``, the store ``out_dir/results.sqlite``, the report
        ``out_dir/report``. A re-run keeps what is there and does the rest.
    via : {'offline', 'graph'}
        How the tracks are driven (module docstring).
    subjects : sequence of str, optional
        Table 5.1 subjects to include ('1'-'5'; default all five, ten sessions).
    models, delays_s : sequence, optional
        The delay study's (section 5.2).
    noise_order, max_iterations : optional
        As ``driver-sim identify``.
    workers : int, optional
        Processes (0: one per core).
    params_dir : str or Path, optional
        Where ``experiments/`` and ``drivers/`` are.
    tracks_per_session : int, optional
        Only the first N fixed-speed tracks of each session (0: all 15; a quick check).
    progress : callable, optional
        Called with a line of text as the steps advance.

    Returns
    -------
    StudyResult
        The tracks, fit counts and the time of each step.
    """
    from driver_sim.experiment.session import load_session
    from driver_sim.io.results_store import ResultsStore
    from driver_sim.offline.batch import make_jobs, run_batch
    from driver_sim.offline.report import write_report

    if via not in ('offline', 'graph'):
        raise ConfigError(f'via must be offline or graph, got {via!r}')
    say = progress or (lambda _line: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wanted = set(subjects) if subjects else set(SUBJECT_DRIVERS)
    bad = sorted(wanted - set(SUBJECT_DRIVERS))
    if bad:
        raise ConfigError(f'unknown subject(s) {", ".join(bad)}; Table 5.1 has 1-5')
    result = StudyResult(via=via, store=out / 'results.sqlite')
    t_all = time.perf_counter()
    t0 = t_all
    pending: list[tuple[Any, ...]] = []
    for path in table_5_1_sessions(params_dir):
        session = load_session(path)
        if session.subject not in wanted:
            continue
        driver = subject_driver(session.subject, params_dir)
        seed = 5000 + int(session.subject)     # one noise stream per subject
        if via == 'offline':
            bags, jobs = offline_tracks(path, driver, out / 'bags', seed=seed,
                                        limit=tracks_per_session)
            pending.extend(jobs)
        else:
            bags = _drive_session_graph(path, driver, out / 'bags', tracks_per_session)
            say(f'{session.name}: {len(bags)} tracks driven through the graph, '
                f'{time.perf_counter() - t0:.0f} s')
        result.bags.extend(bags)
    if pending:
        drive_offline(pending, workers=workers)
        say(f'{len(pending)} tracks driven offline ({len(result.bags) - len(pending)} '
            f'there already), {time.perf_counter() - t0:.0f} s')
    result.times_s['drive'] = time.perf_counter() - t0
    t0 = time.perf_counter()
    jobs = make_jobs(result.bags, list(models), list(delays_s), sweep=len(delays_s) > 1,
                     noise_order=noise_order, max_iterations=max_iterations)
    store = ResultsStore(result.store)
    try:
        summary = run_batch(jobs, store, workers=workers, progress=lambda d, n, e: (
            say(f'identify: {d}/{n} jobs, {e:.0f} s') if d % 50 == 0 or d == n else None))
        keys: set[str] = set()
        for job in jobs:
            keys.update(job.keys())
        rows = [r for r in store.rows() if r['job_key'] in keys]
    finally:
        store.close()
    result.fits = len(rows)
    result.errors = sum(r['status'] == 'error' for r in rows)
    result.flagged = sum(r['status'] == 'flagged' for r in rows)
    result.times_s['identify'] = time.perf_counter() - t0
    say(f'identify: {summary.jobs} jobs, {result.fits} fits, '
        f'{result.times_s["identify"]:.0f} s')
    t0 = time.perf_counter()
    result.report = Path(write_report(result.store, out / 'report'))
    result.times_s['report'] = time.perf_counter() - t0
    result.times_s['total'] = time.perf_counter() - t_all
    return result
