# SPDX-License-Identifier: Apache-2.0
"""Fault drills: python-can's virtual bus with switches for the faults real hardware has.

`FaultyVirtualBus` is a real ``can.interfaces.virtual.VirtualBus`` (it talks to every other
virtual bus on its channel) whose `FaultPlan` can make it

- *unplugged*: opening raises CanInitializationError, receiving and sending raise
  CanOperationError, as a USB adapter pulled out does;
- raise CanOperationError from the next ``recv_errors`` receives (a driver hiccup);
- fail the next ``send_errors`` sends with "transmit buffer full".

Pass ``faulty_bus_factory(plan)`` as the ``bus_factory`` of CanLink, CanBridge or
WheelDevice (or of the nodes, in process) to rehearse what the bridge does.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import can
from can.interfaces.virtual import VirtualBus

from driver_sim.can.link import BusConfig

__all__ = ['FaultPlan', 'FaultyVirtualBus', 'faulty_bus_factory']


class FaultPlan:
    """Thread-safe fault switches shared by the buses a factory opens.

    Attributes
    ----------
    unplugged : bool
        The interface is gone.
    recv_errors, send_errors : int
        Receives / sends still to fail.
    opened : int
        Buses opened so far.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.unplugged = False
        self.recv_errors = 0
        self.send_errors = 0
        self.opened = 0

    def take(self, kind: str) -> bool:
        """Consume one pending ``recv`` or ``send`` error; True if there was one."""
        with self._lock:
            left = getattr(self, f'{kind}_errors')
            if left > 0:
                setattr(self, f'{kind}_errors', left - 1)
                return True
            return False


class FaultyVirtualBus(VirtualBus):
    """A VirtualBus that obeys a FaultPlan.

    Parameters
    ----------
    channel : str
        Virtual channel.
    plan : FaultPlan
        The switches.
    **kwargs
        As for VirtualBus.
    """

    def __init__(self, channel: Any, plan: FaultPlan, **kwargs: Any) -> None:
        if plan.unplugged:
            raise can.CanInitializationError(f'no device on {channel!r} (unplugged)')
        super().__init__(channel=channel, **kwargs)
        self.plan = plan
        with plan._lock:
            plan.opened += 1

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self.plan.unplugged:
            raise can.CanOperationError('device unplugged')
        if self.plan.take('recv'):
            raise can.CanOperationError('injected receive error')
        return super()._recv_internal(timeout)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send, unless the plan says unplugged or buffer full."""
        if self.plan.unplugged:
            raise can.CanOperationError('device unplugged')
        if self.plan.take('send'):
            raise can.CanOperationError('transmit buffer full (injected)')
        super().send(msg, timeout)


def faulty_bus_factory(plan: FaultPlan) -> Callable[[BusConfig], can.BusABC]:
    """A ``bus_factory`` opening FaultyVirtualBus on the config's channel.

    Parameters
    ----------
    plan : FaultPlan
        Shared by every bus it opens.

    Returns
    -------
    callable
        ``BusConfig -> FaultyVirtualBus``.
    """
    def factory(config: BusConfig) -> can.BusABC:
        return FaultyVirtualBus(config.channel, plan, **dict(config.kwargs))
    return factory
