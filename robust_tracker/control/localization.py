"""The map -> odom correction from a localiser, without tf2.

A localiser (AMCL's ``PoseWithCovarianceStamped``, or a fused ``Odometry`` in the map frame)
gives the robot's pose L in the map frame at its stamp; the odometry gives the pose O in the
odom frame, interpolated at that same stamp (:class:`~robust_tracker.reference.frames.PoseHistory`).
Their difference C = L * O^-1 is the map -> odom transform (what a localiser publishes to tf).
:class:`MapOdomCorrection` keeps it, every step judged where it matters, at the robot (the
robot's map pose C * O), so that a heading change far from the odom origin is no large move:

* a measurement that is not finite, not newer than the last one, older than ``timeout`` or
  outside the odometry kept (``history``) is refused with the reason, and changes nothing; one
  stamped before the first odometry is skipped without a reason (start-up order: the localiser's
  topic arrived first, nothing is wrong with it);
* the measurements are low-passed (time constant ``filter_time``) into a *target*, against the
  localiser's noise; one that puts the robot more than ``jump_distance`` / ``jump_angle`` from
  the target is held back, and taken at once as a relocalisation when ``jump_confirm`` in a row
  agree on it (a single outlier moves nothing);
* the correction *applied* moves towards the target with bounded velocity and acceleration
  (``max_linear_rate``, ``max_angular_rate``, reached in ``ramp_time``): a relocalisation jump
  moves the path, seen from the odometry, smoothly, so the commands stay within the
  acceleration limits and the robot is back on the path once the jump is absorbed; or, for a
  tracker whose plan moves with it and bounds the approach itself, whole (``advance(at_once=)``).

A map-frame pose p is tracked as C * p_odom against the path in the map frame: the errors the
law sees are those of the odom-frame robot against the path moved into the odom frame by C^-1
(a rigid transform of both leaves every relative position and heading as it is). No rclpy.
"""
import math
from dataclasses import dataclass

from ..config import config_path, load_yaml, require, require_section
from ..reference.angles import wrap_angle
from ..reference.frames import PoseHistory, compose, inverse, is_finite_pose


@dataclass(frozen=True)
class LocalizationSettings:
    """Section ``localization:`` of config/navigation.yaml (SI units)."""

    timeout: float            # s
    history: float            # s
    filter_time: float        # s
    jump_distance: float      # m
    jump_angle: float         # rad
    jump_confirm: int         # measurements
    max_linear_rate: float    # m/s
    max_angular_rate: float   # rad/s
    ramp_time: float          # s


def load_localization_settings(path=None):
    """The ``localization:`` section of config/navigation.yaml (or ``path``)."""
    path = path or config_path('navigation.yaml')
    section = require_section(load_yaml(path), 'localization', path)
    return LocalizationSettings(**{key: require(section, key, path, positive=True,
                                                kind=int if key == 'jump_confirm' else float)
                                   for key in LocalizationSettings.__dataclass_fields__})


def _difference(first, second):
    """(dx, dy, dtheta) from pose ``first`` to pose ``second`` (heading wrapped)."""
    return second[0] - first[0], second[1] - first[1], wrap_angle(second[2] - first[2])


def _moved(pose, fraction, difference):
    """``pose`` moved by ``fraction`` of ``difference`` (position linear, heading wrapped)."""
    return (pose[0] + fraction * difference[0], pose[1] + fraction * difference[1],
            wrap_angle(pose[2] + fraction * difference[2]))


