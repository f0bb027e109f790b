# SPDX-License-Identifier: Apache-2.0
"""Replay: frame times, the overlay, and ``driver-sim replay`` end to end (offscreen).

The command runs in subprocesses (ShowBase is one per process and the session's engine
holds this one): two renders of one bag to PNGs give the same bytes and the expected
frame count; the MP4 decodes back (PyAV) to that count and size; bad inputs exit 2 with
one line, before any engine is opened (so in-process).
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import RENDER_PARAMS

from driver_sim.cli import main
from driver_sim.core.road_generators import straight_road
from driver_sim.display.replay import (
    OverlaySample,
    Replay,
    ReplayParams,
    ReplayTrack,
    frame_times,
    overlay_layout,
    overlay_text,
    replay_display_params,
)
from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.io.trial_data import load_trial

REPO = Path(__file__).resolve().parents[2]
#: Rendered frames are small: the tests are about frames, not pixels per frame.
SIZE = ('--width', '320', '--height', '180')


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2 s simulated drive (driver samples at 20 Hz) into a left bend, as a bag."""
    out = tmp_path_factory.mktemp('replay') / 'bag'
    assert main(['simulate', '--road', 'curve_180', '--radius-m', '94', '--speed-mps', '20',
                 '--duration-s', '2', '--out', str(out), '--json']) == 0
    return out


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    """``driver-sim`` in its own process (stderr a pipe: not a terminal)."""
    env = {**os.environ, 'PYTHONPATH': str(REPO)}
    return subprocess.run([sys.executable, '-m', 'driver_sim.cli', *argv], capture_output=True,
                          text=True, env=env, cwd=REPO, timeout=600, check=False)


def _straight_track(n: int = 41, period_s: float = 0.05, out_from: int | None = None,
                    ) -> ReplayTrack:
    """States along a straight road at 25 m/s; the buzzer on from sample `out_from`."""
    road = straight_road(2000.0, 3.5)
    t = np.arange(n) * period_s
    x = 300.0 + 25.0 * t
    vs = {'time_s': t, 'tick': np.arange(n), 'x_m': x, 'y_m': np.zeros(n),
          'yaw_rad': np.zeros(n), 'lateral_velocity_mps': np.zeros(n),
          'yaw_rate_radps': np.zeros(n), 'speed_mps': np.full(n, 25.0),
          'steer_wheel_angle_rad': np.linspace(0.0, 0.2, n)}
    out = np.zeros(n, bool)
    if out_from is not None:
        out[out_from:] = True
    le = {'time_s': t, 'lateral_error_m': np.linspace(0.0, 1.0, n), 'lane_departure': out}
    return ReplayTrack.from_streams(road, 3, 0, vs, le)


# -- frame times, overlay values, inputs (no renderer) -------------------------------------
def test_frame_times_step_by_the_frame_period_from_start_to_the_last_state():
    t = frame_times(100.0, 102.95, ReplayParams(fps_hz=30.0))
    assert t.size == 89 and t[0] == 100.0                  # floor(2.95 * 30) + 1
    np.testing.assert_allclose(np.diff(t), 1 / 30)
    part = frame_times(100.0, 102.95, ReplayParams(fps_hz=50.0, start_s=0.5, end_s=1.5))
    assert part.size == 51 and part[0] == pytest.approx(100.5)
    assert part[-1] == pytest.approx(101.5)
    with pytest.raises(ConfigError, match='start_s 5 s is past the end of the recording'):
        frame_times(100.0, 102.95, ReplayParams(start_s=5.0))
    with pytest.raises(ConfigError, match='end_s must be >= start_s'):
        ReplayParams(start_s=2.0, end_s=1.0)
    with pytest.raises(ConfigError, match='fps_hz must be in'):
        ReplayParams(fps_hz=0.0)


