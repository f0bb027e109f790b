# SPDX-License-Identifier: Apache-2.0
"""can_bridge + wheel_emulator in one process, one executor, on python-can's virtual bus.

The hardware-free wheel: python-can's ``virtual`` interface connects buses of one process
only, so the bridge and the emulated device share this process (STYLE R15: co-located
nodes share one executor). Each node keeps its own name and parameters (``can_bridge:``,
``wheel_emulator:`` in a ``--params-file``); both default to ``interface: virtual``,
``channel: driver_sim``. Topics are those of the two nodes.
"""

from __future__ import annotations

from driver_sim.nodes.can_bridge_node import CanBridgeNode
from driver_sim.nodes.common import run_nodes
from driver_sim.nodes.wheel_emulator_node import WheelEmulatorNode

VIRTUAL_BUS = {'interface': 'virtual', 'channel': 'driver_sim'}


def main(args: list[str] | None = None) -> None:
    """``ros2 run driver_sim can_bridge_emulated``."""
    run_nodes([lambda: WheelEmulatorNode(bus_defaults=VIRTUAL_BUS),
               lambda: CanBridgeNode(bus_defaults=VIRTUAL_BUS)], 'can_bridge_emulated', args)
