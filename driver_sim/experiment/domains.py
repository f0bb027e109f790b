# SPDX-License-Identifier: Apache-2.0
"""Claim a ROS_DOMAIN_ID on this machine so two runs never share one.

A claim is an exclusive ``flock`` on ``<lock_dir>/domain_<id>.lock``; the kernel drops it
when the claiming process exits (even by SIGKILL), so a crashed run never leaves a domain
taken. Every run of the experiment runner and every node test claims its domain.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import tempfile
from collections.abc import Iterable
from pathlib import Path

from driver_sim.errors import ConfigError, DriverSimError

__all__ = ['DOMAIN_ID_MAX', 'DomainBusyError', 'DomainClaim', 'check_domain_id',
           'claim_domain']

#: Highest ROS_DOMAIN_ID whose DDS ports stay below Linux's ephemeral range
#: (ROS 2 docs, "The ROS_DOMAIN_ID": 0-101 are safe on Linux).
DOMAIN_ID_MAX = 101


class DomainBusyError(DriverSimError, RuntimeError):
    """The ROS_DOMAIN_ID asked for is claimed by another run on this machine."""


def _lock_dir() -> Path:
    d = Path(os.environ.get('DRIVER_SIM_DOMAIN_LOCK_DIR',
                            Path(tempfile.gettempdir()) / 'driver_sim_domains'))
    d.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(OSError):
        d.chmod(0o1777)   # shared by every user of the machine, as /tmp is
    return d


def check_domain_id(domain_id: object) -> int:
    """`domain_id` as an int in 0..DOMAIN_ID_MAX, or ConfigError saying why.

    Parameters
    ----------
    domain_id : object
        The id given (a CLI value, a session key).

    Returns
    -------
    int
        The id.

    Raises
    ------
    ConfigError
        If it is not an integer in 0..101.
    """
    if isinstance(domain_id, bool) or not isinstance(domain_id, int) \
            or not 0 <= domain_id <= DOMAIN_ID_MAX:
        raise ConfigError(f'ROS domain id must be an integer in 0..{DOMAIN_ID_MAX}, got '
                          f'{domain_id!r}: higher ids put DDS ports in the ephemeral range '
                          'on Linux; leave it out to get a free one')
    return domain_id


class DomainClaim:
    """A held claim on one domain id; `release` (or process exit) gives it back."""

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id, self._fd = domain_id, fd

    def release(self) -> None:
        """Give the domain back (idempotent)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __repr__(self) -> str:
        return f'DomainClaim({self.domain_id}, held={self._fd >= 0})'


def _try(domain_id: int) -> DomainClaim | None:
    path = _lock_dir() / f'domain_{domain_id}.lock'
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f'{os.getpid()}\n'.encode())
    return DomainClaim(domain_id, fd)


def claim_domain(domain_id: int | None = None, *,
                 among: Iterable[int] | None = None) -> DomainClaim:
    """Claim `domain_id`, or a free random one in 1..101 (or of `among`) when None.

    Parameters
    ----------
    domain_id : int, optional
        The id wanted; None picks a free one at random.
    among : iterable of int, optional
        With no `domain_id`: pick only from these ids (e.g. one test worker's share).

    Returns
    -------
    DomainClaim
        Held until released or this process exits.

    Raises
    ------
    ConfigError
        On an id outside 0..101.
    DomainBusyError
        If the id asked for (or every id, when None) is claimed by another run.
    """
    if domain_id is not None:
        claim = _try(check_domain_id(domain_id))
        if claim is None:
            raise DomainBusyError(
                f'ROS domain {domain_id} is in use by another driver_sim run on this machine '
                f'(lock {_lock_dir() / f"domain_{domain_id}.lock"}); pick another '
                '--domain-id or leave it out to get a free one')
        return claim
    ids = (list(range(1, DOMAIN_ID_MAX + 1)) if among is None
           else [check_domain_id(i) for i in among])
    random.SystemRandom().shuffle(ids)
    for i in ids:
        claim = _try(i)
        if claim is not None:
            return claim
    which = f'1..{DOMAIN_ID_MAX}' if among is None else f'of {", ".join(map(str, ids))}'
    raise DomainBusyError(f'every ROS domain {which} is claimed on this machine; '
                          'wait for other runs to end')
