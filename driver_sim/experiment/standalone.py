# SPDX-License-Identifier: Apache-2.0
"""The graph without the experiment runner: what ``launch/driver_sim.launch.py`` starts.

The nodes, their parameters and their command lines are the runner's
(`ExperimentRunner.node_parameters`, `ExperimentRunner.node_commands`) for one trial of a
session, changed only where no runner drives the trial: the road server publishes the
trial's road at start, the vehicle starts on it at the trial's speed and drives until it is
stopped, the recorder opens its bag at start, and no node waits for trial events (no run id,
no ready handshake; accelerated runs still go in lock-step with the monitor and recorder).
A session's online identification is left out: it fits per trial, on the runner's trial events.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from driver_sim.errors import ConfigError
from driver_sim.experiment.session import Session, load_session

__all__ = ['LAUNCH_ARGUMENTS', 'StandaloneGraph', 'standalone_graph']

#: The launch file's arguments: name -> (default, choices or (), description). The launch
#: file declares exactly these; `standalone_graph` takes them as keywords.
LAUNCH_ARGUMENTS: dict[str, tuple[str, tuple[str, ...], str]] = {
    'session': ('', (), "session file (default: the package's params/experiments/demo.yaml)"),
    'trial': ('0', (), "index of the session's trial whose road, speed and width are driven"),
    'steering': ('', ('', 'human', 'virtual'), "who steers (default: the session's)"),
    'clock': ('', ('', 'realtime', 'accelerated'), "clock mode (default: the session's)"),
    'driver': ('', (), "virtual driver parameter file (default: the session's)"),
    'road': ('', ('', 'random', 'curve_180', 'straight'),
             "road kind (default: the session trial's road)"),
    'record': ('true', ('true', 'false'), 'record a bag'),
    'out_dir': ('bags', (), 'where the bag and the written parameter files go'),
}


@dataclass(frozen=True)
class StandaloneGraph:
    """Nodes to start without a runner.

    Attributes
    ----------
    session : Session
        The session with the launch arguments applied.
    parameters : dict
        Node name -> its parameters (as written to `params_dir`).
    commands : list of (str, list of str)
        (executable, ros-args) of each node in start order.
    params_dir : Path
        Where the nodes' parameter files were written.
    """

    session: Session
    parameters: dict[str, dict[str, Any]]
    commands: list[tuple[str, list[str]]]
    params_dir: Path


def _flag(value: str, name: str) -> bool:
    v = str(value).strip().lower()
    if v not in ('true', 'false'):
        raise ConfigError(f'launch argument {name}:={value!r}: use true or false')
    return v == 'true'


def standalone_graph(*, session: str = '', trial: str | int = 0, steering: str = '',
                     clock: str = '', driver: str = '', road: str = '',
                     record: str | bool = 'true', out_dir: str = 'bags',
                     default_session: str | Path = '') -> StandaloneGraph:
    """The standalone graph of one session trial (the launch arguments, `LAUNCH_ARGUMENTS`).

    Parameters
    ----------
    session, trial, steering, clock, driver, road, record, out_dir : str
        The launch arguments; empty strings keep the session's own choice.
    default_session : str or Path
        Session file when `session` is empty (the launch file passes the installed demo).

    Returns
    -------
    StandaloneGraph
        Its parameter files are written under ``out_dir/<session>/params``.

    Raises
    ------
    ConfigError
        A bad argument, named with what to give instead.
    """
    from driver_sim.experiment.runner import ExperimentRunner

    for name, value in (('steering', steering), ('clock', clock), ('road', road)):
        choices = LAUNCH_ARGUMENTS[name][1]
        if value not in choices:
            raise ConfigError(f'launch argument {name}:={value!r}: use one of '
                              f'{", ".join(c for c in choices if c)}')
    try:
        index = int(trial)
    except ValueError:
        raise ConfigError(f'launch argument trial:={trial!r}: give a trial index') from None
    s = load_session(session or default_session)
    if not 0 <= index < len(s.trials):
        raise ConfigError(f'launch argument trial:={trial!r}: {s.source} has trials '
                          f'0..{len(s.trials) - 1}')
    chosen = s.trials[index]
    if road:
        chosen = dataclasses.replace(chosen, road=dataclasses.replace(chosen.road, kind=road))
    changes = {k: v for k, v in (('steering', steering), ('clock_mode', clock),
                                 ('driver', driver)) if v}
    # no runner, no trial events: the online identifier (which fits per trial) stays out
    s = s.replace(trials=(chosen,), online_identification=None, **changes)
    runner = ExperimentRunner(s, out_dir)
    params = runner.node_parameters()
    recording = _flag(str(record), 'record') if not isinstance(record, bool) else record
    if not recording:
        del params['recorder']
    vehicle = params['vehicle_dynamics']
    steps = [n for n in str(vehicle['lockstep_step_nodes']).split(',') if n in params]
    vehicle.update(auto_start=True, lockstep_ready_nodes='', lockstep_step_nodes=','.join(steps),
                   fixed_speed_mps=chosen.speed_mps)
    params['road_server'].update(publish_on_start=True, **dataclasses.asdict(chosen.road))
    if recording:
        params['recorder']['auto_trial'] = True
    for p in params.values():          # no runner: no run to belong to, no handshake
        p.pop('run_id', None)
        p.pop('lockstep_graph', None)
    files = runner.write_params(params)
    return StandaloneGraph(s, params, runner.node_commands(files), runner.run_dir / 'params')
