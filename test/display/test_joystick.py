# SPDX-License-Identifier: Apache-2.0
"""Game wheel input (display.joystick): the mapping file, the mapping, and SDL end to end
with one of SDL's virtual joysticks (SDL_JoystickAttachVirtual, through ctypes on pygame's
own SDL: pygame 2.6.1 does not bind it)."""

from __future__ import annotations

import ctypes
import math
import threading
from pathlib import Path

import numpy as np
import pytest

from driver_sim.display.joystick import (
    JoystickInput,
    JoystickParams,
    default_mapping_path,
    map_axes,
    parse_joystick_mapping,
)
from driver_sim.errors import ConfigError
from driver_sim.io.mapping_file import read_mapping

G29 = default_mapping_path()
FULL = 7.853981633974483


def load_joystick_mapping(path=None):
    """As the node reads one (nodes.display_io.joystick_mapping), without ROS."""
    doc, source = read_mapping(path or G29, what='joystick mapping',
                               parameter='joystick.mapping_file')
    return parse_joystick_mapping(doc, source)


def test_the_shipped_g29_mapping_loads():
    m = load_joystick_mapping()
    assert G29.name == 'joystick_g29.yaml' and m.source == str(G29)
    assert m.device == 'G29'
    assert (m.steer.axis, m.throttle.axis, m.brake.axis) == (0, 2, 3)


@pytest.mark.parametrize('axes, expected', [
    ([0.0, 0.0, 1.0, 1.0], (0.0, 0.0, 0.0)),                # centred, pedals released
    ([-1.0, 0.0, 1.0, 1.0], (FULL, 0.0, 0.0)),              # full left: +450 deg
    ([1.0, 0.0, 1.0, 1.0], (-FULL, 0.0, 0.0)),              # full right
    ([0.5, 0.0, -1.0, 1.0], (-FULL / 2, 1.0, 0.0)),         # throttle floored
    ([0.0, 0.0, 0.0, 0.0], (0.0, 0.5, 0.5)),                # both half way
    ([0.0, 0.0, 0.99, 0.97], (0.0, 0.0, 0.015)),            # throttle in its deadzone
    ([0.0, 0.0, 1.0], (0.0, 0.0, 0.0)),                     # no brake axis: 0
])
def test_axis_values_map_to_angle_and_pedals(axes, expected):
    got = map_axes(load_joystick_mapping(), axes)
    assert got == pytest.approx(expected, abs=1e-12)


def test_values_are_limited_to_the_wheel_range_and_the_pedal_ratios(tmp_path):
    f = tmp_path / 'j.yaml'
    f.write_text('steer: {axis: 1, raw_at_zero: 0.0, raw_at_full: 0.5, full_value: 2.0}\n'
                 'throttle: {axis: 0, raw_at_zero: -1.0, raw_at_full: 0.0, full_value: 1.0}\n')
    m = load_joystick_mapping(f)
    assert m.brake is None and m.device == ''
    assert map_axes(m, [1.0, 1.0]) == pytest.approx((2.0, 1.0, 0.0))
    assert map_axes(m, [-1.0, -1.0]) == pytest.approx((-2.0, 0.0, 0.0))


@pytest.mark.parametrize('text, match', [
    ('steer: {axis: 0, raw_at_zero: 0.0, raw_at_full: 1.0, full_value: 1.0}\nclutch: {}\n',
     'unknown key\\(s\\) clutch; valid: device, steer, throttle, brake'),
    ('steer: {axis: 0, raw_at_zero: 0.0, raw_at_full: 1.0, full_value: 1.0, gain: 2.0}\n',
     'steer: unknown key\\(s\\) gain; valid: axis, raw_at_zero, raw_at_full, full_value, '
     'deadzone'),
    ('throttle: {axis: 0, raw_at_zero: 0.0, raw_at_full: 1.0, full_value: 1.0}\n',
     'missing key steer'),
    ('steer: {axis: 0, raw_at_zero: 0.0, raw_at_full: 1.0}\n', 'missing key\\(s\\) full_value'),
    ('steer: {axis: 0, raw_at_zero: 0, raw_at_full: 1.0, full_value: 1.0}\n',
     'raw_at_zero must be a float, got 0; write 0.0'),
    ('steer: {axis: -1, raw_at_zero: 0.0, raw_at_full: 1.0, full_value: 1.0}\n',
     'axis must be an integer in \\[0, 63\\]'),
    ('steer: {axis: 0, raw_at_zero: 0.0, raw_at_full: 2.0, full_value: 1.0}\n',
     'raw_at_full must be in \\[-1, 1\\]'),
    ('steer: {axis: 0, raw_at_zero: 0.5, raw_at_full: 0.5, full_value: 1.0}\n', 'must differ'),
    ('steer: {axis: 0, raw_at_zero: 0.0, raw_at_full: 1.0, full_value: 1.0}\n'
     'brake: {axis: 0, raw_at_zero: 1.0, raw_at_full: -1.0, full_value: 1.0}\n',
     'two roles on one axis: steer=0, brake=0'),
    ('device: 3\nsteer: {axis: 0, raw_at_zero: 0.0, raw_at_full: 1.0, full_value: 1.0}\n',
     'device must be a string'),
    ('[1, 2]\n', 'must be a mapping'),
    ('steer: [\n', 'not valid YAML'),
])
def test_bad_mapping_files_are_refused_naming_the_key(tmp_path, text, match):
    f = tmp_path / 'bad.yaml'
    f.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_joystick_mapping(f)


