# SPDX-License-Identifier: Apache-2.0
"""CPU accounting of node processes counts their live children (the online identifier's
fit worker runs in one): `ProcessGroup.cpu_seconds`."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from driver_sim.experiment.processes import _tree_cpu_s

BUSY_CHILD = ('import subprocess, sys\n'
              "c = subprocess.Popen([sys.executable, '-c', 'while True: pass'])\n"
              'print(c.pid, flush=True)\n'
              'c.wait()\n')


def _own_cpu_s(pid: int) -> float:
    import os
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def test_a_process_tree_counts_its_busy_child():
    parent = subprocess.Popen([sys.executable, '-c', BUSY_CHILD], stdout=subprocess.PIPE,
                              text=True)
    child = int(parent.stdout.readline())
    try:
        deadline = time.monotonic() + 60.0
        while _own_cpu_s(child) < 0.3:          # wait for the child to have worked
            assert time.monotonic() < deadline, 'the busy child never ran'
            time.sleep(0.05)
        tree = _tree_cpu_s(parent.pid)
        assert tree is not None
        assert tree >= _own_cpu_s(parent.pid) + 0.3 - 0.02
    finally:
        subprocess.run(['kill', str(child)], check=False)
        parent.wait(timeout=30)
    assert _tree_cpu_s(parent.pid) is None       # gone: no figure, no error
