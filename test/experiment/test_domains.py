# SPDX-License-Identifier: Apache-2.0
"""A ROS domain is claimed by one run at a time on this machine, and freed when it dies."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from driver_sim.errors import ConfigError
from driver_sim.experiment.domains import DomainBusyError, claim_domain


@pytest.fixture(autouse=True)
def _private_lock_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('DRIVER_SIM_DOMAIN_LOCK_DIR', str(tmp_path / 'locks'))


def test_a_claimed_domain_is_refused_until_released() -> None:
    with claim_domain(7) as first:
        assert first.domain_id == 7
        with pytest.raises(DomainBusyError, match='domain 7 is in use.*--domain-id'):
            claim_domain(7)
        other = claim_domain()
        assert other.domain_id != 7
        other.release()
    claim_domain(7).release()


@pytest.mark.parametrize('bad', [-1, 102, 500, 3.0, True, '5'])
def test_domain_ids_outside_0_101_are_config_errors(bad: object) -> None:
    with pytest.raises(ConfigError, match=r'0\.\.101'):
        claim_domain(bad)  # type: ignore[arg-type]


def test_a_killed_holder_frees_its_domain(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, '-c', 'import sys, time\n'
         'from driver_sim.experiment.domains import claim_domain\n'
         'c = claim_domain(9); print("held", flush=True); time.sleep(60)'],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == 'held'
        with pytest.raises(DomainBusyError):
            claim_domain(9)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
    deadline = time.monotonic() + 5.0
    while True:   # the kernel drops the flock as the process is reaped
        try:
            claim_domain(9).release()
            break
        except DomainBusyError:
            assert time.monotonic() < deadline, 'domain 9 still held after its holder died'
            time.sleep(0.05)


def test_every_domain_taken_is_a_clear_error() -> None:
    claims = [claim_domain(i) for i in range(1, 102)]
    try:
        with pytest.raises(DomainBusyError, match='every ROS domain'):
            claim_domain()
    finally:
        for c in claims:
            c.release()


def test_a_pick_among_given_ids_takes_only_a_free_one_of_them() -> None:
    """What each pytest-xdist worker does with its share (test/nodes/worker_domains.py)."""
    held = claim_domain()
    with claim_domain() as free:                          # two ids no one else holds
        ids = [held.domain_id, free.domain_id]
    try:
        with claim_domain(among=ids) as claim:
            assert claim.domain_id == ids[1]              # ids[0] is held: the other one
            with pytest.raises(DomainBusyError, match=r'every ROS domain of \d+, \d+ is'):
                claim_domain(among=ids)
        with pytest.raises(ConfigError, match='102'):
            claim_domain(among=[102])
    finally:
        held.release()
