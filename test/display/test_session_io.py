# SPDX-License-Identifier: Apache-2.0
"""The display's session logic without ROS: scripts, the follower, readiness, Esc / close."""

from __future__ import annotations

import pytest
import yaml

from driver_sim.core.road_generators import straight_road
from driver_sim.display.camera import ViewState
from driver_sim.display.desk_input import DeskInput, DeskParams
from driver_sim.display.desk_script import DeskScript, Follower, ScriptedEvent, parse_desk_script
from driver_sim.display.params import DisplayParams
from driver_sim.display.session_io import DisplaySession, InputParams
from driver_sim.display.view import DriverView
from driver_sim.errors import ConfigError
from driver_sim.trial_info import TrialInfo


def _state(t: float, y: float = 0.0, yaw: float = 0.0) -> ViewState:
    return ViewState(t, int(t * 500), 0, 15.0 * t, y, yaw, speed_mps=15.0)


def test_the_follower_steers_back_towards_the_lane_centre():
    road = straight_road(500.0, 3.5)
    f = Follower(preview_s=0.6, gain_rad_per_m=0.25, heading_gain_rad_per_rad=1.0)
    assert f.steer_rad(road, _state(1.0, y=0.5)) < 0.0        # left of centre: steer right
    assert f.steer_rad(road, _state(1.0, y=-0.5)) > 0.0       # right of centre: steer left
    assert f.steer_rad(road, _state(1.0)) == pytest.approx(0.0, abs=1e-9)
    assert f.steer_rad(road, _state(1.0, yaw=0.05)) < 0.0     # pointing left: steer right


def test_a_script_replays_its_events_per_trial_and_the_pointer_gives_the_angle():
    params = DeskParams()
    script = DeskScript([ScriptedEvent(0, 0.5, 'press', 'w'), ScriptedEvent(0, 1.0, 'pointer',
                                                                             x=0.25),
                         ScriptedEvent(1, 0.2, 'escape')], None,
                        max_steer_rad=params.max_steer_rad, width_px=400)
    road = straight_road(500.0, 3.5)
    assert script.frame(10.0, None, road, _state(0.0)) == []      # a screen: nothing
    assert script.frame(10.0, 0, road, _state(0.0)) == []         # t0 of trial 0
    pressed = script.frame(10.6, 0, road, _state(0.6))
    assert [e.kind for e in pressed] == ['press']
    moved = script.frame(11.0, 0, road, _state(1.0))
    desk = DeskInput(params)
    desk.feed(moved, 11.0)
    assert desk.sample(11.0).steer_rad == pytest.approx(params.max_steer_rad / 2)
    assert script.abort is None
    script.frame(20.0, 1, road, _state(0.0))
    script.frame(20.3, 1, road, _state(0.3))
    assert script.abort == 'escape'


def _script(text: str):   # noqa: ANN202
    return parse_desk_script(yaml.safe_load(text), 's.yaml', max_steer_rad=1.0, width_px=400)


def test_a_follower_script_puts_the_pointer_where_its_angle_is():
    script = _script('follow: {preview_s: 0.5, gain_rad_per_m: 0.5}\n')
    road = straight_road(500.0, 3.5)
    events = script.frame(0.0, 0, road, _state(0.0, y=0.4))
    desk = DeskInput(DeskParams(max_steer_rad=1.0))
    desk.feed(events, 0.0)
    assert desk.sample(0.0).steer_rad == pytest.approx(-0.2, abs=1e-6)


@pytest.mark.parametrize(('text', 'message'), [
    ('events: [{kind: jump}]\n', r'events\[0\]: kind must be one of pointer'),
    ('events: [{kind: press, when: 1}]\n', r'unknown key\(s\) when'),
    ('follow: {preview: 1}\n', r'follow takes preview_s'),
    ('[1, 2]\n', r'a mapping with keys follow, events'),
])
def test_bad_scripts_are_refused_by_entry(text, message):
    with pytest.raises(ConfigError, match=message):
        _script(text)


def test_input_params_name_the_choices():
    with pytest.raises(ConfigError, match='input must be one of can, desk, joystick'):
        InputParams(input='wheel')


def test_without_drawing_the_display_is_up_once_the_trial_started():
    view = DriverView(DisplayParams(display='none'))
    session = DisplaySession(view)
    record = view.frame(0.0)
    assert session.on_frame(record, 0.0) is None               # no start event yet
    session.on_start(0)
    view.on_trial(TrialInfo(trial_index=0), 0.0)
    assert session.on_frame(view.frame(0.1), 0.1) == 0
    assert session.on_frame(view.frame(0.2), 0.2) is None      # once per trial
    assert session.abort is None


def test_drawing_the_display_is_up_only_once_the_trials_road_was_presented(engine):
    from driver_sim.display.window_events import WindowEvents

    view = DriverView(engine.params, engine)
    events = WindowEvents(engine, DeskParams().buttons)
    session = DisplaySession(view, events=events)
    session.on_start(4)
    view.on_trial(TrialInfo(trial_index=4), 0.0)
    assert session.on_frame(view.frame(0.0), 0.0) is None      # no road drawn yet
    view.set_road(straight_road(500.0, 3.5), 4, 1)
    assert session.on_frame(view.frame(0.1), 0.1) == 4
    engine.base.messenger.send('w')                           # a key, as the window sends
    engine.base.messenger.send('w-up')
    assert [e.kind for e in events.frame()] == ['press', 'release']
    assert session.abort is None
    engine.base.messenger.send('escape')                      # Esc aborts
    assert session.abort == 'escape'
    engine.base.userExit()                                    # the close button: no exit
    assert events.abort == 'escape'            # the first reason stays
