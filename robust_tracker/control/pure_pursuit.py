"""Nav2's Regulated Pure Pursuit (Macenski, Singh, Martin, Gines, Autonomous Robots 2023): the
formulas of ``nav2_regulated_pure_pursuit_controller`` re-implemented in plain Python. A baseline
the H-infinity tracker is compared against; its parameters are in ``config/baselines.yaml``
(``baselines.pure_pursuit``). No rclpy.
"""
import math

from ..reference.angles import wrap_angle
from ..sim.robot import load_robot_limits
from .baselines import (PathProgress, PurePursuitParams, SpeedEstimate, check_trajectory,
                        load_baseline_config, make_params,
                        trajectory_nominal_speed)
from .interface import (TrackingController, TrackingInputError, check_pose, check_time,
                        limited_command)


def circle_segment_intersection(p1, p2, radius):
    """Point of the segment p1-p2 (robot-centred coordinates [m]) at ``radius`` from the origin,
    p1 inside and p2 outside the circle: Nav2 ``circleSegmentIntersection`` (the MathWorld
    circle-line intersection, taking the root that lies on the segment)."""
    x1, y1 = p1
    x2, y2 = p2
    dx, dy = x2 - x1, y2 - y1
    dr2 = dx * dx + dy * dy
    cross = x1 * y2 - x2 * y1
    dd = (x2 * x2 + y2 * y2) - (x1 * x1 + y1 * y1)
    root = math.sqrt(max(radius * radius * dr2 - cross * cross, 0.0))
    sign = 1.0 if dd >= 0 else -1.0
    return ((cross * dy + sign * dx * root) / dr2, (-cross * dx + sign * dy * root) / dr2)


def curvature_constraint(raw_linear_vel, curvature, min_radius):
    """Nav2 ``heuristics::curvatureConstraint``: below ``min_radius`` [m] the speed is scaled by
    (1 - |r - r_min| / r_min) = r / r_min, r = 1 / |curvature|."""
    if curvature == 0.0:
        return raw_linear_vel
    radius = abs(1.0 / curvature)
    if radius < min_radius:
        return raw_linear_vel * (1.0 - abs(radius - min_radius) / min_radius)
    return raw_linear_vel


def approach_velocity_constraint(constrained_linear_vel, remaining_path, goal_distance,
                                 min_approach_velocity, approach_velocity_scaling_dist):
    """Nav2 ``heuristics::approachVelocityConstraint``: once less than
    ``approach_velocity_scaling_dist`` [m] of path remains, the speed is scaled by
    (Euclidean goal distance / scaling distance), floored at ``min_approach_velocity``, and
    never raised above the input."""
    scaling = 1.0
    if remaining_path < approach_velocity_scaling_dist:
        scaling = goal_distance / approach_velocity_scaling_dist
    approach_vel = max(constrained_linear_vel * scaling, min_approach_velocity)
    return min(constrained_linear_vel, approach_vel)


