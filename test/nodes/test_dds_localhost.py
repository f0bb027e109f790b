# SPDX-License-Identifier: Apache-2.0
"""The DDS ports of a running node are bound to 127.0.0.1, not to every interface.

With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone nothing is *sent* off the machine, but
Fast DDS binds its discovery and data sockets to 0.0.0.0, so they can be reached from the
network. The runner and the tests load ``experiment/dds/fastdds_localhost.xml``, which binds
them to the loopback address; this test lists the sockets of a real node process.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from driver_sim.experiment.processes import DDS_PROFILE

#: RTPS well-known ports (DDS-RTPS 2.5, section 9.6.2.3): PB + DG * domain + offset, with
#: PB 7400, DG 250, PG 2 per participant, d0 0 / d2 1 multicast, d1 10 / d3 11 unicast.
PB, DG, PG = 7400, 250, 2


def _rtps_ports(domain_id: int, participants: int = 32) -> set[int]:
    base = PB + DG * domain_id
    return {base, base + 1} | {base + off + PG * p for p in range(participants)
                               for off in (10, 11)}


def _udp_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every UDP socket process `pid` holds (Linux /proc)."""
    inodes = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        try:
            link = os.readlink(f'/proc/{pid}/fd/{fd}')
        except OSError:
            continue
        if link.startswith('socket:['):
            inodes.add(link[8:-1])
    out = []
    for line in Path('/proc/net/udp').read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            ip_hex, port_hex = fields[1].split(':')
            ip = '.'.join(str(int(ip_hex[i:i + 2], 16)) for i in (6, 4, 2, 0))
            out.append((ip, int(port_hex, 16)))
    return out


def test_the_profile_is_what_the_tests_and_runner_use():
    assert DDS_PROFILE.is_file()
    assert Path(os.environ['FASTRTPS_DEFAULT_PROFILES_FILE']).resolve() == DDS_PROFILE.resolve()


def test_a_node_binds_its_rtps_ports_to_loopback_only(nodes, probe, domain_id):
    p = nodes.start('road_server', '-p', 'kind:=straight')
    probe.spin_until(lambda: 'road_server' in probe.node.get_node_names(), 30.0,
                     'road_server to be discovered')   # discovery works through loopback
    rtps = _rtps_ports(domain_id)
    deadline = time.monotonic() + 10.0
    while True:
        socks = _udp_sockets(p.pid)
        well_known = [(a, port) for a, port in socks if port in rtps]
        if len(well_known) >= 2 or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert len(well_known) >= 2, f'no RTPS unicast ports among {socks}'
    assert all(a == '127.0.0.1' for a, _ in well_known), \
        f'RTPS ports bound beyond loopback: {well_known}'
