# SPDX-License-Identifier: Apache-2.0
"""The README's driver-sim commands run as written (with shorter durations).

Every ``.venv/bin/driver-sim ...`` line of the README's bash blocks is run, in order, in a
scratch directory that sees the repository's ``params/`` and ``docs/``, so each command
finds what the ones before it wrote (``out/``, ``results.sqlite``). Only durations are
shortened (`_SHORTER`), and the two placeholders of the replay examples become a bag the
demo wrote. Commands that need what a test machine has not (a screen, a CAN interface) are
listed in `_NOT_HERE` with the reason; a new README command is run unless it is added there.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: Commands not run here, by a fragment of them -> why.
_NOT_HERE = {
    'pilot_desk.yaml': 'drives a window with the mouse: needs a screen and a person',
    'driver-sim watch': 'attaches to a running session until Ctrl-C (run beside one in '
                        'test/nodes/test_online_identification.py)',
    'driver-sim study --out study': 'the whole chapter-5 programme, about 30 min (README); '
                                     'the quick study line after it runs every step',
}
#: (pattern, replacement) making a command shorter, never different in kind.
_SHORTER = [
    (r'^(\.venv/bin/driver-sim experiment run \S+)', r'\1 --trials 1'),
    (r'(driver-sim validate .*)--trials 50', r'\1--trials 2'),
    (r'(experiment run params/experiments/chapter2_speed_choice_virtual\.yaml)',
     r'\1 --max-duration-s 200'),      # 200 s of the 24 km course: its first curves
    (r'(experiment run params/experiments/chapter2_path_error\S*\.yaml)',
     r'\1 --max-duration-s 200'),
    (r'--duration-s 3000', '--duration-s 400'),
    (r'--start-s 20 --end-s 30', '--start-s 20 --end-s 20.5'),
    (r'(driver-sim replay \S+ --out drive\.mp4 --overlay)', r'\1 --start-s 20 --end-s 20.5'),
]
#: The README's placeholders for "a recorded trial".
_PLACEHOLDERS = {'runs/s01/trial_03_track_03': 'out/demo/trial_00_track_01',
                 ' BAG ': ' out/demo/trial_00_track_01 '}


def readme_commands() -> list[str]:
    """Every driver-sim command of the README's bash blocks, continuation lines joined and
    trailing comments dropped."""
    text = (ROOT / 'README.md').read_text()
    out: list[str] = []
    for block in re.findall(r'```bash\n(.*?)```', text, flags=re.S):
        joined = re.sub(r'\\\n\s*', ' ', block)
        for line in joined.splitlines():
            line = line.split('  #')[0].strip()
            if line.startswith('.venv/bin/driver-sim '):
                out.append(line)
    return out


def test_the_readme_has_the_commands_this_test_knows():
    cmds = readme_commands()
    assert len(cmds) >= 15
    assert any('experiment run params/experiments/demo.yaml' in c for c in cmds)
    for fragment in _NOT_HERE:
        assert any(fragment in c for c in cmds), f'{fragment} is no longer in the README'


def test_every_readme_command_runs_as_written(tmp_path):
    for name in ('params', 'docs'):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / '.venv').symlink_to(Path(sys.prefix))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(tmp_path / 'ros_log'), MPLBACKEND='Agg')
    ran = []
    took: list[tuple[float, str]] = []
    for cmd in readme_commands():
        if any(fragment in cmd for fragment in _NOT_HERE):
            continue
        for pattern, repl in _SHORTER:
            cmd = re.sub(pattern, repl, cmd)
        for placeholder, value in _PLACEHOLDERS.items():
            cmd = cmd.replace(placeholder, value)
        t0 = time.monotonic()
        out = subprocess.run(shlex.split(cmd), cwd=tmp_path, env=env, capture_output=True,
                             text=True, timeout=600)
        took.append((time.monotonic() - t0, cmd))
        assert out.returncode == 0, f'{cmd}\nexit {out.returncode}\n{out.stdout[-2000:]}\n' \
                                    f'{out.stderr[-3000:]}'
        ran.append(cmd.split()[1])
    print('\n'.join(f'{t:6.1f} s  {c}' for t, c in sorted(took, reverse=True)))
    assert {'experiment', 'identify', 'results', 'report', 'validate', 'replay', 'gains',
            'simulate', 'road', 'speed-choice', 'compare', 'rerun'} <= set(ran)
    assert (tmp_path / 'report' / 'index.html').is_file()
    assert (tmp_path / 'results.csv').read_text().count('\n') >= 3
