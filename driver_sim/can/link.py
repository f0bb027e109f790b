# SPDX-License-Identifier: Apache-2.0
"""A python-can bus that survives its faults: own receive thread, send retries, reopening.

The receive thread never dies: an exception from the interface is counted and, after
``reopen_after_errors`` in a row (or at once if the bus reports itself closed), the bus is
shut down and reopened with exponential back-off until the interface is back. A send
that fails (transmit buffer full, ...) is retried with back-off and counted; a send while
the bus is down is counted as skipped. Error frames are counted, never delivered, and so
are echoes of our own frames (udp_multicast loops every frame back to its sender): a
received frame equal to one of the last ``ECHO_WINDOW`` sent is an echo.

Any python-can interface works (socketcan, pcan, kvaser, vector, virtual, udp_multicast,
...): the bus is made by ``can.Bus(interface=..., channel=..., bitrate=..., **kwargs)``,
or by a `bus_factory` given by the caller.
"""

from __future__ import annotations

import collections
import contextlib
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import can

from driver_sim.core.param_meta import param
from driver_sim.errors import ConfigError

__all__ = ['ECHO_WINDOW', 'LINK_COUNTERS', 'BusConfig', 'CanLink', 'open_bus']

#: Counters of CanLink.counts.
LINK_COUNTERS = ('rx_frames', 'tx_frames', 'echo_frames', 'bus_errors', 'error_frames',
                 'handler_errors', 'send_retries', 'send_failures', 'send_skipped',
                 'open_failures', 'reopens')
#: Recent sent frames remembered to recognise their echoes: 1 s of the device's 1000+
#: frames/s. 32 (64 ms of torque frames) let the echoes of a receive thread running late on
#: a loaded host fall out of it and count as foreign frames (571 in a test beside a hog).
ECHO_WINDOW = 1024


@dataclass(frozen=True)
class BusConfig:
    """How to open the bus and how hard to try.

    Attributes
    ----------
    interface : str
        python-can interface name (``socketcan``, ``pcan``, ``kvaser``, ``vector``,
        ``virtual``, ``udp_multicast``, ...).
    channel : str
        Interface channel (``can0``, ``PCAN_USBBUS1``, ``0``, ``239.74.163.2``, ...).
    bitrate : int
        [bit/s]; 0 leaves it to the interface (or its configuration file).
    kwargs : mapping
        Extra keyword arguments of the interface (e.g. ``{"fd": false}``).
    receive_timeout_s : float
        Longest block in ``recv`` [s]; bounds how fast close() returns.
    send_timeout_s : float
        Timeout passed to ``send`` [s] (never None: a full queue must not block the loop).
    send_retries : int
        Extra attempts after a failed send.
    send_backoff_s : float
        Wait before the first retry [s]; doubles per retry.
    reopen_after_errors : int
        Consecutive receive errors that mean the interface is gone.
    reopen_backoff_s, reopen_backoff_max_s : float
        First and longest wait between reopen attempts [s].
    """

    interface: str = param('socketcan', unit='', doc='python-can interface: socketcan, pcan, '
                           'kvaser, vector, virtual, udp_multicast, ...')
    channel: str = param('can0', unit='', doc='interface channel (can0, PCAN_USBBUS1, '
                         '239.74.163.2, ...)')
    bitrate: int = param(500000, unit='bit/s', doc='bit rate; 0: the interface default',
                         range=(0, 8000000))
    kwargs: Mapping[str, Any] = param(unit='', doc='extra interface keyword arguments, JSON '
                                      'object', default_factory=dict)
    receive_timeout_s: float = param(0.05, unit='s', doc='longest recv block',
                                     range=(0.001, 1.0))
    send_timeout_s: float = param(0.0005, unit='s', doc='send timeout', range=(0.0, 0.1))
    send_retries: int = param(3, unit='-', doc='retries of a failed send', range=(0, 100))
    send_backoff_s: float = param(0.0001, unit='s', doc='first retry back-off, doubling',
                                  range=(0.0, 0.1))
    reopen_after_errors: int = param(3, unit='-', doc='receive errors in a row that reopen '
                                     'the bus', range=(1, 1000))
    reopen_backoff_s: float = param(0.05, unit='s', doc='first reopen back-off, doubling',
                                    range=(0.0, 60.0))
    reopen_backoff_max_s: float = param(2.0, unit='s', doc='longest reopen back-off',
                                        range=(0.0, 600.0))

    def __post_init__(self) -> None:
        if not self.interface:
            raise ConfigError('interface must name a python-can interface, e.g. socketcan, '
                              'pcan, kvaser, vector, virtual, udp_multicast')
        for name in ('receive_timeout_s', 'send_timeout_s', 'send_backoff_s',
                     'reopen_backoff_s', 'reopen_backoff_max_s'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f'{name} must be finite and >= 0, got {v!r}')
        if self.send_retries < 0 or self.reopen_after_errors < 1 or self.bitrate < 0:
            raise ConfigError('send_retries must be >= 0, reopen_after_errors >= 1 and '
                              f'bitrate >= 0; got {self.send_retries}, '
                              f'{self.reopen_after_errors}, {self.bitrate}')