def test_the_overlay_interpolates_the_error_and_steer_and_holds_the_buzzer():
    track = _straight_track(out_from=20)                     # out of lane from t = 1.0 s
    s = OverlaySample.at(track, 0.975)
    assert s.time_s == pytest.approx(0.975)
    assert s.lateral_error_m == pytest.approx(0.975 / 2.0)
    assert s.steer_wheel_angle_rad == pytest.approx(0.2 * 0.975 / 2.0)
    assert s.buzzer is False                                 # held, not blended
    assert OverlaySample.at(track, 1.0).buzzer is True
    assert overlay_text(OverlaySample(1.5, -0.25, math.radians(-12.0), True)) == (
        'time 1.50 s\ne_y -0.25 m\nsteer -12.0 deg\nbuzzer ON')
    assert overlay_text(OverlaySample(0.0, None, 0.0, None)).endswith('e_y n/a\n'
                                                                      'steer +0.0 deg\n'
                                                                      'buzzer n/a')


def test_a_track_needs_the_road_and_the_vehicle_states_and_unwraps_yaw():
    ok = _straight_track()
    with pytest.raises(BagFormatError, match='x has no road message: replay draws the scene'):
        ReplayTrack.from_streams(None, 1, 0, ok.states, source='x')
    with pytest.raises(BagFormatError, match='x has no vehicle_state messages'):
        ReplayTrack.from_streams(ok.road, 1, 0, None, source='x')
    yaw = np.array([3.1, -3.1, -3.0])                        # across +-pi
    wrapped = {**{k: v[:3] for k, v in ok.states.items()}, 'yaw_rad': yaw}
    t = ReplayTrack.from_streams(ok.road, 1, 0, wrapped)
    assert np.all(np.diff(t.states['yaw_rad']) > 0) and t.states['yaw_rad'][1] > math.pi


def test_the_replay_shows_the_recorded_view_at_the_videos_size():
    d = replay_display_params({'eye_height_m': 1.5, 'hfov_rad': 1.0, 'speed_unit': 'm/s',
                               'display': 'window', 'width_px': 1920, 'frame_rate_hz': 60.0},
                              width_px=640, height_px=360, fps_hz=25.0)
    assert (d.display, d.width_px, d.height_px, d.frame_rate_hz) == ('offscreen', 640, 360, 25)
    assert (d.eye_height_m, d.hfov_rad, d.speed_unit) == (1.5, 1.0, 'm/s')


# -- rendering in process (the session's engine, 800x450) -----------------------------------
def test_the_overlay_draws_inside_its_box_only_and_lights_the_buzzer_lamp(engine):
    track = _straight_track(out_from=10)                     # buzzer on from 0.5 s
    shown = {}
    try:
        for overlay in (False, True):
            replay = Replay(track, ReplayParams(fps_hz=10.0, end_s=1.0, overlay=overlay),
                            RENDER_PARAMS)
            shown[overlay] = list(replay.frames(engine))
    finally:
        engine.hud(None)                                     # the session's engine, shared
    layout = overlay_layout(RENDER_PARAMS.width_px, RENDER_PARAMS.height_px)
    box = layout.contains(shown[True][0].shape)
    for plain, over in zip(shown[False], shown[True]):
        assert np.array_equal(plain[~box], over[~box])       # the scene is untouched
        assert np.mean(np.any(plain[box] != over[box], axis=1)) > 0.3
    lx, ly = layout.lamp_px_xy()
    x, y = lx + layout.lamp_px // 2, ly + layout.lamp_px // 2
    before, after = shown[True][0][y, x], shown[True][-1][y, x]
    assert after[0] > 180 and after[1] < 60, after          # red: out of lane
    assert abs(int(before[0]) - int(before[1])) < 10, before  # grey: in the lane