class MapOdomCorrection:
    """The map -> odom transform from localisations and odometry (see the module docstring)."""

    def __init__(self, settings, odometry=None):
        self.settings = settings
        # the odometry poses by stamp (shared with a caller that also needs them, e.g. for scans)
        self.odometry = odometry if odometry is not None else PoseHistory(settings.history)
        self.applied = None       # (x, y, theta) map -> odom in use, None before the first
        self.target = None        # the low-passed measurement it moves towards
        self.accepted = 0
        self.refused = 0
        self.jumps = 0            # relocalisations taken at once
        self.relocalising = False # the applied correction is on its way to a relocalisation's
        self.last_refusal = None  # the reason of the newest refused localisation
        self.skipped = 0          # localisations stamped before the first odometry
        self._first_odometry = None   # stamp [s] of the first odometry pose kept
        self.last_stamp = None    # stamp [s] of the newest accepted localisation
        self._pending = None      # (stamp, pose, now): a localisation ahead of the odometry
        self._held = 0            # measurements in a row beyond the jump thresholds
        self._averaged = 0        # measurements averaged into the target since the first (or a jump)
        self._pace = 0.0          # fraction of the maximum rates the correction moves at

    @property
    def available(self):
        """True once a localisation has been accepted."""
        return self.applied is not None

    def age(self, now):
        """Seconds since the stamp of the newest accepted localisation (inf: none)."""
        return math.inf if self.last_stamp is None else float(now) - self.last_stamp

    def offset(self, pose):
        """(distance [m], angle [rad]) the robot at odometry ``pose`` still moves in the map
        frame until the applied correction reaches its target."""
        if self.applied is None:
            return 0.0, 0.0
        dx, dy, dtheta = _difference(compose(self.applied, pose), compose(self.target, pose))
        return math.hypot(dx, dy), abs(dtheta)

    def add_odometry(self, stamp, pose):
        """Keep an odometry pose; a localisation waiting for odometry at its stamp is used now
        (returns why it was refused, or None)."""
        if self.odometry.add(stamp, pose) and self._first_odometry is None:
            self._first_odometry = float(stamp)
        if self._pending is not None and self.odometry.newest >= self._pending[0]:
            pending, self._pending = self._pending, None
            return self.add_localization(*pending)
        return None

    def add_localization(self, stamp, pose, now):
        """Use the localiser's map pose ``pose`` at ``stamp`` [s], received at node time ``now``;
        returns None when used (or kept until the odometry reaches its stamp, held back as a
        possible jump, or skipped as stamped before the first odometry), else the reason it was
        refused."""
        settings = self.settings
        stamp = float(stamp)
        if not (math.isfinite(stamp) and is_finite_pose(pose)):
            return self._refuse('not finite (stamp %r, pose %r)' % (stamp, tuple(pose)))
        if self.last_stamp is not None and stamp <= self.last_stamp:
            return self._refuse('out of order: stamp %.3f s is not after the last one, %.3f s'
                                % (stamp, self.last_stamp))
        if now - stamp > settings.timeout:
            return self._refuse('stale: stamped %.2f s ago (localization timeout %g s)'
                                % (now - stamp, settings.timeout))
        odom = self.odometry.at(stamp)
        if odom is None:
            if self._first_odometry is None or stamp < self._first_odometry:
                self.skipped += 1
                return None
            newest, oldest = self.odometry.newest, self.odometry.oldest
            if newest is not None and stamp > newest:
                self._pending = (stamp, tuple(pose), now)   # the odometry of its stamp is due
                return None
            return self._refuse('no odometry at its stamp %.3f s (odometry kept: %s)' % (
                stamp, 'none' if oldest is None else '%.3f .. %.3f s' % (oldest, newest)))
        pose = tuple(float(v) for v in pose)
        self.accepted += 1
        previous, self.last_stamp = self.last_stamp, stamp
        if self.applied is None:
            self.applied = self.target = compose(pose, inverse(odom))
            return None
        # where the target puts the robot, against where the localiser sees it
        predicted = compose(self.target, odom)
        innovation = _difference(predicted, pose)
        if (math.hypot(innovation[0], innovation[1]) > settings.jump_distance
                or abs(innovation[2]) > settings.jump_angle):
            self._held += 1
            if self._held < settings.jump_confirm:
                return None
            gain = 1.0          # a relocalisation: the target jumps, the applied follows
            self.jumps += 1
            self.relocalising = True
            self._averaged = 0
        else:
            # the mean of the measurements so far while they are fewer than the low-pass
            # averages over (the first localisation alone would put the robot one noise off)
            self._averaged += 1
            gain = max(1.0 / (self._averaged + 1),
                       1.0 - math.exp(-(stamp - previous) / settings.filter_time))
        self._held = 0
        self.target = compose(_moved(predicted, gain, innovation), inverse(odom))
        return None

    def _refuse(self, reason):
        self.refused += 1
        self.last_refusal = reason
        return reason

    def advance(self, dt, pose, at_once=False):
        """Move the applied correction towards the target over ``dt`` [s], as seen by the robot
        at odometry ``pose``: its map pose moves along the straight line in (x, y, theta), at a
        pace (fraction of the maximum rates) that grows and falls by at most dt / ramp_time per
        second and lets it stop at the target. ``at_once``: a relocalisation being absorbed is
        taken whole (for a tracker whose plan moves with it)."""
        if self.applied is None or not dt > 0.0:
            return self.applied
        if at_once and self.relocalising:
            self.applied = self.target
            self._pace, self.relocalising = 0.0, False
            return self.applied
        settings = self.settings
        here = compose(self.applied, pose)
        difference = _difference(here, compose(self.target, pose))
        # the rest of the way in seconds at the maximum rates
        remaining = max(math.hypot(difference[0], difference[1]) / settings.max_linear_rate,
                        abs(difference[2]) / settings.max_angular_rate)
        if remaining <= 0.0:
            self._pace, self.relocalising = 0.0, False
            return self.applied
        # braking from pace p by d = dt / ramp_time a sample covers (p^2 / d + p) dt / 2
        # seconds-at-max: the largest p that still stops within the rest of the way
        step = dt / settings.ramp_time
        braking = math.sqrt(0.25 * step * step + 2.0 * remaining / settings.ramp_time) - 0.5 * step
        self._pace = min(1.0, self._pace + step, braking)
        fraction = min(1.0, self._pace * dt / remaining)
        if fraction >= 1.0:
            self._pace = 0.0
            self.relocalising = False
        self.applied = compose(_moved(here, fraction, difference), inverse(pose))
        return self.applied

    def to_map(self, pose):
        """An odom-frame pose in the map frame by the applied correction."""
        return compose(self.applied, pose)