class PurePursuitController(TrackingController):
    """Nav2 Regulated Pure Pursuit (Macenski et al., Autonomous Robots 2023), in plain Python.

    Source followed: github.com/ros-navigation/navigation2, package
    ``nav2_regulated_pure_pursuit_controller`` - ``src/regulated_pure_pursuit_controller.cpp``
    (``getLookAheadDistance``, ``calculateCurvature``, ``computeVelocityCommands``,
    ``shouldRotateToPath``, ``shouldRotateToGoalHeading``, ``rotateToHeading``,
    ``applyConstraints``, ``getLookAheadPoint`` + ``circleSegmentIntersection`` as in the Jazzy
    release: the first plan pose at least the lookahead away, interpolated onto the circle),
    ``include/.../regulation_functions.hpp`` (``curvatureConstraint``,
    ``approachVelocityConstraint``), ``src/path_handler.cpp`` (``transformGlobalPlan``) and
    ``src/parameter_handler.cpp`` (parameter names and defaults). Per step:

    1. lookahead L = clamp(|V| lookahead_time, min_lookahead_dist, max_lookahead_dist) when
       ``use_velocity_scaled_lookahead_dist``, else ``lookahead_dist`` (V measured from poses);
    2. carrot = first point of the remaining path (from the robot's hinted projection) at least
       L from the robot, in the robot frame (x, y); curvature k = 2 y / (x^2 + y^2);
    3. within ``goal_tolerance`` of the final point (stateful): rotate to the final heading;
       else if |atan2(y, x)| > rotate_to_heading_min_angle: rotate in place to the carrot; the
       rotation runs at rotate_to_heading_angular_vel, limited by the angular acceleration over
       one sample and by sqrt(2 a |angle|) so it does not overshoot;
    4. else V = desired_linear_vel, the curvature slow-down below
       regulated_linear_scaling_min_radius, floored at regulated_linear_scaling_min_speed, the
       approach slow-down near the goal, clamped to [0, desired_linear_vel]; W = V k.

    Left out (no costmap here): cost regulation and collision checking; also reversing and
    cancel deceleration. ``desired_linear_vel`` defaults to the trajectory's nominal speed; the
    timing of a timed trajectory is otherwise ignored (RPP follows the geometry). Goal reached:
    xy within ``goal_tolerance`` with the carrot on the final point, yaw within
    ``yaw_goal_tolerance`` of the final heading (with use_rotate_to_heading) and the robot
    stopped (speeds below ``goal_speed``: Nav2's StoppedGoalChecker); then zero command.
    V and W are clamped to the robot's speed limits.
    """

    name = 'pure_pursuit'

    def __init__(self, limits=None, sample_time=None, params=None, **overrides):
        if sample_time is None:
            sample_time = load_baseline_config()['sample_time']
        super().__init__(limits if limits is not None else load_robot_limits(), sample_time)
        self.params = make_params(PurePursuitParams, 'pure_pursuit', params, overrides)
        self.desired_linear_vel = None
        self.carrot = None          # last lookahead point, world frame
        self.lookahead = None       # last lookahead distance [m]
        self.rotating = False       # last step rotated in place

    def reset(self, trajectory, pose, time=0.0):
        """Start following ``trajectory``'s path from ``pose`` (``time`` [s] starts the speed
        estimate)."""
        pose = check_pose(pose)
        time = check_time(time)
        self.trajectory = check_trajectory(trajectory)
        self._xs, self._ys = trajectory.x.tolist(), trajectory.y.tolist()
        self._length = trajectory.length
        self._progress = PathProgress(trajectory, self.params.max_robot_pose_search_dist, pose)
        self._final = trajectory.final_pose()
        p = self.params
        self.desired_linear_vel = (p.desired_linear_vel if p.desired_linear_vel is not None
                                   else trajectory_nominal_speed(trajectory, p.nominal_speed))
        self._speed = SpeedEstimate()
        self._speed.update(time, *pose)
        self._xy_reached = False
        self.goal_reached = False
        self.carrot = None
        self.lookahead = None
        self.rotating = False

    def lookahead_distance(self, speed):
        """Nav2 ``getLookAheadDistance`` for the linear speed ``speed`` [m/s]."""
        p = self.params
        if p.use_velocity_scaled_lookahead_dist:
            return min(max(abs(speed) * p.lookahead_time, p.min_lookahead_dist),
                       p.max_lookahead_dist)
        return p.lookahead_dist

    def lookahead_point(self, x, y, lookahead):
        """Nav2 ``getLookAheadPoint`` on the remaining path (it starts at the robot's projection):
        (carrot_x, carrot_y, is_final) in the world frame [m]."""
        prev = self._progress.foot
        if math.hypot(prev[0] - x, prev[1] - y) >= lookahead:
            return prev[0], prev[1], False
        xs, ys = self._xs, self._ys
        for i in range(self._progress.segment + 1, len(xs)):
            if math.hypot(xs[i] - x, ys[i] - y) >= lookahead:
                cx, cy = circle_segment_intersection(
                    (prev[0] - x, prev[1] - y), (xs[i] - x, ys[i] - y), lookahead)
                return cx + x, cy + y, False
            prev = (xs[i], ys[i])
        return xs[-1], ys[-1], True

    def _rotate_to_heading(self, angle):
        """Nav2 ``rotateToHeading``: (0, W) turning towards ``angle`` [rad]."""
        p = self.params
        sign = 1.0 if angle > 0.0 else -1.0
        accel = self.limits.max_angular_acceleration
        w = sign * p.rotate_to_heading_angular_vel
        current = self._speed.angular
        dw = accel * self.sample_time
        w = min(max(w, current - dw), current + dw)
        max_vel_to_stop = math.sqrt(2.0 * accel * abs(angle))
        if abs(w) > max_vel_to_stop:
            w = sign * max_vel_to_stop
        return 0.0, w

    def step(self, time, pose):
        """One sample of Regulated Pure Pursuit for the measured ``pose``; returns (V, W)."""
        x, y, theta = check_pose(pose)
        time = check_time(time)
        if self.trajectory is None:
            raise TrackingInputError('step() before reset(): no path to follow')
        self._speed.update(time, x, y, theta)
        if self.goal_reached:
            return 0.0, 0.0
        p = self.params
        s_proj = self._progress.update(x, y)
        lookahead = self.lookahead_distance(self._speed.linear)
        cx_w, cy_w, is_final = self.lookahead_point(x, y, lookahead)
        self.carrot, self.lookahead = (cx_w, cy_w), lookahead
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        dx, dy = cx_w - x, cy_w - y
        cx = cos_t * dx + sin_t * dy
        cy = -sin_t * dx + cos_t * dy
        carrot_dist2 = cx * cx + cy * cy
        curvature = 2.0 * cy / carrot_dist2 if carrot_dist2 > 0.001 else 0.0

        goal_dist = math.hypot(self._final[0] - x, self._final[1] - y)
        if is_final and goal_dist < p.goal_tolerance:
            self._xy_reached = True  # stateful, Nav2's default
        if self._xy_reached:
            yaw_error = wrap_angle(self._final[2] - theta)
            aligned = not p.use_rotate_to_heading or abs(yaw_error) <= p.yaw_goal_tolerance
            if aligned and self._speed.stopped(p.goal_speed):
                self.goal_reached = True
                return 0.0, 0.0
            v, w = self._rotate_to_heading(yaw_error) if not aligned else (0.0, 0.0)
            self.rotating = not aligned
        else:
            angle_to_path = math.atan2(cy, cx)
            if p.use_rotate_to_heading and abs(angle_to_path) > p.rotate_to_heading_min_angle:
                v, w = self._rotate_to_heading(angle_to_path)
                self.rotating = True
            else:
                self.rotating = False
                v = self.desired_linear_vel
                if p.use_regulated_linear_velocity_scaling:
                    v = curvature_constraint(v, curvature, p.regulated_linear_scaling_min_radius)
                v = max(v, p.regulated_linear_scaling_min_speed)
                v = approach_velocity_constraint(v, max(self._length - s_proj, 0.0), goal_dist,
                                                 p.min_approach_linear_velocity,
                                                 p.approach_velocity_scaling_dist)
                v = min(abs(v), self.desired_linear_vel)
                w = v * curvature
        return limited_command(v, w, self.limits)