def test_each_frame_shows_the_speed_interpolated_at_its_time(engine):
    """Speed ramps 10 -> 30 m/s between two states 1 s apart; at 0.25 s the needle reads 15."""
    from render_helpers import needle_speed_mps
    base = _straight_track(n=2, period_s=1.0)
    states = {**base.states, 'speed_mps': np.array([10.0, 30.0])}
    track = ReplayTrack.from_streams(base.road, 3, 0, states)
    frames = list(Replay(track, ReplayParams(fps_hz=4.0), RENDER_PARAMS).frames(engine))
    assert len(frames) == 5
    radius_px = engine.dial_radius * RENDER_PARAMS.height_px / 2
    got = [needle_speed_mps(f, engine.needle_px(), radius_px, engine.dial) for f in frames]
    np.testing.assert_allclose(got, [10.0, 15.0, 20.0, 25.0, 30.0], rtol=0.02)
    assert [engine.tag.read(f) for f in frames] == [0, 1, 2, 3, 4]


# -- the command --------------------------------------------------------------------------
def _hashes(directory: Path) -> list[str]:
    return [hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(directory.glob('*.png'))]


@pytest.fixture(scope='module')
def pngs(bag, tmp_path_factory):
    """The bag's first second rendered twice to PNGs, each in its own process."""
    root = tmp_path_factory.mktemp('pngs')
    runs = []
    for k in range(2):
        out = _cli('replay', str(bag), '--frames', str(root / f'f{k}'), '--end-s', '1',
                   *SIZE)
        assert out.returncode == 0, out.stderr
        runs.append(out)
    return root, runs


def test_replay_to_pngs_gives_the_frame_count_and_the_same_frames_twice(bag, pngs):
    root, runs = pngs
    stamps = load_trial(bag, topics=('vehicle_state',)).stream('vehicle_state')['time_s']
    assert stamps[-1] - stamps[0] > 1.0
    hashes = [_hashes(root / f'f{k}') for k in range(2)]
    assert len(hashes[0]) == 31                              # 0-1 s at 30 frames/s
    assert hashes[0] == hashes[1]
    assert len(set(hashes[0])) == 31                         # the picture moves
    lines = runs[1].stderr.splitlines()                      # plain lines: not a terminal
    assert lines[-1].startswith('replay: 31/31 frames (100 %)'), lines
    assert '\r' not in runs[1].stderr and 3 <= len(lines) <= 11
    assert f'wrote {root / "f1"}: 31 frames 320x180 at 30 fps' in runs[1].stdout


def test_replay_to_mp4_decodes_back_to_the_frames_and_size(bag, pngs, tmp_path):
    """60 frames/s from 0.5 s with the overlay: frame 0 is the PNG run's frame 15 (0.5 s at
    30 frames/s) but for the frame tag and the overlay box."""
    from driver_sim.display.video import probe_video, read_png
    mp4 = tmp_path / 'drive.mp4'
    out = _cli('replay', str(bag), '--out', str(mp4), '--fps', '60', '--start-s', '0.5',
               '--end-s', '1', '--overlay', *SIZE)
    assert out.returncode == 0, out.stderr
    info, kept = probe_video(mp4, keep=(0,))
    assert (info.frames, info.width_px, info.height_px) == (31, 320, 180)   # 0.5 s at 60
    assert info.codec == 'h264' and info.fps_hz == 60.0
    assert not list(tmp_path.glob('.*part'))
    video = kept[0].astype(int)
    same = ~overlay_layout(320, 180).contains(video.shape)
    same[:8 + 2, :16 * 8 + 2] = False                        # the frame tag: 15 vs 0
    err = {k: np.abs(video - read_png(pngs[0] / 'f0' / f'frame_{k:06d}.png'))[same]
           for k in range(13, 18)}                           # uint8 - int64: no wrap
    mean = {k: float(e.mean()) for k, e in err.items()}
    assert min(mean, key=mean.__getitem__) == 15, mean       # the same time ...
    assert mean[15] < 0.7 * min(mean[14], mean[16]), mean
    assert np.percentile(err[15], 99) < 60.0                 # ... up to H.264's edges
    png = read_png(pngs[0] / 'f0' / 'frame_000015.png').astype(int)
    assert np.mean(np.abs(video - png)[~same]) > 10.0        # the overlay is drawn


