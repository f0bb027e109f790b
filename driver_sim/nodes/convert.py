# SPDX-License-Identifier: Apache-2.0
"""Messages <-> core values. The only module that imports both driver_sim_msgs and core."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from driver_sim.core.driver_step import DriverSample
from driver_sim.core.lateral_error import LateralErrorSample
from driver_sim.core.road import Road
from driver_sim.display.camera import ViewState
from driver_sim.display.desk_input import InputSample
from driver_sim.display.view import FrameRecord
from driver_sim.online.identifier import Estimate
from driver_sim.trial_info import TrialInfo
from driver_sim_msgs.msg import (
    DriverEstimate,
    DriverInternals,
    FrameTiming,
    LateralError,
    Pedals,
    SteerCommand,
    StepAck,
    TorqueDemand,
    TrialEvent,
    VehicleState,
)
from driver_sim_msgs.msg import Road as RoadMsg

__all__ = [
    'FRAME_ID',
    'ack',
    'driver_estimate',
    'driver_internals',
    'frame_timing',
    'human_input',
    'lateral_error',
    'pedals',
    'pose',
    'road_from_msg',
    'road_markers',
    'road_msg',
    'road_path',
    'seconds',
    'stamp',
    'steer_command',
    'torque_demand',
    'trial_event',
    'trial_from_msg',
    'vehicle_state',
    'vehicle_state_array',
    'view_state',
]

FRAME_ID = 'map'


def stamp(t_s: float) -> Time:
    """builtin_interfaces/Time of `t_s` seconds, rounded to the nanosecond."""
    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds(t: Time) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return t.sec + t.nanosec * 1e-9


def road_msg(road: Road, *, trial_index: int, vehicle_width_m: float, t_s: float) -> RoadMsg:
    """Road message of `road` (README, road file format)."""
    msg = RoadMsg()
    msg.header.stamp = stamp(t_s)
    msg.header.frame_id = FRAME_ID
    msg.trial_index = int(trial_index)
    msg.name = road.name
    msg.x0_m, msg.y0_m = road.x0_m, road.y0_m
    msg.s_m = road.s_m.tolist()
    msg.heading_rad = road.heading_rad.tolist()
    msg.width_m = road.width_m.tolist()
    msg.vehicle_width_m = float(vehicle_width_m)
    msg.metadata_json = json.dumps(road.metadata, default=float)
    return msg


def road_from_msg(msg: RoadMsg) -> Road:
    """The core Road of a Road message (`Road.from_message`)."""
    return Road.from_message(msg)


def _edge_points(road: Road, offset_m: np.ndarray, s: np.ndarray) -> list[Point]:
    x, y = road.position_at(s)
    psi = road.heading_at(s)
    return [Point(x=float(a - o * np.sin(h)), y=float(b + o * np.cos(h)), z=0.0)
            for a, b, h, o in zip(x, y, psi, offset_m)]


def road_markers(road: Road, *, t_s: float, spacing_m: float = 2.0) -> MarkerArray:
    """Spine and lane edges as LINE_STRIP markers (Foxglove / RViz)."""
    s = np.arange(road.s_m[0], road.s_m[-1] + spacing_m, spacing_m)
    half = road.width_at(s) / 2.0
    out = MarkerArray()
    specs = (('spine', np.zeros_like(s), (1.0, 1.0, 0.0)),
             ('left_edge', half, (1.0, 1.0, 1.0)), ('right_edge', -half, (1.0, 1.0, 1.0)))
    for i, (ns, offset, rgb) in enumerate(specs):
        m = Marker()
        m.header.stamp = stamp(t_s)
        m.header.frame_id = FRAME_ID
        m.ns, m.id, m.type, m.action = ns, i, Marker.LINE_STRIP, Marker.ADD
        m.scale.x = 0.15
        m.pose.orientation.w = 1.0
        m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
        m.points = _edge_points(road, offset, s)
        out.markers.append(m)
    return out


def road_path(road: Road, *, t_s: float, spacing_m: float = 2.0) -> Path:
    """The spine as nav_msgs/Path."""
    s = np.arange(road.s_m[0], road.s_m[-1] + spacing_m, spacing_m)
    x, y = road.position_at(s)
    psi = road.heading_at(s)
    path = Path()
    path.header.stamp = stamp(t_s)
    path.header.frame_id = FRAME_ID
    for a, b, h in zip(x, y, psi):
        p = PoseStamped()
        p.header = path.header
        p.pose.position.x, p.pose.position.y = float(a), float(b)
        p.pose.orientation.z, p.pose.orientation.w = float(np.sin(h / 2)), float(np.cos(h / 2))
        path.poses.append(p)
    return path


def vehicle_state(state: np.ndarray, *, t_s: float, trial_index: int, tick: int,
                  steer_rad: float, throttle: float, accel_mps2: float, stale: bool,
                  done: bool) -> VehicleState:
    """VehicleState of a core state vector ``[x, y, yaw, v, omega, U, ...]``."""
    msg = VehicleState()
    msg.header.stamp = stamp(t_s)
    msg.header.frame_id = FRAME_ID
    msg.trial_index, msg.tick = int(trial_index), int(tick)
    (msg.x_m, msg.y_m, msg.yaw_rad, msg.lateral_velocity_mps, msg.yaw_rate_radps,
     msg.speed_mps) = (float(v) for v in state[:6])
    msg.longitudinal_accel_mps2 = float(accel_mps2)
    msg.steer_wheel_angle_rad = float(steer_rad)
    msg.throttle = float(throttle)
    msg.steer_input_stale = bool(stale)
    msg.trial_done = bool(done)
    return msg


def vehicle_state_array(msg: VehicleState) -> np.ndarray:
    """``[x, y, yaw, v, omega, U]`` of a VehicleState."""
    return np.array([msg.x_m, msg.y_m, msg.yaw_rad, msg.lateral_velocity_mps,
                     msg.yaw_rate_radps, msg.speed_mps])


def pose(state: np.ndarray, *, t_s: float) -> PoseStamped:
    """Decimated pose for visualisation."""
    p = PoseStamped()
    p.header.stamp = stamp(t_s)
    p.header.frame_id = FRAME_ID
    p.pose.position.x, p.pose.position.y = float(state[0]), float(state[1])
    p.pose.orientation.z = float(np.sin(state[2] / 2))
    p.pose.orientation.w = float(np.cos(state[2] / 2))
    return p


def torque_demand(torque_nm: float, *, t_s: float) -> TorqueDemand:
    """TorqueDemand for the wheel motor."""
    msg = TorqueDemand()
    msg.header.stamp = stamp(t_s)
    msg.column_torque_nm = float(torque_nm)
    return msg


def pedals(throttle_ratio: float, brake_ratio: float, *, stamp_msg: Time,
           stale: bool = False) -> Pedals:
    """Pedals, stamped with the vehicle state they answer (a virtual driver's)."""
    msg = Pedals()
    msg.header.stamp = stamp_msg
    msg.throttle_ratio = float(throttle_ratio)
    msg.brake_ratio = float(brake_ratio)
    msg.stale = bool(stale)
    return msg


def human_input(sample: InputSample, *, stamp_msg: Time) -> tuple[SteerCommand, Pedals]:
    """steer_cmd (source HUMAN) and pedals of a desk or game-wheel sample, as the CAN
    bridge publishes its wheel and pedal frames (stamped on arrival, ``stale`` passed on)."""
    steer = steer_command(sample.steer_rad, sample.steer_rate_radps,
                          source=SteerCommand.SOURCE_HUMAN, stamp_msg=stamp_msg,
                          stale=sample.stale)
    return steer, pedals(sample.throttle_ratio, sample.brake_ratio, stamp_msg=stamp_msg,
                         stale=sample.stale)


def steer_command(angle_rad: float, rate_radps: float, *, source: int, stamp_msg: Time,
                  stale: bool = False) -> SteerCommand:
    """SteerCommand, stamped with the vehicle state (or CAN frame) it answers."""
    msg = SteerCommand()
    msg.header.stamp = stamp_msg
    msg.source = int(source)
    msg.steer_wheel_angle_rad = float(angle_rad)
    msg.steer_wheel_rate_radps = float(rate_radps)
    msg.stale = bool(stale)
    return msg


def lateral_error(sample: LateralErrorSample, *, stamp_msg: Time, width_m: float,
                  margin_m: float, departure: bool, p95_e_m: float, p95_heading_rad: float,
                  buzzer_time_s: float, warmup: bool) -> LateralError:
    """LateralError of an online sample."""
    msg = LateralError()
    msg.header.stamp = stamp_msg
    msg.header.frame_id = FRAME_ID
    msg.s_m = float(sample.s_m)
    msg.lateral_error_m = float(sample.lateral_error_m)
    msg.heading_error_rad = float(sample.heading_error_rad)
    msg.lane_width_m, msg.lane_margin_m = float(width_m), float(margin_m)
    msg.lane_departure = bool(departure)
    msg.p95_lateral_error_m, msg.p95_heading_error_rad = float(p95_e_m), float(p95_heading_rad)
    msg.buzzer_time_s = float(buzzer_time_s)
    msg.warmup = bool(warmup)
    return msg


def driver_internals(sample: DriverSample, *, stamp_msg: Time, model: str) -> DriverInternals:
    """DriverInternals of one driver sample."""
    msg = DriverInternals()
    msg.header.stamp = stamp_msg
    msg.model = model
    msg.design_speed_mps = float(sample.design_speed_mps)
    msg.preview_spacing_m = float(sample.preview_spacing_m)
    msg.s_p0_m = float(sample.s_p0_m)
    msg.preview_offsets_m = sample.preview_offsets_m.tolist()
    msg.lqr_output_rad = float(sample.lqr_output_rad)
    msg.nms_input_rad = float(sample.nms_input_rad)
    msg.noise_rad = float(sample.noise_rad)
    msg.steer_wheel_angle_rad = float(sample.steer_wheel_angle_rad)
    msg.saturated = bool(sample.saturated)
    return msg


def trial_event(info: TrialInfo, *, event: str) -> TrialEvent:
    """TrialEvent `event` (start | end) of trial `info`, stamped at its start time."""
    info = dataclasses.replace(info, event=event)
    msg = TrialEvent()
    msg.header.stamp = stamp(info.start_time_s)
    msg.session, msg.trial_index, msg.event = info.session, info.trial_index, info.event
    msg.speed_mps, msg.warmup_s = info.speed_mps, info.warmup_s
    msg.metadata_json = info.to_json()
    return msg


def trial_from_msg(msg: TrialEvent) -> TrialInfo:
    """The TrialInfo of a TrialEvent (its fixed fields win over its metadata).

    Raises
    ------
    ConfigError
        If the metadata is not a TrialInfo's JSON (the message names the key).
    """
    return TrialInfo.from_event(msg.metadata_json, session=msg.session,
                                trial_index=msg.trial_index, event=msg.event,
                                speed_mps=msg.speed_mps, warmup_s=msg.warmup_s,
                                start_time_s=seconds(msg.header.stamp),
                                source=f'trial event {msg.event!r} of trial {msg.trial_index}')


def ack(*, node_name: str, trial_index: int, tick: int, status: str, t_s: float) -> StepAck:
    """StepAck."""
    msg = StepAck()
    msg.header.stamp = stamp(t_s)
    msg.node_name, msg.trial_index, msg.tick, msg.status = node_name, int(trial_index), \
        int(tick), status
    return msg


def view_state(msg: VehicleState) -> ViewState:
    """What the driver display needs of a VehicleState."""
    return ViewState(seconds(msg.header.stamp), int(msg.tick), int(msg.trial_index), msg.x_m,
                     msg.y_m, msg.yaw_rad, msg.lateral_velocity_mps, msg.yaw_rate_radps,
                     msg.speed_mps)


def frame_timing(record: FrameRecord) -> FrameTiming:
    """FrameTiming of one presented frame (stamp: its presentation time)."""
    msg = FrameTiming()
    msg.header.stamp = stamp(record.presented_s)
    msg.header.frame_id = FRAME_ID
    msg.frame = int(record.frame)
    st = record.state
    if st is not None:
        msg.trial_index, msg.state_tick, msg.state_stamp_s = st.trial_index, st.tick, st.t_s
    msg.state_age_s = float('nan') if record.state_age_s is None else record.state_age_s
    msg.extrapolation_s = record.extrapolation_s
    msg.frame_interval_s = record.frame_interval_s
    msg.render_s = record.render_s
    return msg


def driver_estimate(est: Estimate) -> DriverEstimate:
    """DriverEstimate message of an online estimate (stamped with the end of its data)."""
    return DriverEstimate(
        header=Header(stamp=stamp(est.stamp_s), frame_id=FRAME_ID),
        trial_index=int(est.trial_index), model=est.model, update=int(est.update),
        final=bool(est.final), parameter_names=list(est.parameter_names),
        values=[float(v) for v in est.values],
        standard_errors=[float(v) for v in est.standard_errors], delay_s=float(est.delay_s),
        noise_nc=int(est.noise_order[0]), noise_na=int(est.noise_order[1]),
        xi_upsilon_deg=float(est.xi_upsilon_deg), xi_eps_deg=float(est.xi_eps_deg),
        vaf_percent=float(est.vaf_percent), samples=int(est.samples),
        iterations=int(est.iterations), flags=list(est.flags), message=est.message[:2000],
        compute_s=float(est.compute_s), data_start_s=float(est.data_start_s),
        merged_updates=int(est.merged_updates))