def test_a_missing_mapping_file_names_the_parameter(tmp_path):
    with pytest.raises(ConfigError, match='joystick.mapping_file'):
        load_joystick_mapping(tmp_path / 'nope.yaml')


def test_bad_joystick_parameters_are_refused():
    with pytest.raises(ConfigError, match='rate_hz must be in \\[100, 1000\\]'):
        JoystickParams(rate_hz=60.0)


# -- SDL end to end: a virtual wheel ---------------------------------------------------------

pygame = pytest.importorskip('pygame')


class VirtualWheel:
    """An SDL virtual joystick with 6 axes (SDL 2.0.14+), set through ctypes."""

    def __init__(self) -> None:
        from driver_sim.display.sdl import sdl_library
        pygame.joystick.init()
        self.lib = sdl_library()
        assert self.lib is not None
        self.lib.SDL_JoystickAttachVirtual.restype = ctypes.c_int
        self.index = self.lib.SDL_JoystickAttachVirtual(ctypes.c_int(2), 6, 4, 0)  # a wheel
        assert self.index >= 0, 'SDL_JoystickAttachVirtual failed'
        self.lib.SDL_JoystickOpen.restype = ctypes.c_void_p
        self.ptr = self.lib.SDL_JoystickOpen(self.index)
        self.lib.SDL_JoystickSetVirtualAxis.argtypes = [ctypes.c_void_p, ctypes.c_int,
                                                        ctypes.c_int16]
        self.lib.SDL_JoystickName.restype = ctypes.c_char_p
        self.lib.SDL_JoystickName.argtypes = [ctypes.c_void_p]
        self.name = self.lib.SDL_JoystickName(self.ptr).decode()

    def set(self, axis: int, value: float) -> None:
        raw = int(np.clip(round(value * 32767), -32768, 32767))
        assert self.lib.SDL_JoystickSetVirtualAxis(ctypes.c_void_p(self.ptr), axis, raw) == 0

    def unplug(self) -> None:
        self.lib.SDL_JoystickDetachVirtual(self.index)


@pytest.fixture
def wheel():
    w = VirtualWheel()
    yield w
    w.unplug()
    pygame.joystick.quit()


def _mapping(tmp_path: Path, device: str) -> str:
    text = G29.read_text().replace('device: G29', f'device: {device!r}')
    f = tmp_path / 'virtual.yaml'
    f.write_text(text)
    return str(f)


def test_a_virtual_wheel_through_sdl_gives_the_mapped_samples(wheel, tmp_path):
    assert 'virtual' in wheel.name.lower()
    got: list = []
    joy = JoystickInput(load_joystick_mapping(_mapping(tmp_path, 'virtual')), 200.0,
                        got.append)
    assert joy.open()
    assert joy.device_name == wheel.name
    script = [  # (steer axis, throttle axis, brake axis) -> (angle, throttle, brake)
        ((0.0, 1.0, 1.0), (0.0, 0.0, 0.0)),
        ((-1.0, 1.0, 1.0), (FULL, 0.0, 0.0)),
        ((0.25, -1.0, 1.0), (-FULL / 4, 1.0, 0.0)),
        ((0.0, 0.0, -0.5), (0.0, 0.5, 0.75)),
    ]
    for k, ((s, th, br), want) in enumerate(script):
        wheel.set(0, s)
        wheel.set(2, th)
        wheel.set(3, br)
        sample = joy.sample(0.01 * k)
        assert not sample.stale
        assert (sample.steer_rad, sample.throttle_ratio, sample.brake_ratio) == \
            pytest.approx(want, abs=2e-4 * FULL), (k, sample)
    # the rate is the backward difference between samples
    assert joy.sample(0.05).steer_rate_radps == pytest.approx(0.0)
    wheel.set(0, -0.5)
    s = joy.sample(0.06)
    assert s.steer_rate_radps == pytest.approx(FULL / 2 / 0.01, rel=1e-3)
    # unplugged: stale, the last angle held
    wheel.unplug()
    s = joy.sample(0.07)
    assert s.stale and s.steer_rad == pytest.approx(FULL / 2, rel=1e-3)


def test_the_joystick_is_sampled_on_its_own_thread(wheel, tmp_path):
    got: list = []
    cond = threading.Condition()

    def publish(sample):
        with cond:
            got.append(sample)
            cond.notify_all()

    wheel.set(0, -1.0)
    joy = JoystickInput(load_joystick_mapping(_mapping(tmp_path, 'virtual')), 200.0, publish)
    assert joy.start()
    try:
        with cond:
            assert cond.wait_for(lambda: len(got) >= 20, timeout=30.0)
    finally:
        joy.close()
    assert all(not s.stale for s in got)
    assert got[-1].steer_rad == pytest.approx(FULL, rel=1e-3)
    assert joy.diagnostics()['joystick'] == wheel.name


def test_no_matching_joystick_is_one_warning_and_stale_samples(wheel, tmp_path):
    said: list[str] = []
    joy = JoystickInput(load_joystick_mapping(_mapping(tmp_path, 'G29')), 200.0, print,
                        on_warning=said.append)
    assert joy.open() is False
    assert len(said) == 1
    assert "no joystick matching 'G29'" in said[0] and wheel.name in said[0]
    s = joy.sample(0.0)
    assert s.stale and (s.steer_rad, s.throttle_ratio, s.brake_ratio) == (0.0, 0.0, 0.0)
    assert math.isfinite(s.t_s)
