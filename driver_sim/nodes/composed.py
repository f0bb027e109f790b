# SPDX-License-Identifier: Apache-2.0
"""``main`` of a process that runs several nodes on one executor (STYLE R15).

The same life cycle as ``common.run_node``: build every node, spin one executor with
spin_once in a loop that watches SIGINT/SIGTERM, exit 2 on bad configuration, and on the
way out call each node's ``close()`` (if any) before destroying it, in reverse order.
"""

from __future__ import annotations

import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from driver_sim.errors import DriverSimError
from driver_sim.nodes.common import make_executor

__all__ = ['run_nodes']


def run_nodes(factories: Sequence[Callable[[], Node]], name: str,
              args: list[str] | None = None) -> None:
    """Build the nodes of `factories` in order and spin them on one executor.

    Parameters
    ----------
    factories : sequence of callable
        Each builds one node (after ``rclpy.init``).
    name : str
        Process name for messages.
    args : list of str, optional
        Command line (``--ros-args ...``); a ``--params-file`` keyed by node name reaches
        each node.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    nodes: list[Node] = []
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except DriverSimError as err:
        print(f'[{name}] fatal: {err}', file=sys.stderr, flush=True)
        code = 2
    except Exception:
        traceback.print_exc()
        code = 1
    finally:
        for node in reversed(nodes):
            closer = getattr(node, 'close', None)
            if closer is not None:
                closer()
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)