def open_bus(config: BusConfig) -> can.BusABC:
    """``can.Bus`` of `config`.

    Parameters
    ----------
    config : BusConfig
        Interface, channel, bitrate and extra arguments.

    Returns
    -------
    can.BusABC
        The open bus.

    Raises
    ------
    ConfigError
        If python-can has no such interface or cannot load its driver library: retrying
        cannot help, the installation or the parameter must change.
    can.CanError, OSError
        If the interface exists but cannot be opened now (unplugged, down, busy).
    """
    kwargs = dict(config.kwargs)
    if config.bitrate:
        kwargs.setdefault('bitrate', int(config.bitrate))
    try:
        return can.Bus(interface=config.interface, channel=config.channel, **kwargs)
    except (can.CanInterfaceNotImplementedError, NotImplementedError) as err:
        raise ConfigError(f'CAN interface {config.interface!r} is not usable: {err}; valid '
                          f'interfaces: {", ".join(sorted(can.VALID_INTERFACES))} (and '
                          'the vendor driver must be installed)') from err


class CanLink:
    """Own a bus: a receive thread delivering frames, and a thread-safe `send`.

    Parameters
    ----------
    config : BusConfig
        The bus.
    on_frame : callable
        Called on the receive thread with each received data frame.
    bus_factory : callable, optional
        Opens the bus (default `open_bus`); must raise to signal "not available now".
    on_event : callable, optional
        Called with a line of text on faults and recoveries (for the node's log).

    Attributes
    ----------
    counts : dict
        LINK_COUNTERS -> int.
    last_error : str
        The latest fault, for diagnostics.
    """

    def __init__(self, config: BusConfig, on_frame: Callable[[can.Message], None], *,
                 bus_factory: Callable[[BusConfig], can.BusABC] | None = None,
                 on_event: Callable[[str], None] | None = None) -> None:
        self.config = config
        self._on_frame = on_frame
        self._factory = bus_factory or open_bus
        self._say = on_event or (lambda _text: None)
        self._bus: can.BusABC | None = None
        self._lock = threading.Lock()          # guards _bus replacement, not I/O
        self._send_lock = threading.Lock()
        self._sent: collections.deque[tuple[int, bytes]] = collections.deque(maxlen=ECHO_WINDOW)
        self._sent_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._rx_loop, daemon=True,
                                        name=f'can-rx {config.interface}:{config.channel}')
        self.counts = dict.fromkeys(LINK_COUNTERS, 0)
        self.last_error = ''
        self._backoff_s = config.reopen_backoff_s
        self._next_open_s = 0.0

    # -- life cycle ---------------------------------------------------------------
    def start(self) -> None:
        """Open the bus (a failure leaves it to the reopen loop) and start receiving.

        Raises
        ------
        ConfigError
            If the interface does not exist or its driver is not installed.
        """
        self._try_open(first=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the receive thread and shut the bus down."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(self.config.receive_timeout_s + 1.0)
        self._drop_bus()

    @property
    def is_open(self) -> bool:
        """The bus is open (not waiting to be reopened)."""
        return self._bus is not None

    @property
    def state(self) -> str:
        """``ACTIVE``/``PASSIVE``/``ERROR`` (python-can BusState) when open, else ``DOWN``."""
        bus = self._bus
        if bus is None:
            return 'DOWN'
        try:
            return str(bus.state.name)
        except Exception:   # some interfaces cannot tell
            return 'UNKNOWN'

    @property
    def bus(self) -> can.BusABC | None:
        """The bus object now open (None while down)."""
        return self._bus

    # -- opening ------------------------------------------------------------------
    def _try_open(self, *, first: bool = False) -> None:
        try:
            bus = self._factory(self.config)
        except Exception as err:   # interface absent now: try again later
            if first and isinstance(err, ConfigError):
                raise              # no such interface: retrying cannot help
            self.counts['open_failures'] += 1
            self._fault(f'cannot open {self.config.interface}:{self.config.channel}: {err}')
            self._next_open_s = time.monotonic() + self._backoff_s
            self._backoff_s = min(self._backoff_s * 2.0 or 0.001,
                                  self.config.reopen_backoff_max_s)
            return
        with self._lock:
            self._bus = bus
        self._backoff_s = self.config.reopen_backoff_s
        if not first:
            self.counts['reopens'] += 1
            self._say(f'reopened {self.config.interface}:{self.config.channel}')

    def _drop_bus(self) -> None:
        with self._lock:
            bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception as err:   # it is going away anyway
                self._fault(f'shutdown failed: {err}')

    def _fault(self, text: str) -> None:
        self.last_error = text
        with contextlib.suppress(Exception):   # a failing logger (shutdown) must not stop us
            self._say(text)

    @property
    def receiving(self) -> bool:
        """The receive thread is alive (False before start and after close)."""
        return self._thread.is_alive()

    # -- receiving ----------------------------------------------------------------
    def _rx_loop(self) -> None:
        state = {'errors_in_row': 0}
        while not self._stop.is_set():
            try:
                self._rx_once(state)
            except Exception as err:   # belt and braces: the loop itself never dies
                self.counts['handler_errors'] += 1
                self._fault(f'receive loop error ({type(err).__name__}): {err}')
                self._stop.wait(0.001)

    def _rx_once(self, state: dict[str, int]) -> None:
        bus = self._bus
        if bus is None:
            wait = self._next_open_s - time.monotonic()
            if wait > 0.0:
                self._stop.wait(min(wait, self.config.receive_timeout_s))
                return
            self._try_open()
            state['errors_in_row'] = 0
            return
        try:
            msg = bus.recv(self.config.receive_timeout_s)
        except Exception as err:   # any interface error: count, maybe reopen
            state['errors_in_row'] += 1
            self.counts['bus_errors'] += 1
            self._fault(f'receive error ({type(err).__name__}): {err}')
            closed = 'closed' in str(err).lower()
            if closed or state['errors_in_row'] >= self.config.reopen_after_errors:
                self._drop_bus()
                self._next_open_s = time.monotonic() + self._backoff_s
            else:
                self._stop.wait(0.001 * state['errors_in_row'])
            return
        state['errors_in_row'] = 0
        if msg is None:
            return
        if msg.is_error_frame:
            self.counts['error_frames'] += 1
            return
        key = (msg.arbitration_id, bytes(msg.data))
        with self._sent_lock:
            echo = key in self._sent
            if echo:
                self._sent.remove(key)
        if echo:
            self.counts['echo_frames'] += 1
            return
        self.counts['rx_frames'] += 1
        try:
            self._on_frame(msg)
        except Exception as err:   # a bug downstream must not stop reception
            self.counts['handler_errors'] += 1
            self._fault(f'frame handler failed ({type(err).__name__}): {err}')

    # -- sending ------------------------------------------------------------------
    def send(self, msg: can.Message) -> bool:
        """Send `msg`, retrying with back-off; returns whether it went out.

        Never raises: failures are counted (``send_retries``, ``send_failures``,
        ``send_skipped`` while the bus is down).
        """
        bus = self._bus
        if bus is None:
            self.counts['send_skipped'] += 1
            return False
        backoff = self.config.send_backoff_s
        with self._sent_lock:      # before sending: the echo can beat send()'s return
            self._sent.append((msg.arbitration_id, bytes(msg.data)))
        with self._send_lock:
            for attempt in range(self.config.send_retries + 1):
                try:
                    bus.send(msg, timeout=self.config.send_timeout_s)
                except Exception as err:   # buffer full, interface gone, ...
                    if attempt == self.config.send_retries:
                        self.counts['send_failures'] += 1
                        self._fault(f'send failed after {attempt + 1} attempts '
                                    f'({type(err).__name__}): {err}')
                        return False
                    self.counts['send_retries'] += 1
                    time.sleep(backoff)
                    backoff *= 2.0
                    continue
                self.counts['tx_frames'] += 1
                return True
        return False

