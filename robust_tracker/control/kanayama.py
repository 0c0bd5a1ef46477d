"""Kanayama, Kimura, Miyazaki and Noguchi (1990), "A stable tracking control method for an
autonomous mobile robot" (ICRA 1990): the seed paper's ref. [13], also the kinematic loop of its
refs. [12], [14], [15]. A baseline the H-infinity tracker is compared against; its parameters are
in ``config/baselines.yaml`` (``baselines.kanayama``). No rclpy.
"""
import math

from ..reference.angles import wrap_angle
from ..sim.robot import load_robot_limits
from .baselines import (KanayamaParams, PathProgress, SpeedEstimate, check_trajectory,
                        load_baseline_config, make_params)
from .interface import (TrackingController, TrackingInputError, check_pose, check_time,
                        limited_command)


class KanayamaController(TrackingController):
    """Kanayama, Kimura, Miyazaki, Noguchi (1990) stable tracking law (seed paper ref. [13]).

    With the posture error in the robot frame ``(e_x, e_y) = R(theta)^T (p_ref - p)`` and
    ``e_theta = theta_ref - theta`` (wrapped)::

        V = v_r cos(e_theta) + K_x e_x
        W = w_r + v_r (K_y e_y + K_theta sin(e_theta))

    asymptotically stable for v_r > 0 (shown in the paper) with the Lyapunov function
    ``L = (e_x^2 + e_y^2) / 2 + (1 - cos e_theta) / K_y``, ``dL/dt = -K_x e_x^2
    - v_r K_theta sin^2(e_theta) / K_y``; K_y = K_theta^2 / 4 makes the linearised lateral loop
    critically damped (Kanayama's choice). The reference (x_r, y_r, theta_r, v_r, w_r) is
    ``trajectory.sample(t)`` for a timed trajectory (eq. (1) feed-forward consistent with its
    polyline). On an untimed path a reference point advances at ``nominal_speed`` but never
    more than ``max_lead`` ahead of the robot's projection
    (:func:`~robust_tracker.reference.trajectories.project_onto_polyline`, hinted) - a "virtual time"
    that waits for the robot (seed paper Sect. 1, refs. [6]-[8]) - with
    w_r = v_r * (heading change per metre of the segment). V and W are clamped to the
    robot's speed limits.

    Goal: once the reference has ended, the robot is within ``goal_tolerance`` of the final
    point and its measured speeds are below ``goal_speed``, ``goal_reached`` is set and the
    command is zero from then on. ``goal_timeout`` after the reference ended without that, the
    controller gives up (``stopped``) and commands zero, with ``goal_reached`` False.
    """

    name = 'kanayama'

    def __init__(self, limits=None, sample_time=None, params=None, **overrides):
        if sample_time is None:
            sample_time = load_baseline_config()['sample_time']
        super().__init__(limits if limits is not None else load_robot_limits(), sample_time)
        self.params = make_params(KanayamaParams, 'kanayama', params, overrides)
        self.reference = None   # last (x_r, y_r, theta_r, v_r, w_r)
        self.error = None       # last (e_x, e_y, e_theta)
        self.stopped = False

    def reset(self, trajectory, pose, time=0.0):
        """Start tracking ``trajectory`` from ``pose``; its first time t[0] is aligned with
        ``time`` [s] (the evaluator passes t[0], so trajectory time = controller time)."""
        pose = check_pose(pose)
        time = check_time(time)
        self.trajectory = check_trajectory(trajectory)
        self._time_origin = time - float(trajectory.t[0])
        self._final = trajectory.final_pose()
        self._end_time = float(trajectory.t[-1])
        if trajectory.timed:
            self._progress = None
        else:
            # the robot's projection is searched up to 2 * max_lead of path ahead of the last one
            self._progress = PathProgress(trajectory, 2.0 * self.params.max_lead, pose)
            self._headings = trajectory.headings.tolist()
            self._arcs = trajectory.arc_lengths.tolist()
        self._s_ref = 0.0 if self._progress is None else self._progress.arc
        self._last_time = time
        self._ended_at = None
        self._speed = SpeedEstimate()
        self._speed.update(time, *pose)
        self.goal_reached = False
        self.stopped = False
        self.reference = None
        self.error = None

    def _reference(self, time, x, y):
        """(x_r, y_r, theta_r, v_r, w_r, ended) at ``time``."""
        trajectory = self.trajectory
        if trajectory.timed:
            tau = time - self._time_origin
            xr, yr, thr, vr, wr = trajectory.sample(tau)
            return xr, yr, thr, vr, wr, tau >= self._end_time
        p = self.params
        length = trajectory.length
        s_proj = self._progress.update(x, y)
        dt = max(0.0, time - self._last_time)
        s_ref = min(self._s_ref + p.nominal_speed * dt, s_proj + p.max_lead, length)
        s_ref = max(s_ref, min(s_proj, length))
        self._s_ref = s_ref
        xr, yr, thr = trajectory.sample_arc(s_ref)
        if s_ref >= length:
            return xr, yr, thr, 0.0, 0.0, True
        # heading is linear in arc length on each segment (Trajectory.sample_arc)
        arcs, headings = self._arcs, self._headings
        i = min(self._progress.segment, len(arcs) - 2)
        while i < len(arcs) - 2 and arcs[i + 1] <= s_ref:
            i += 1
        span = arcs[i + 1] - arcs[i]
        curvature = wrap_angle(headings[i + 1] - headings[i]) / span if span > 0.0 else 0.0
        return xr, yr, thr, p.nominal_speed, p.nominal_speed * curvature, False

    def step(self, time, pose):
        """One sample: Kanayama's law for the measured ``pose`` at ``time`` [s]; returns (V, W)."""
        x, y, theta = check_pose(pose)
        time = check_time(time)
        if self.trajectory is None:
            raise TrackingInputError('step() before reset(): no trajectory to track')
        self._speed.update(time, x, y, theta)
        if self.goal_reached or self.stopped:
            return 0.0, 0.0
        p = self.params
        xr, yr, thr, vr, wr, ended = self._reference(time, x, y)
        self._last_time = time
        self.reference = (xr, yr, thr, vr, wr)
        if ended:
            if self._ended_at is None:
                self._ended_at = time
            if math.hypot(self._final[0] - x, self._final[1] - y) <= p.goal_tolerance \
                    and self._speed.stopped(p.goal_speed):
                self.goal_reached = True
                return 0.0, 0.0
            if time - self._ended_at > p.goal_timeout:
                self.stopped = True
                return 0.0, 0.0
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        dx, dy = xr - x, yr - y
        e_x = cos_t * dx + sin_t * dy
        e_y = -sin_t * dx + cos_t * dy
        e_theta = wrap_angle(thr - theta)
        self.error = (e_x, e_y, e_theta)
        v = vr * math.cos(e_theta) + p.k_x * e_x
        w = wr + vr * (p.k_y * e_y + p.k_theta * math.sin(e_theta))
        return limited_command(v, w, self.limits)

    def lyapunov(self, error=None):
        """Kanayama's Lyapunov function (e_x^2 + e_y^2)/2 + (1 - cos e_theta)/K_y [m^2]."""
        if error is None:
            if self.error is None:
                raise TrackingInputError('no tracking error yet: call step() first')
            error = self.error
        e_x, e_y, e_theta = error
        return 0.5 * (e_x * e_x + e_y * e_y) + (1.0 - math.cos(e_theta)) / self.params.k_y