@pytest.mark.parametrize('case', ['missing', 'unclosed', 'corrupt', 'no_road', 'no_state',
                                  'exists', 'start', 'suffix', 'odd'])
def test_bad_inputs_exit_2_with_one_line_naming_what_to_do(bag, tmp_path, capsys, case):
    from driver_sim.io.bag import read_bag_metadata
    target = ['--out', str(tmp_path / 'v.mp4')]
    src = str(bag)
    if case == 'missing':
        src, want = str(tmp_path / 'nope'), 'nope does not exist; give a trial bag directory'
    elif case == 'unclosed':                                 # a killed recorder's bag
        (tmp_path / 'open').mkdir()
        src, want = str(tmp_path / 'open'), 'has no metadata.yaml: the recorder did not close'
    elif case == 'corrupt':
        broken = tmp_path / 'broken'
        broken.mkdir()
        (broken / 'metadata.yaml').write_text((bag / 'metadata.yaml').read_text())
        for f in bag.iterdir():
            if f.suffix == '.mcap':
                (broken / f.name).write_bytes(f.read_bytes()[:300])
        src, want = str(broken), 'cannot be read'
    elif case in ('no_road', 'no_state'):
        topic = 'road' if case == 'no_road' else 'vehicle_state'
        src = str(tmp_path / 'cut')
        _copy_without(bag, Path(src), topic)
        assert topic not in read_bag_metadata(src).topics
        want = ('has no road message: replay draws the scene' if case == 'no_road'
                else "has no vehicle_state messages: replay places the driver's eye")
    elif case == 'exists':
        (tmp_path / 'v.mp4').write_bytes(b'old')
        want = 'exists; give --force to replace it'
    elif case == 'start':
        target += ['--start-s', '9']
        want = 'start_s 9 s is past the end of the recording (vehicle_state covers 0 to 1.950'
    elif case == 'suffix':
        target = ['--out', str(tmp_path / 'v.avi')]
        want = 'only .mp4 is written'
    else:
        target += ['--width', '321']
        want = 'needs an even width and height, got 321x720'
    assert main(['replay', src, *target]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('driver-sim replay: error: '), err
    assert want in err[0], err[0]
    if case == 'exists':
        assert (tmp_path / 'v.mp4').read_bytes() == b'old'


def _copy_without(src: Path, dst: Path, topic: str) -> None:
    """The bag `src` without `topic`, through the package's own bag writer."""
    from driver_sim.io.bag import BagWriter, iter_raw, read_bag_metadata
    meta = read_bag_metadata(src)
    keep = {t: ty for t, ty in meta.topics.items() if t != topic}
    writer = BagWriter(dst, keep, custom_data=meta.custom_data)
    for name, _type, t_ns, raw in iter_raw(src):
        if name != topic:
            writer.write(name, t_ns, raw)
    writer.close()


def test_the_progress_bar_redraws_one_line_on_a_terminal_and_prints_tenths_elsewhere():
    import io

    from driver_sim.cli.common import Progress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty, plain = Tty(), io.StringIO()
    bar = Progress(50, unit='frames', label='replay', stream=tty)
    lines = Progress(50, unit='frames', label='replay', stream=plain)
    for k in range(1, 51):
        bar(k)
        lines(k)
    assert tty.getvalue().count('\r') == 50 and tty.getvalue().count('\n') == 1
    assert tty.getvalue().rstrip('\n').rsplit('\r', 1)[1].startswith('[' + '#' * 30 + '] 50/50')
    out = plain.getvalue().splitlines()
    assert '\r' not in plain.getvalue()
    assert [line.split(' frames')[0] for line in out] == [f'replay: {k}/50' for k in
                                                           range(5, 51, 5)]
