# SPDX-License-Identifier: Apache-2.0
"""CanLink on real python-can virtual buses: reception, retries, reopening, never dying."""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Iterator

import can
import pytest

from driver_sim.can.fault_injection import FaultPlan, faulty_bus_factory
from driver_sim.can.link import BusConfig, CanLink
from driver_sim.errors import ConfigError


def wait_until(cond: Callable[[], bool], timeout_s: float = 3.0, what: str = '') -> None:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f'timed out after {timeout_s} s: {what}')
        time.sleep(0.005)


@pytest.fixture
def channel() -> str:
    return f'link-{uuid.uuid4().hex[:8]}'


@pytest.fixture
def peer(channel: str) -> Iterator[can.BusABC]:
    bus = can.Bus(interface='virtual', channel=channel)
    yield bus
    bus.shutdown()


def _config(channel: str, **kw) -> BusConfig:
    return BusConfig(interface='virtual', channel=channel, reopen_backoff_s=0.01,
                     reopen_backoff_max_s=0.05, receive_timeout_s=0.01, **kw)


def _frame(i: int = 0) -> can.Message:
    return can.Message(arbitration_id=0x100, data=bytes([i % 256] * 8), is_extended_id=False)


def test_frames_both_ways(channel, peer):
    got: list[can.Message] = []
    link = CanLink(_config(channel), got.append)
    link.start()
    try:
        for i in range(20):
            peer.send(_frame(i))
        wait_until(lambda: len(got) == 20, what='20 frames')
        assert [m.data[0] for m in got] == list(range(20))
        assert link.send(_frame(7)) and peer.recv(1.0).data[0] == 7
        assert link.counts['rx_frames'] == 20 and link.counts['tx_frames'] == 1
        assert link.state == 'ACTIVE'
    finally:
        link.close()


def test_full_transmit_queue_is_retried_with_back_off_then_counted(channel):
    stuck = can.Bus(interface='virtual', channel=channel, rx_queue_size=2)  # never read
    link = CanLink(_config(channel, send_retries=2), lambda m: None)
    link.start()
    try:
        assert link.send(_frame()) and link.send(_frame())
        assert not link.send(_frame())                  # queue full: 1 try + 2 retries
        assert link.counts['send_retries'] == 2 and link.counts['send_failures'] == 1
        assert 'send failed after 3 attempts' in link.last_error
        stuck.recv(0.1)
        assert link.send(_frame())                      # room again: recovers by itself
    finally:
        link.close()
        stuck.shutdown()


def test_bus_closed_under_the_link_is_reopened(channel, peer):
    got: list[can.Message] = []
    link = CanLink(_config(channel), got.append)
    link.start()
    try:
        first = link.bus
        first.shutdown()                                # the interface went away
        wait_until(lambda: link.counts['reopens'] == 1, what='reopen')
        assert link.bus is not first and link.counts['bus_errors'] >= 1
        peer.send(_frame(3))
        wait_until(lambda: got, what='a frame after reopening')
    finally:
        link.close()


def test_unplugged_interface_is_retried_with_back_off_until_it_is_back(channel, peer):
    plan = FaultPlan()
    got: list[can.Message] = []
    link = CanLink(_config(channel), got.append, bus_factory=faulty_bus_factory(plan))
    link.start()
    try:
        plan.unplugged = True
        wait_until(lambda: link.counts['open_failures'] >= 2, what='failed reopens')
        assert not link.is_open and link.state == 'DOWN'
        assert not link.send(_frame()) and link.counts['send_skipped'] == 1
        plan.unplugged = False
        wait_until(lambda: link.is_open, what='back')
        assert link.counts['reopens'] == 1
        peer.send(_frame(9))
        wait_until(lambda: got and got[-1].data[0] == 9, what='frames again')
    finally:
        link.close()


def test_starting_with_the_device_unplugged_is_not_fatal(channel):
    plan = FaultPlan()
    plan.unplugged = True
    link = CanLink(_config(channel), lambda m: None, bus_factory=faulty_bus_factory(plan))
    link.start()
    try:
        assert not link.is_open
        plan.unplugged = False
        wait_until(lambda: link.is_open, what='opened later')
    finally:
        link.close()


def test_transient_receive_errors_are_counted_without_reopening(channel, peer):
    plan = FaultPlan()
    got: list[can.Message] = []
    link = CanLink(_config(channel), got.append, bus_factory=faulty_bus_factory(plan))
    link.start()
    try:
        plan.recv_errors = 2
        wait_until(lambda: link.counts['bus_errors'] == 2, what='2 receive errors')
        peer.send(_frame(1))
        wait_until(lambda: got, what='reception continues')
        assert link.counts['reopens'] == 0 and plan.opened == 1
        plan.recv_errors = 5                             # a run of them: reopen
        wait_until(lambda: link.counts['reopens'] == 1, what='reopen after 3 in a row')
    finally:
        link.close()


def test_a_failing_frame_handler_and_error_frames_do_not_stop_reception(channel, peer):
    seen: list[int] = []

    def handler(msg: can.Message) -> None:
        seen.append(msg.data[0])
        if msg.data[0] == 1:
            raise RuntimeError('bug downstream')

    link = CanLink(_config(channel), handler)
    link.start()
    try:
        peer.send(can.Message(is_error_frame=True, arbitration_id=0, data=b''))
        for i in range(3):
            peer.send(_frame(i))
        wait_until(lambda: len(seen) == 3, what='all frames')
        assert link.counts['handler_errors'] == 1 and link.counts['error_frames'] == 1
        assert 'bug downstream' in link.last_error
    finally:
        link.close()


def test_unknown_interface_is_a_config_error_at_start():
    link = CanLink(BusConfig(interface='no_such_can', channel='x'), lambda m: None)
    with pytest.raises(ConfigError, match="'no_such_can' is not usable.*valid interfaces"):
        link.start()


def test_bus_config_is_checked():
    with pytest.raises(ConfigError, match='send_retries must be >= 0'):
        BusConfig(send_retries=-1)
    with pytest.raises(ConfigError, match='interface must name'):
        BusConfig(interface='')


def test_echoes_of_our_own_frames_are_dropped_but_a_stranger_with_our_id_is_not(channel):
    own = can.Bus(interface='virtual', channel=channel, receive_own_messages=True)
    got: list[can.Message] = []
    link = CanLink(_config(channel), got.append, bus_factory=lambda c: own)
    link.start()
    try:
        assert link.send(_frame(5))                      # comes back, as udp_multicast does
        wait_until(lambda: link.counts['echo_frames'] == 1, what='the echo')
        stranger = can.Bus(interface='virtual', channel=channel)
        stranger.send(_frame(6))
        wait_until(lambda: got, what="the stranger's frame")
        stranger.shutdown()
        assert [m.data[0] for m in got] == [6]
    finally:
        link.close()
