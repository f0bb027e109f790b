# SPDX-License-Identifier: Apache-2.0
"""Run a session: start the node processes, drive the trials in order, record each.

The runner is itself a small rclpy node on the session's private domain: it publishes the
latched ``trial`` events and watches ``vehicle_state_sampled`` and ``step_ack`` to know when a
trial is over and its bag is closed. Any node that dies fails the run with its output,
and every process is stopped whatever happens.

Every node is told the run's nodes (``lockstep_graph``), so that it acknowledges ``ready``
only once the streams the topic table says it shares with them are matched
(`nodes.matching`): the lock-step loses no message, and in real time each bag has every
stream from the trial's start (the recorder waits for the steering source's writer). A
trial whose simulated time stops advancing for ``stall_timeout_s`` of wall time (a node
stopped, hung or starved) fails the run naming the node(s) the lock-step waits for, as
vehicle_dynamics reports them on /diagnostics.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from driver_sim.errors import DriverSimError, ExperimentError
from driver_sim.experiment.can_session import can_node_parameters, can_processes
from driver_sim.experiment.display_session import (
    DISPLAY_NODE,
    display_node_parameters,
    display_process,
    preflight,
)
from driver_sim.experiment.domains import check_domain_id, claim_domain
from driver_sim.experiment.processes import ProcessGroup, isolated_env, use_localhost_dds
from driver_sim.experiment.session import Session, Trial, check_stall_timeout
from driver_sim.io.bag_paths import is_partial
from driver_sim.io.node_schema import RECORDER
from driver_sim.io.param_schema import DRIVER
from driver_sim.io.params_file import load_params, params_for
from driver_sim.provenance import git_revision
from driver_sim.topics import MATCHING_NODES, RUNNER_NODE
from driver_sim.trial_info import TrialInfo

__all__ = ['EXIT_ABORTED', 'ExperimentRunner', 'TrialOutcome']

#: ``driver-sim experiment run`` exit status when the subject aborted the session (Esc or
#: the display window closed): the aborted trial's bag is kept, marked aborted.
EXIT_ABORTED = 3

_SESSION_GAP_S = 1.0


@dataclass(frozen=True)
class TrialOutcome:
    """Where a trial's bag is, how long it took, how it ended.

    Attributes
    ----------
    trial : Trial
        The trial.
    bag_path : Path
        Its bag (kept also when aborted).
    wall_time_s : float
        From its start event to its bag closed [s].
    outcome : str
        ``completed`` or ``aborted`` (the subject pressed Esc or closed the window).
    abort_reason : str
        One line, '' unless aborted.
    display : dict
        driver_display's last /diagnostics of the trial (``level``, ``message``, ``rate_hz``,
        ``state_age_p95_ms``, ...), empty without a display.
    """

    trial: Trial
    bag_path: Path
    wall_time_s: float
    outcome: str = 'completed'
    abort_reason: str = ''
    display: dict[str, Any] = dataclasses.field(default_factory=dict)


class ExperimentRunner:
    """Run one session.

    Parameters
    ----------
    session : Session
        What to run.
    out_dir : Path
        Bags go to ``out_dir/<session>/``, node logs and parameter files alongside.
    domain_id : int, optional
        ROS_DOMAIN_ID in 0..101; by default a free one at random. The run claims it on this
        machine (`experiment.domains`) and refuses one that another run holds.
    storage : {'mcap', 'sqlite3'}
        Bag storage.
    progress : callable, optional
        Called with a line of text per event (trial started, finished, ...).
    stall_timeout_s : float, optional
        Fail the run when a trial's simulated time (or the recorder's closing of its bag)
        does not advance for this long [s of wall time]; default the session's
        ``stall_timeout_s``.
    """

    def __init__(self, session: Session, out_dir: str | Path, *, domain_id: int | None = None,
                 storage: str = 'mcap', progress: Callable[[str], None] | None = None,
                 stall_timeout_s: float | None = None) -> None:
        self.session = session
        self.stall_timeout_s = check_stall_timeout(
            session.stall_timeout_s if stall_timeout_s is None else stall_timeout_s)
        self.out_dir = Path(out_dir)
        #: The domain asked for (None: a free one); the run claims it for its whole length.
        self.domain_id = None if domain_id is None else check_domain_id(domain_id)
        self.storage = storage
        self._say = progress or (lambda _line: None)
        self.run_dir = self.out_dir / session.name
        self.accelerated = session.clock_mode == 'accelerated'
        self.processes: ProcessGroup | None = None
        self.cpu_seconds: dict[str, float] = {}
        #: The aborted trial's outcome once the subject aborted the session (else None).
        self.aborted: TrialOutcome | None = None
        #: The nodes seen publishing steer_cmd in a human trial (one human input).
        self.steer_publishers: list[str] = []
        period = DRIVER['sample_period_s'].default     # the driver's T; DriverParams' default
        #: This run's id: every node it starts gets it (``run_id``) and takes trial events
        #: of this id only; every trial event and bag carries it (TrialInfo.run_id).
        self.run_id = uuid.uuid4().hex
        for path in self.parameter_files():     # strict: unknown sections/keys, exit 2
            load_params(path)
        self.period_s = float(params_for(session.driver).get('sample_period_s', period)) \
            if session.steering == 'virtual' else period

    # -- parameters -------------------------------------------------------------------
    def parameter_files(self) -> list[str]:
        """The session's parameter files the nodes are given (vehicle, driver, speed choice,
        the CAN section's driver, the display's ``display_params``)."""
        s = self.session
        files = [s.vehicle]
        if s.steering == 'virtual':
            files.append(s.driver)
        if s.speed_choice:
            files.append(s.speed_choice)
        if s.steering == 'human' and s.can.driver:
            files.append(s.can.driver)
        if s.steering == 'human' and s.display.params_file:
            files.append(s.display.params_file)
        return files

    def node_parameters(self) -> dict[str, dict[str, Any]]:
        """Parameters of every node the runner starts (also recorded in each bag)."""
        s, acc = self.session, self.accelerated
        steps = int(round(self.period_s * s.rate_hz))
        mode = s.clock_mode
        human = s.steering == 'human'
        shown = display_node_parameters(s.display) if human else {}
        online = s.online_identification
        ident = ['driver_identifier'] if online is not None else []
        ready = ['lateral_error_monitor', 'recorder'] + (
            ['virtual_driver'] if s.steering == 'virtual' else []) + list(shown) + ident
        stepping = ','.join(['lateral_error_monitor', 'recorder', *ident]) if acc else ''
        nodes: dict[str, dict[str, Any]] = {
            'road_server': {'publish_on_start': False},
            'vehicle_dynamics': {
                'rate_hz': float(s.rate_hz), 'clock_mode': mode,
                'driver_period_s': self.period_s, 'steer_source': s.steering,
                'auto_start': False, 'lockstep_ready_nodes': ','.join(ready),
                'lockstep_step_nodes': stepping,
                'publish_torque': human and s.display.runs_can,
                'await_pedals': bool(s.speed_choice) and acc,
                'state_every_ticks': self.state_every_ticks(), 'pose_rate_hz': 10.0 if acc
                else 50.0},
            'lateral_error_monitor': {'clock_mode': mode, 'ack_every_ticks': steps},
            'recorder': {'out_dir': str(self.out_dir), 'storage': self.storage,
                         'clock_mode': mode, 'rate_hz': float(s.rate_hz),
                         'ack_every_ticks': steps, 'auto_trial': False,
                         'await_final_estimates': len(online.models) if online else 0},
        }
        if online is not None:     # online identification: the spec's fields, as parameters
            spec = online.to_dict()
            nodes['driver_identifier'] = {
                **{k: ','.join(v) if k == 'models' else v for k, v in spec.items()},
                'clock_mode': mode, 'ack_every_ticks': steps}
        if s.steering == 'virtual':
            nodes['virtual_driver'] = {'clock_mode': mode}
        if human and s.display.runs_can:   # CAN hook: the wheel's nodes (can_session)
            nodes.update(can_node_parameters(s.can))
        nodes.update(shown)           # display hook: the subject's view (display_session)
        graph = ','.join([*nodes, RUNNER_NODE])
        for name, params in nodes.items():
            params['use_sim_time'] = acc
            params['run_id'] = self.run_id
            if name in MATCHING_NODES:     # ready only once the table's streams match
                params['lockstep_graph'] = graph
        return nodes

    def state_every_ticks(self) -> int:
        """Vehicle-state decimation: every tick in real time; ``state_rate_hz`` accelerated."""
        if not self.accelerated:
            return 1
        steps = int(round(self.period_s * self.session.rate_hz))
        every = max(1, int(round(self.session.rate_hz / self.session.state_rate_hz)))
        while steps % every:
            every -= 1
        return every

    def write_params(self, parameters: dict[str, dict[str, Any]] | None = None,
                     ) -> dict[str, Path]:
        """Write each node's parameter file (`parameters`, default `node_parameters`) under
        ``<run dir>/params``; node -> path."""
        pdir = self.run_dir / 'params'
        pdir.mkdir(parents=True, exist_ok=True)
        files = {}
        for node, params in (parameters or self.node_parameters()).items():
            files[node] = pdir / f'{node}.yaml'
            files[node].write_text(yaml.safe_dump({node: {'ros__parameters': params}}))
        return files

    def trial_info(self, trial: Trial, t0_s: float, *, outcome: str = '',
                   abort_reason: str = '') -> TrialInfo:
        """Everything worth knowing about a trial: its trial events carry it, its bag
        records it (`outcome`: the end event's ``completed`` or ``aborted``)."""
        s = self.session
        driver = ({'file': s.driver, 'truth': params_for(s.driver, 'virtual_driver')}
                  if s.steering == 'virtual' else {})
        speed_choice = ({'file': s.speed_choice,
                         **params_for(s.speed_choice, 'virtual_driver').get('speed_choice', {})}
                        if s.speed_choice else {})
        return TrialInfo(
            run_id=self.run_id, session=s.name, trial_index=trial.index,
            trial_count=len(s.trials), track=trial.track,
            speed_mps=trial.speed_mps, width_m=trial.width_m, warmup_s=trial.warmup_s,
            initial_speed_mps=trial.initial_speed_mps, max_duration_s=trial.max_duration_s,
            duration_s=trial.duration_s, time_limit_s=trial.time_limit_s, start_time_s=t0_s,
            driver_period_s=self.period_s, rate_hz=s.rate_hz, road_seed=trial.road.seed,
            road=dataclasses.asdict(trial.road), subject=s.subject,
            description=s.description, steering=s.steering, clock_mode=s.clock_mode,
            session_file=s.source, vehicle_file=s.vehicle, git_revision=git_revision(),
            vehicle=params_for(s.vehicle), node_parameters=self.node_parameters(),
            driver=driver, speed_choice=speed_choice, outcome=outcome,
            abort_reason=abort_reason)

    # -- running ----------------------------------------------------------------------
    def run(self) -> list[TrialOutcome]:
        """Run every trial; returns where the bags are. Raises ExperimentError on failure."""
        if self.session.steering == 'human':
            preflight(self.session.display)     # display: window with no window: refused
        claim = claim_domain(self.domain_id)    # refuses a domain another run holds
        self.domain_id = claim.domain_id
        try:
            return self._run_claimed()
        finally:
            claim.release()

    def _run_claimed(self) -> list[TrialOutcome]:
        import rclpy
        from rclpy.context import Context

        from driver_sim.experiment.runner_node import RunnerNode

        assert self.domain_id is not None
        use_localhost_dds(os.environ)      # this process's participant too, before init
        self.run_dir.mkdir(parents=True, exist_ok=True)
        files = self.write_params()
        log_dir = self.run_dir / 'logs'
        group = ProcessGroup(isolated_env(self.domain_id, log_dir / 'ros'), log_dir)
        self.processes = group
        context = Context()
        rclpy.init(context=context, domain_id=self.domain_id)
        node = None
        outcomes: list[TrialOutcome] = []
        interrupts = _Interrupts()
        interrupts.install()
        try:
            node = RunnerNode(context, accelerated=self.accelerated,
                              poll=interrupts.check)
            self._start_nodes(group, files)
            self._say(f'{self.session.name}: {len(self.session.trials)} trials, '
                      f'{self.session.clock_mode}, {self.session.steering} steering, '
                      f'ROS_DOMAIN_ID={self.domain_id}')
            t0 = _SESSION_GAP_S
            for trial in self.session.trials:
                outcomes.append(self._run_trial(node, group, trial, t0))
                if outcomes[-1].outcome == 'aborted' or node.aborted:
                    self.aborted = outcomes[-1]        # (or just after a completed trial)
                    self._say(f'session aborted in trial {trial.index}: '
                              f'{node.abort_reason}; bags kept, the trial marked '
                              f'{outcomes[-1].outcome}; stopping every node')
                    break
                t0 += trial.time_limit_s + _SESSION_GAP_S
            interrupts.check()     # a signal after the last spin still interrupts the run
        except DriverSimError as err:
            raise ExperimentError(f'{self.session.name}: {err}') from err
        finally:
            interrupts.restore()
            self.cpu_seconds = group.cpu_seconds()
            codes = group.stop()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
            bad = {k: v for k, v in codes.items() if v not in (0, None)}
            if bad:
                self._say(f'nodes exited with non-zero codes: {bad}')
        return outcomes

    def node_commands(self, files: dict[str, Path]) -> list[tuple[str, list[str]]]:
        """(executable, ros-args) of every node, in start order, given their written
        parameter files (`write_params`): what the runner starts, and the launch file."""
        s = self.session
        files = dict(files)
        human = s.steering == 'human'
        can_starts = (can_processes(s.can, files, vehicle=s.vehicle, driver=s.driver)
                      if human and s.display.runs_can else [])   # CAN hook: takes its files
        can_starts += display_process(s.display, files)           # display hook: its file
        commands = []
        for name, path in files.items():
            extra: list[str] = []
            if name in ('vehicle_dynamics', 'virtual_driver', 'lateral_error_monitor'):
                extra += ['--params-file', s.vehicle]
            if name == 'virtual_driver':
                extra += ['--params-file', s.driver]
                if s.speed_choice:
                    extra += ['--params-file', s.speed_choice]
            commands.append((name, [*extra, '--params-file', str(path)]))
        return commands + can_starts

    def _start_nodes(self, group: ProcessGroup, files: dict[str, Path]) -> None:
        for exe, args in self.node_commands(files):
            group.start(exe, args)

    def _run_trial(self, node: Any, group: ProcessGroup, trial: Trial,
                   t0_s: float) -> TrialOutcome:
        wall0 = time.monotonic()
        info = self.trial_info(trial, t0_s)
        node.reset(trial.index)
        node.publish_trial('start', info)
        self._say(f'trial {trial.index} (track {trial.track}): {trial.speed_mps:g} m/s, '
                  f'width {trial.width_m:g} m, road seed {trial.road.seed}')
        started = time.monotonic()
        checked = False
        tenth = 1                  # progress: a line each 10 % of the trial's time limit
        while not node.done:       # the vehicle ends the trial (time limit or end of road)
            group.check()
            node.spin(0.05)
            limit = trial.time_limit_s
            if node.started and limit > 0 and node.elapsed_s * 10 >= tenth * limit:
                tenth = int(node.elapsed_s * 10 // limit) + 1
                self._say(f'  trial {trial.index}: {node.elapsed_s:5.1f} s of '
                          f'{"" if trial.speed_mps > 0 else "at most "}{limit:.1f} s '
                          f'({min(100, int(100 * node.elapsed_s / limit))} %), '
                          f'{time.monotonic() - started:.1f} s wall')
            if node.aborted:       # the subject pressed Esc or closed the window
                return self._abort_trial(node, group, trial, t0_s, wall0)
            if node.started and self.session.steering == 'human' and not checked:
                checked = self._check_one_human_input(node)
            if not node.started and time.monotonic() - started > 120.0:
                raise ExperimentError(
                    f'trial {trial.index} did not start within 120 s; vehicle_dynamics '
                    f'reports: {node.vehicle_status()}; see {self.run_dir / "logs"}')
            if node.started and node.stalled_s() > self.stall_timeout_s:
                raise ExperimentError(self._stall_message(node, trial))
        if trial.speed_mps <= 0.0 and node.elapsed_s >= trial.time_limit_s - 1e-6:
            self._say(f'trial {trial.index}: stopped after {trial.time_limit_s:g} s before '
                      'the end of the road (max_duration_s)')
        stall = self.stall_timeout_s
        if self.accelerated:
            node.wait_for(lambda: node.recorder_tick >= node.final_tick, group, stall,
                          'the recorder to write the last tick (stall_timeout_s)')
        else:
            node.spin(0.5)   # let the last real-time messages arrive
        node.publish_trial('end', dataclasses.replace(info, outcome='completed'))
        online = self.session.online_identification is not None
        what = 'the recorder to close the bag (stall_timeout_s' + (
            ' + final_estimate_timeout_s: it waits for the final online estimates)'
            if online else ')')
        node.wait_for(lambda: node.closed, group,
                      stall + (RECORDER['final_estimate_timeout_s'].default if online else 0.0),
                      what)
        wall = time.monotonic() - wall0
        display = node.display_status()
        self._say(f'trial {trial.index} done in {wall:.1f} s wall'
                  + (f'; display: {display["message"]}' if display else ''))
        return TrialOutcome(trial, self._find_bag(trial), wall, display=display)

    def _check_one_human_input(self, node: Any) -> bool:
        """Exactly one node publishes the human's steer_cmd (the vehicle takes any HUMAN
        source): the CAN bridge for ``input: can``, driver_display for desk/joystick."""
        pubs = node.steer_publishers()
        want = DISPLAY_NODE if not self.session.display.runs_can else None
        if len(pubs) > 1 or (want is not None and pubs and pubs != [want]):
            raise ExperimentError(f'more than one human input publishes steer_cmd: '
                                  f'{", ".join(pubs)}; input is {self.session.display.input}')
        if pubs:
            self._say(f'human input ({self.session.display.input}): {pubs[0]}')
            self.steer_publishers = pubs
        return bool(pubs)

    def _abort_trial(self, node: Any, group: ProcessGroup, trial: Trial, t0_s: float,
                     wall0: float) -> TrialOutcome:
        """End `trial` as aborted: its end event says so, the recorder closes its bag."""
        why = node.abort_reason
        info = self.trial_info(trial, t0_s, outcome='aborted', abort_reason=why)
        node.publish_trial('end', info)      # the vehicle stops, the recorder closes the bag
        node.wait_for(lambda: node.closed, group, self.stall_timeout_s,
                      'the recorder to close the aborted trial\'s bag (stall_timeout_s)')
        wall = time.monotonic() - wall0
        self._say(f'trial {trial.index} aborted after {wall:.1f} s wall: {why}')
        return TrialOutcome(trial, self._find_bag(trial), wall, outcome='aborted',
                            abort_reason=why, display=node.display_status())

    def _stall_message(self, node: Any, trial: Trial) -> str:
        """Why trial `trial` stalled: the nodes the lock-step waits for, or the vehicle."""
        t_s = node.sim_time_s
        where = f' at t = {t_s:.3f} s' if t_s is not None else ''
        head = (f'trial {trial.index} stalled: simulated time stopped{where} for more than '
                f'{self.stall_timeout_s:g} s of wall time (stall_timeout_s)')
        waiting, text = node.vehicle_waiting()
        if waiting:
            return (f'{head}; node(s) not answering: {", ".join(waiting)} (vehicle_dynamics '
                    f'reports: {text}); see {self.run_dir / "logs"}')
        return (f'{head}; vehicle_dynamics reports: {node.vehicle_status()}; see '
                f'{self.run_dir / "logs"}')

    def _find_bag(self, trial: Trial) -> Path:
        base = self.out_dir / self.session.name.replace(' ', '_')
        name = f'trial_{trial.index:02d}_track_{trial.track:02d}'
        candidates = sorted(p for p in base.glob(f'{name}*')
                            if not is_partial(p))     # a failed run's data, for salvage
        if not candidates:
            raise ExperimentError(f'no bag for trial {trial.index} under {base}')
        return candidates[-1]


class _Interrupts:
    """SIGINT, SIGTERM and SIGHUP end the run like Ctrl-C, raised only between spins.

    Python's default SIGTERM action ends the process at once, skipping ``finally`` and
    orphaning the nodes; and a handler that raises runs between any two bytecodes, which
    may be inside rclpy's pybind11 message conversion, where the KeyboardInterrupt comes
    out as a RuntimeError and the run ends as a crash (seen on CI). So the handler only
    notes the signal, and `check` (called by the runner node after every ``spin_once``,
    at most 50 ms apart) raises KeyboardInterrupt.
    """

    def __init__(self) -> None:
        self.pending: str | None = None
        self._old: dict[int, Any] = {}

    def install(self) -> None:
        """Take over the signals (main thread only; elsewhere a no-op)."""
        if threading.current_thread() is threading.main_thread():
            self._old = {sig: signal.signal(sig, self._note)
                         for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}

    def _note(self, signum: int, _frame: object) -> None:
        self.pending = signal.Signals(signum).name

    def check(self) -> None:
        """Raise KeyboardInterrupt if a signal came."""
        if self.pending is not None:
            raise KeyboardInterrupt(f'signal {self.pending}')

    def restore(self) -> None:
        """Give the signals back their previous handlers."""
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old = {}
