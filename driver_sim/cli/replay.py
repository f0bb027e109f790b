# SPDX-License-Identifier: Apache-2.0
"""Render a recorded trial from the driver's eye to an MP4 or PNGs (offline, no ROS).

The same scene, eye and speedometer as the subject's display (`driver_sim.display.replay`),
drawn offscreen in software (p3tinydisplay): the same bag gives the same frames.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

from driver_sim.cli.common import Progress, emit
from driver_sim.display.params import DisplayParams
from driver_sim.display.replay import Replay, ReplayParams, ReplayTrack, replay_display_params
from driver_sim.errors import ConfigError
from driver_sim.io.trial_data import load_trial

__all__ = ['add_arguments', 'run']

_REPLAY = {f.name: f for f in dataclasses.fields(ReplayParams)}
_DISPLAY = {f.name: f for f in dataclasses.fields(DisplayParams)}


def _help(field: dataclasses.Field[Any], extra: str = '') -> str:
    meta = field.metadata['driver_sim.param']
    unit = f' [{meta.unit}]' if meta.unit else ''
    shown = field.default is not None and not isinstance(field.default, bool) \
        and field.default != float('inf')
    default = f' (default {field.default:g})' if shown else ''
    return f'{meta.doc}{unit}{default}{extra}'


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim replay``."""
    p.add_argument('bag', metavar='BAG', help='trial bag directory')
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument('--out', metavar='FILE.mp4', default=None, help='write an H.264 MP4')
    out.add_argument('--frames', metavar='DIR', default=None,
                     help='write numbered PNGs (frame_000000.png, ...) into DIR')
    p.add_argument('--force', action='store_true',
                   help='replace an existing --out, or the PNGs in an existing --frames DIR')
    p.add_argument('--fps', dest='fps_hz', metavar='HZ', type=float,
                   default=_REPLAY['fps_hz'].default, help=_help(_REPLAY['fps_hz']))
    p.add_argument('--width', dest='width_px', metavar='PX', type=int,
                   default=_DISPLAY['width_px'].default,
                   help=f'video width [px] (default {_DISPLAY["width_px"].default})')
    p.add_argument('--height', dest='height_px', metavar='PX', type=int,
                   default=_DISPLAY['height_px'].default,
                   help=f'video height [px] (default {_DISPLAY["height_px"].default})')
    p.add_argument('--start-s', metavar='S', type=float, default=_REPLAY['start_s'].default,
                   help=_help(_REPLAY['start_s']))
    p.add_argument('--end-s', metavar='S', type=float, default=_REPLAY['end_s'].default,
                   help=_help(_REPLAY['end_s']))
    p.add_argument('--overlay', action='store_true', help=_help(_REPLAY['overlay']))
    p.add_argument('--json', action='store_true', help='one JSON line at the end')


def _check_target(args: argparse.Namespace) -> Path:
    """The output, refused if it exists (unless --force)."""
    if args.out is not None:
        out = Path(args.out)
        if out.suffix.lower() != '.mp4':
            raise ConfigError(f'--out {out}: only .mp4 is written; name it *.mp4, or give '
                              '--frames DIR for PNGs')
        if out.is_dir():
            raise ConfigError(f'--out {out} is a directory; name a .mp4 file')
        if out.exists() and not args.force:
            raise ConfigError(f'--out {out} exists; give --force to replace it')
        if not out.parent.is_dir():
            raise ConfigError(f'--out {out}: directory {out.parent} does not exist')
        return out
    frames = Path(args.frames)
    if frames.exists() and not frames.is_dir():
        raise ConfigError(f'--frames {frames} is a file; name a directory')
    if frames.is_dir() and any(frames.iterdir()) and not args.force:
        raise ConfigError(f'--frames {frames} is not empty; give --force to replace its '
                          'frame PNGs, or name a new directory')
    return frames


def run(args: argparse.Namespace) -> int:
    """Read the bag, check everything, then render."""
    bag = Path(args.bag)
    if not bag.is_dir():
        raise ConfigError(f'bag {bag} {"is a file" if bag.exists() else "does not exist"}; '
                          'give a trial bag directory (the recorder writes one per trial)')
    target = _check_target(args)
    params = ReplayParams(fps_hz=args.fps_hz, start_s=args.start_s, end_s=args.end_s,
                          overlay=args.overlay)
    data = load_trial(bag, topics=('vehicle_state', 'lateral_error'))
    info = data.metadata
    seed = info.road_seed
    if seed is None and data.road is not None and data.road.metadata.get('seed') is not None:
        seed = int(data.road.metadata['seed'])     # as the display node does
    track = ReplayTrack.from_streams(data.road, seed, info.trial_index,
                                     data.streams.get('vehicle_state'),
                                     data.streams.get('lateral_error'), source=str(data.path))
    display = replay_display_params(info.node_parameters.get('driver_display', {}),
                                    width_px=args.width_px, height_px=args.height_px,
                                    fps_hz=params.fps_hz)
    replay = Replay(track, params, display)
    from driver_sim.display.video import FRAME_PATTERN, PngFrameWriter, VideoWriter
    writer: VideoWriter | PngFrameWriter
    if args.out is not None:
        writer = VideoWriter(target, width_px=display.width_px, height_px=display.height_px,
                             fps_hz=params.fps_hz)
    else:
        if args.force and target.is_dir():
            for old in target.glob(FRAME_PATTERN.replace('{:06d}', '*')):
                old.unlink()
        writer = PngFrameWriter(target)
    from driver_sim.display.engine import Engine  # Panda3D only once all is checked
    engine = Engine(display)
    progress = (Progress(replay.n_frames, unit='frames', label='replay') if not args.json
                else None)
    start = time.monotonic()
    try:
        with writer:
            for k, image in enumerate(replay.frames(engine)):
                writer.write(image)
                if progress is not None:
                    progress(k + 1)
    finally:
        engine.close()
    wall = time.monotonic() - start
    data_out = {'bag': str(data.path), 'out': str(target), 'kind': 'mp4' if args.out else 'png',
                **replay.describe(), 'wall_time_s': wall,
                'frames_per_s': replay.n_frames / wall if wall > 0 else 0.0}
    emit(data_out, as_json=args.json,
         text=f'wrote {target}: {replay.n_frames} frames {display.width_px}x'
              f'{display.height_px} at {params.fps_hz:g} fps ({data_out["start_s"]:.2f}-'
              f'{data_out["end_s"]:.2f} s of {data.path.name}), {data_out["frames_per_s"]:.1f} '
              f'frames/s')
    return 0
