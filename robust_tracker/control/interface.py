"""The interface every path-tracking controller of the package implements.

The H-infinity tracker (:mod:`robust_tracker.control.hinf`) and the baselines
(:mod:`robust_tracker.control.kanayama`, :mod:`robust_tracker.control.pure_pursuit`) share it, so the evaluator, the benchmark and the tracker node
drive them the same way: ``reset`` once with a trajectory, then ``step`` every sample time.
"""
from math import isfinite


class TrackingInputError(ValueError):
    """A pose, time or trajectory handed to a controller is unusable (NaN, inf, wrong shape)."""


def check_pose(pose):
    """Return ``pose`` as a tuple of three finite floats (x [m], y [m], theta [rad])."""
    try:
        x, y, theta = pose
        x, y, theta = float(x), float(y), float(theta)
    except (TypeError, ValueError):
        raise TrackingInputError('pose must be three numbers (x, y, theta), got %r' % (pose,)) from None
    if not (isfinite(x) and isfinite(y) and isfinite(theta)):
        raise TrackingInputError('pose must be finite, got (%r, %r, %r)' % (x, y, theta))
    return x, y, theta


def clamp(value, limit):
    """``value`` limited to [-limit, limit]; NaN stays NaN (never becomes a limit), so a check
    after the clamp still sees it."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value


def check_time(time):
    """Return ``time`` [s] as a finite float."""
    try:
        value = float(time)
    except (TypeError, ValueError):
        raise TrackingInputError('time must be a number, got %r' % (time,)) from None
    if not isfinite(value):
        raise TrackingInputError('time must be finite, got %r' % (time,))
    return value


def limited_command(v, w, limits):
    """(V, W) within the robot's speed limits, or (0, 0) when either is not finite (an overflow
    of an absurd input must stop the robot, never drive it at a limit)."""
    if not (isfinite(v) and isfinite(w)):
        return 0.0, 0.0
    return clamp(v, limits.max_linear_velocity), clamp(w, limits.max_angular_velocity)


class TrackingController:
    """Base class: a discrete-time tracking law run every ``sample_time`` seconds.

    Subclasses implement :meth:`reset` and :meth:`step`; ``step`` returns the commanded
    (V [m/s], W [rad/s]), finite and within the robot's speed limits, and sets ``goal_reached``
    once the robot has arrived at the final point (it then commands zero).
    """

    name = 'controller'

    def __init__(self, limits, sample_time):
        if not sample_time > 0:
            raise TrackingInputError('sample_time must be > 0 s, got %r' % (sample_time,))
        self.limits = limits
        self.sample_time = float(sample_time)
        self.goal_reached = False
        self.trajectory = None

    def reset(self, trajectory, pose, time=0.0):
        """Start tracking ``trajectory`` (a :class:`robust_tracker.reference.trajectories.Trajectory`)
        from ``pose`` at ``time`` [s] (the trajectory's own time origin is aligned with it)."""
        raise NotImplementedError

    def step(self, time, pose):
        """One control sample at ``time`` [s] for the measured ``pose``; returns (V, W)."""
        raise NotImplementedError
