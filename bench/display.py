# SPDX-License-Identifier: Apache-2.0
"""Driver display benchmark: software-renderer frames/s and state-to-frame latency; one JSON line.

1. ``fps``: the offscreen software renderer (p3tinydisplay) drawing a 4 km Table 5.1 road
   from a car moving at 30 m/s, unpaced (``taskMgr.step`` back to back), at 800x450 and
   1280x720 side by side (each size in its own process: ShowBase is one per process).
2. ``latency``: the installed ``driver_display`` node (offscreen 800x450, 60 Hz) in its own
   process; this process publishes the road, a trial start and ``vehicle_state`` at 500 Hz
   stamped with the wall clock, and reads the node's ``frame_timing`` (after a 2 s
   warm-up): the state age at presentation (state stamp -> frame presented) p50/p95/p99,
   the frame rate, and the publisher's own gaps (a starved publisher ages every frame).

Targets (reported, not asserted): >= 50 frames/s at 800x450 in software; p95 <= 30 ms.
Run from the repository root after ``make setup``:
``.venv/bin/python bench/display.py [--duration-s 10] [--png DIR]`` (``--png`` also saves
the README's renders there).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

TARGETS = {'fps_800x450_min': 50.0, 'latency_p95_ms_max': 30.0}


def _fps_child(width: int, height: int, frames: int, png_dir: str) -> None:
    from driver_sim.core.road_generators import curve_180, random_road
    from driver_sim.display.camera import ViewState, eye_pose
    from driver_sim.display.engine import Engine
    from driver_sim.display.params import DisplayParams
    from driver_sim.display.scene import build_scene
    from driver_sim.display.view import tree_rng

    p = DisplayParams(display='offscreen', width_px=width, height_px=height)
    engine = Engine(p)
    road = random_road(4000.0, rng=np.random.default_rng(2))
    t0 = time.perf_counter()
    engine.set_scene(build_scene(road, p, rng=tree_rng(2)))

    def show(s: float, speed: float = 30.0) -> None:
        x, y = road.position_at(s)
        st = ViewState(0.0, 0, 0, float(x), float(y), float(road.heading_at(s)), speed_mps=speed)
        engine.show(eye_pose(st, p), speed, 0, None, s)

    show(100.0)
    engine.render()
    ready_s = time.perf_counter() - t0
    times, grab = [], []
    for k in range(frames):
        show(100.0 + 30.0 * k / 60.0)
        a = time.perf_counter()
        engine.render()
        b = time.perf_counter()
        engine.grab()
        times.append(b - a)
        grab.append(time.perf_counter() - a)
    out = {'fps': round(1.0 / float(np.mean(times)), 1),
           'frame_ms_mean': round(1e3 * float(np.mean(times)), 2),
           'frame_ms_p95': round(1e3 * float(np.percentile(times, 95)), 2),
           'with_readback_ms_p95': round(1e3 * float(np.percentile(grab, 95)), 2),
           'first_frame_ready_s': round(ready_s, 3)}
    if png_dir:
        from panda3d.core import Filename
        shots = {'display_straight': (road, 100.0, 27.0)}
        bend = curve_180(150.0, 3.5, direction=1)
        shots['display_bend'] = (bend, bend.metadata['straight_in_m'] - 10.0, 22.0)
        for name, (r, s, v) in shots.items():
            road = r
            engine.set_scene(build_scene(r, p, rng=tree_rng(5)))
            show(s, v)
            engine.render()
            engine.base.win.saveScreenshot(Filename.fromOsSpecific(
                str(Path(png_dir) / f'{name}.png')))
        engine.show(None, 0.0, 0, 'Next trial: 3\n\n2')
        engine.render()
        engine.base.win.saveScreenshot(Filename.fromOsSpecific(
            str(Path(png_dir) / 'display_next_trial.png')))
    engine.close()
    print(json.dumps(out))


def _fps(width: int, height: int, frames: int, png_dir: str = '') -> dict[str, float]:
    out = subprocess.run([sys.executable, __file__, '--fps-child', str(width), str(height),
                          str(frames), png_dir], capture_output=True, text=True, timeout=600,
                         check=False)
    if out.returncode != 0:
        raise SystemExit(f'fps child {width}x{height} failed:\n{out.stderr[-3000:]}')
    return json.loads(out.stdout.strip().splitlines()[-1])


def _latency(duration_s: float) -> dict[str, float]:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from driver_sim.core.road_generators import random_road
    from driver_sim.experiment.domains import claim_domain
    from driver_sim.experiment.processes import executable, isolated_env
    from driver_sim.nodes import convert
    from driver_sim.nodes.common import message_class, qos_profile
    from driver_sim.topics import topic
    from driver_sim.trial_info import TrialInfo

    road = random_road(4000.0, rng=np.random.default_rng(2))
    with claim_domain() as claim, tempfile.TemporaryDirectory() as tmp:
        env = isolated_env(claim.domain_id, Path(tmp))
        os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                               'FASTRTPS_DEFAULT_PROFILES_FILE')})
        ctx = Context()
        rclpy.init(context=ctx, domain_id=claim.domain_id)
        node = Node('display_bench', context=ctx)

        def pub(name: str):  # noqa: ANN202
            t = topic(name)
            return node.create_publisher(message_class(t.type), t.name,
                                         qos_profile(t.qos, 'realtime'))

        road_pub, trial_pub, state_pub = pub('road'), pub('trial'), pub('vehicle_state')
        now = time.time()
        road_pub.publish(convert.road_msg(road, trial_index=0, vehicle_width_m=2.0, t_s=now))
        trial_pub.publish(convert.trial_event(TrialInfo(trial_index=0, trial_count=1,
                                                        road_seed=2, start_time_s=now),
                                              event='start'))
        timing: list = []
        t = topic('frame_timing')
        node.create_subscription(message_class(t.type), t.name, timing.append,
                                 qos_profile(t.qos, 'realtime'))
        log = open(Path(tmp) / 'display.log', 'wb')     # noqa: SIM115
        proc = subprocess.Popen(
            [executable('driver_display'), '--ros-args', '-p', 'display:=offscreen',
             '-p', 'width_px:=800', '-p', 'height_px:=450'], env=env, stdout=log,
            stderr=subprocess.STDOUT, start_new_session=True)
        stop = threading.Event()
        t0 = time.monotonic()

        sent_s: list[float] = []

        def publish_states() -> None:                    # 500 Hz, stamped with wall time
            k, period = 0, 0.002
            nxt = time.monotonic()
            while not stop.is_set():
                s = 30.0 * (time.monotonic() - t0)
                x, y = road.position_at(s % 3500.0)
                st = np.array([float(x), float(y), float(road.heading_at(s % 3500.0)),
                               0.0, 0.0, 30.0])
                sent_s.append(time.time())
                state_pub.publish(convert.vehicle_state(
                    st, t_s=sent_s[-1], trial_index=0, tick=k, steer_rad=0.0,
                    throttle=0.0, accel_mps2=0.0, stale=False, done=False))
                k += 1
                nxt += period
                time.sleep(max(0.0, nxt - time.monotonic()))

        thread = threading.Thread(target=publish_states, daemon=True)
        thread.start()
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        try:
            end = time.monotonic() + 120.0
            while not any(math.isfinite(m.state_age_s) for m in timing):
                if time.monotonic() > end or proc.poll() is not None:
                    raise SystemExit('driver_display gave no frame timing:\n'
                                     + (Path(tmp) / 'display.log').read_text()[-3000:])
                executor.spin_once(timeout_sec=0.05)
            warm = time.monotonic() + 2.0               # start-up: discovery, first scene
            while time.monotonic() < warm:
                executor.spin_once(timeout_sec=0.05)
            first = len(timing)
            end = time.monotonic() + duration_s
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
        finally:
            stop.set()
            thread.join()
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                proc.wait(timeout=20)
            executor.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=ctx)
            log.close()
    got = [m for m in timing[first:] if math.isfinite(m.state_age_s)]
    age = np.array([m.state_age_s for m in got]) * 1e3
    stamps = np.array([convert.seconds(m.header.stamp) for m in got])
    interval = np.diff(stamps) * 1e3
    return {'frames': len(got), 'loop_hz': round((len(got) - 1) / float(np.ptp(stamps)), 1),
            'latency_ms_p50': round(float(np.percentile(age, 50)), 2),
            'latency_ms_p95': round(float(np.percentile(age, 95)), 2),
            'latency_ms_p99': round(float(np.percentile(age, 99)), 2),
            'frame_interval_ms_p95': round(float(np.percentile(interval, 95)), 2),
            'frame_interval_ms_max': round(float(interval.max()), 2),
            # the publisher's own gaps: a starved publisher ages every frame after it
            'publisher_hz': round((len(sent_s) - 1) / float(np.ptp(sent_s)), 1),
            'publisher_gap_ms_p99': round(1e3 * float(np.percentile(np.diff(sent_s), 99)), 2),
            'publisher_gap_ms_max': round(1e3 * float(np.diff(sent_s).max()), 2)}


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == '--fps-child':
        _fps_child(int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]),
                   sys.argv[5] if len(sys.argv) > 5 else '')
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--frames', type=int, default=300)
    ap.add_argument('--duration-s', type=float, default=10.0)
    ap.add_argument('--png', default='', help='also save the README renders in this directory')
    args = ap.parse_args()
    small = _fps(800, 450, args.frames, args.png)
    large = _fps(1280, 720, args.frames)
    latency = _latency(args.duration_s)
    print(json.dumps({
        'bench': 'display', 'machine': platform.machine(), 'cpus': os.cpu_count(),
        'load_1min': round(os.getloadavg()[0], 2),
        'fps_800x450': small, 'fps_1280x720': large, 'latency_800x450_60hz': latency,
        'targets': TARGETS,
        'meets': {'fps_800x450': small['fps'] >= TARGETS['fps_800x450_min'],
                  'latency_p95': latency['latency_ms_p95'] <= TARGETS['latency_p95_ms_max']}}))


if __name__ == '__main__':
    main()
