"""A rigid formation of robots on one timed path: one slot trajectory per robot, and whether
each robot can drive its slot within its limits.

The seed paper's future work (Sect. 7): "the trajectory for the formation of the mobile robots as
well as the relative position of each is established". A :class:`Formation` is a list of
:class:`Slot` offsets (along, left) [m] in the frame of the formation's path: x ahead along the
path's heading theta(t), y to its left. Slot k's reference is the rigid-body point

    p_k(t) = p(t) + R(theta(t)) (along_k, left_k),

so the formation keeps its shape on curves: differentiating, the slot moves with
v_k = (v - omega left_k) T + omega along_k N (T, N the path's tangent and normal, v and omega
its speed and turn rate, eq. (1)); a slot on the inner side of a turn (left_k omega > 0) slows
down to v (1 - left_k kappa), one on the outer side speeds up, and a slot farther inside than the
turn's radius 1/kappa would have to drive backwards. Each slot robot heads along its own velocity
(a unicycle cannot move sideways), so its heading is the direction of its slot path.

:func:`slot_trajectories` builds the slot trajectories (same time stamps as the path);
:func:`check_feasibility` compares each with a robot's limits (:class:`SlotLimits`: plain
numbers, e.g. from ``config/pioneer2dx.yaml``) and returns one :class:`Violation` per slot and
violated quantity; nothing is ever clipped or re-timed here. Formations and the feasibility
settings live in ``config/formations.yaml``. numpy only, no rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import re

import numpy as np

from ..config import config_path, load_yaml, require, require_section
from .trajectories import Trajectory, TrajectoryError

# a ROS 2 name token: the slot name is the robot's namespace
_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_DUPLICATE_OFFSET_M = 1e-6     # m, two slots closer than this are the same slot
_MOVING_M = 1e-9               # m, a slot segment shorter than this does not move

QUANTITIES = ('separation', 'forward_speed', 'linear_velocity', 'angular_velocity',
              'linear_acceleration', 'angular_acceleration')


class FormationError(ValueError):
    """A formation, its file, or the path it is laid on is unusable (the message says why)."""


@dataclass(frozen=True)
class Slot:
    """One robot's place in the formation: ``name`` (its namespace) and its offset along
    (ahead, m) and left (m) of the formation's path point, in the path's frame."""

    name: str
    along: float
    left: float

    def describe(self):
        return '%s (along %+.3f m, left %+.3f m)' % (self.name, self.along, self.left)


@dataclass(frozen=True)
class Formation:
    """A named, validated list of slots: at least one, distinct names (ROS name tokens), finite
    offsets, no two slots at the same offset."""

    name: str
    slots: tuple

    def __post_init__(self):
        name = self.name
        if not isinstance(name, str) or not name:
            raise FormationError('formation name must be a non-empty string, got %r' % (name,))
        slots = tuple(self.slots) if isinstance(self.slots, (list, tuple)) else None
        if not slots:
            raise FormationError('formation %r: no slots (give at least one offset)' % name)
        checked = []
        for index, slot in enumerate(slots):
            if not isinstance(slot, Slot):
                raise FormationError('formation %r: slot %d is not a Slot, got %r'
                                     % (name, index, slot))
            if not isinstance(slot.name, str) or not _NAME.match(slot.name):
                raise FormationError('formation %r: slot %d name %r is not a ROS name token '
                                     '(letter, then letters, digits, _)' % (name, index, slot.name))
            values = []
            for key in ('along', 'left'):
                value = getattr(slot, key)
                if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                        or not math.isfinite(value):
                    raise FormationError('formation %r: slot %s %s must be a finite number of '
                                         'metres, got %r' % (name, slot.name, key, value))
                values.append(float(value))
            checked.append(Slot(slot.name, values[0], values[1]))
        names = [slot.name for slot in checked]
        for index, slot_name in enumerate(names):
            if slot_name in names[:index]:
                raise FormationError('formation %r: duplicate slot name %r' % (name, slot_name))
        offsets = np.array([(slot.along, slot.left) for slot in checked])
        for j in range(len(checked)):
            for k in range(j):
                if np.hypot(*(offsets[j] - offsets[k])) < _DUPLICATE_OFFSET_M:
                    raise FormationError('formation %r: slots %s and %s have the same offset '
                                         '(%g, %g) m' % (name, checked[k].name, checked[j].name,
                                                         offsets[j, 0], offsets[j, 1]))
        object.__setattr__(self, 'slots', tuple(checked))

    @property
    def names(self):
        return tuple(slot.name for slot in self.slots)

    def min_separation(self):
        """Smallest distance between two slots [m] (inf for one slot); constant in time, as
        the formation is rigid. Returns (distance, name_a, name_b)."""
        best = (math.inf, None, None)
        for j, a in enumerate(self.slots):
            for b in self.slots[j + 1:]:
                distance = math.hypot(a.along - b.along, a.left - b.left)
                if distance < best[0]:
                    best = (distance, a.name, b.name)
        return best


def formation_from_offsets(name, names, offsets):
    """A :class:`Formation` from robot names and (along, left) offsets [m], one per robot."""
    try:
        names = list(names)
        offsets = [tuple(offset) for offset in offsets]
    except TypeError:
        raise FormationError('formation %r: names and offsets must be lists' % (name,)) from None
    if len(names) != len(offsets):
        raise FormationError('formation %r: %d names but %d offsets' % (name, len(names), len(offsets)))
    for slot_name, offset in zip(names, offsets):
        if len(offset) != 2:
            raise FormationError('formation %r: slot %r offset must be (along, left) in metres, '
                                 'got %r' % (name, slot_name, offset))
    return Formation(name, tuple(Slot(n, o[0], o[1]) for n, o in zip(names, offsets)))


def _formations_file(path):
    return path or config_path('formations.yaml')


def load_formation(name, path=None):
    """Formation ``name`` of ``path`` (default ``config/formations.yaml``, section ``formations:``,
    each a list ``slots:`` of {name, along [m], left [m]}). Raises :class:`FormationError` (or
    ConfigError, both ValueErrors) with the reason."""
    path = _formations_file(path)
    formations = require_section(load_yaml(path), 'formations', path)
    if name not in formations:
        raise FormationError('%s: unknown formation %r; defined: %s'
                             % (path, name, ', '.join(sorted(formations)) or 'none'))
    entry = formations[name]
    slots = entry.get('slots') if isinstance(entry, dict) else None
    if not isinstance(slots, list):
        raise FormationError('%s: formation %s needs a list slots: of {name, along, left}' % (path, name))
    parsed = []
    for index, item in enumerate(slots):
        if not isinstance(item, dict) or 'name' not in item:
            raise FormationError('%s: formation %s slot %d must be {name, along, left}, got %r'
                                 % (path, name, index, item))
        parsed.append(Slot(item['name'], require(item, 'along', path), require(item, 'left', path)))
    try:
        return Formation(name, tuple(parsed))
    except FormationError as error:
        raise FormationError('%s: %s' % (path, error)) from None


# ---------------------------------------------------------------------------------------------
# slot trajectories
# ---------------------------------------------------------------------------------------------
def _reference_frames(reference):
    """Node headings (unwrapped) of a timed reference, or FormationError."""
    if not isinstance(reference, Trajectory):
        raise FormationError('formation path must be a Trajectory, got %r' % (reference,))
    if not reference.timed:
        raise FormationError('formation path %r is untimed: a formation needs a timed path (its '
                             'slots move at different speeds)' % reference.name)
    return np.unwrap(reference.headings)


def slot_positions(reference, formation, t=None):
    """Rigid-body slot positions p(t) + R(theta(t)) offset_k: arrays (x, y) of shape
    (slots, len(t)) [m] (a scalar ``t`` counts as one time), at the reference's own node times
    when ``t`` is None."""
    heading = _reference_frames(reference)
    if t is None:
        px, py, theta = reference.x, reference.y, heading
    else:
        px, py, theta, _, _ = reference.sample(np.atleast_1d(np.asarray(t, dtype=float)))
    offsets = np.array([(slot.along, slot.left) for slot in formation.slots])
    c, s = np.cos(theta)[None, :], np.sin(theta)[None, :]
    along, left = offsets[:, :1], offsets[:, 1:]
    return px[None, :] + c * along - s * left, py[None, :] + s * along + c * left


def _node_motion(reference):
    """Speed v [m/s] and turn rate w [rad/s] of a timed reference at its nodes: the mean of the
    two adjacent segments' feed-forward, extrapolated linearly from the two end segments at the
    ends (so a steadily changing turn rate has no kink at the first and last node)."""
    mid, seg_v, seg_w = _segment_values(reference)
    t = reference.t

    def at_nodes(values):
        nodes = np.empty(values.size + 1)
        if values.size == 1:
            nodes[:] = values[0]
            return nodes
        nodes[1:-1] = 0.5 * (values[:-1] + values[1:])
        nodes[0] = values[0] + (t[0] - mid[0]) * (values[1] - values[0]) / (mid[1] - mid[0])
        nodes[-1] = values[-1] + (t[-1] - mid[-1]) * (values[-1] - values[-2]) / (mid[-1] - mid[-2])
        return nodes
    return at_nodes(seg_v), at_nodes(seg_w)


def slot_headings(reference, formation):
    """Heading [rad, unwrapped] of each slot at the reference's nodes, (slots, nodes): the
    direction of the slot's velocity (v - w left) T + w along N relative to the formation's
    heading (for a reversing formation, v < 0, relative to its direction of motion); where a
    slot stands still it keeps the formation's heading."""
    heading = _reference_frames(reference)
    v, w = _node_motion(reference)
    sign = np.where(v < 0.0, -1.0, 1.0)
    headings = []
    for slot in formation.slots:
        ahead = (v - w * slot.left) * sign
        side = w * slot.along * sign
        still = np.hypot(ahead, side) < 1e-12
        relative = np.where(still, 0.0, np.arctan2(side, np.where(still, 1.0, ahead)))
        headings.append(np.unwrap(heading + relative))
    return np.array(headings)


def slot_trajectories(reference, formation):
    """{slot name: timed Trajectory} of each slot: the rigid-body point of the module docstring
    at every node time of ``reference`` (same stamps, absolute or relative), heading along the
    slot's own velocity (:func:`slot_headings`), ``start_pose`` None (a slot robot starts on its
    slot, ``Trajectory.initial_pose()``). Raises :class:`FormationError` for an untimed path or a
    slot that never moves."""
    if not isinstance(formation, Formation):
        raise FormationError('expected a Formation, got %r' % (formation,))
    xs, ys = slot_positions(reference, formation)
    thetas = slot_headings(reference, formation)
    slots = {}
    for slot, x, y, theta in zip(formation.slots, xs, ys, thetas):
        try:
            slots[slot.name] = Trajectory(slot.name, reference.t, x, y, theta, timed=True)
        except TrajectoryError as error:
            raise FormationError('slot %s on path %r: %s' % (slot.describe(), reference.name,
                                                             error)) from None
    return slots


# ---------------------------------------------------------------------------------------------
# feasibility
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SlotLimits:
    """What a slot robot can do (SI units). ``min_forward_speed`` [m/s]: the slot's velocity
    along the formation's heading must exceed it wherever the slot moves (0: it must never
    stop or reverse, as on the inner side of a turn tighter than its offset); footprint_radius
    [m]: slots closer than twice it collide (0: not checked)."""

    max_linear_velocity: float        # m/s
    max_angular_velocity: float       # rad/s
    max_linear_acceleration: float    # m/s^2
    max_angular_acceleration: float   # rad/s^2
    min_forward_speed: float = 0.0    # m/s
    footprint_radius: float = 0.0     # m

    def __post_init__(self):
        for key in ('max_linear_velocity', 'max_angular_velocity', 'max_linear_acceleration',
                    'max_angular_acceleration', 'min_forward_speed', 'footprint_radius'):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise FormationError('slot limit %s must be a finite number >= 0, got %r' % (key, value))

    @classmethod
    def from_robot_limits(cls, robot, fraction=1.0, min_forward_speed=0.0):
        """From anything with a robot's limit attributes (``sim.robot.RobotLimits``): the
        velocity and acceleration limits times ``fraction`` (the share a reference may use,
        leaving the rest to the feedback), the footprint radius as is."""
        if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) \
                or not 0.0 < fraction <= 1.0:
            raise FormationError('limit fraction must be in (0, 1], got %r' % (fraction,))
        return cls(fraction * robot.max_linear_velocity, fraction * robot.max_angular_velocity,
                   fraction * robot.max_linear_acceleration, fraction * robot.max_angular_acceleration,
                   float(min_forward_speed), float(robot.footprint_radius))


def load_slot_limits(robot, path=None):
    """:meth:`SlotLimits.from_robot_limits` with ``feasibility.limit_fraction`` and
    ``feasibility.min_forward_speed`` of ``path`` (default ``config/formations.yaml``)."""
    path = _formations_file(path)
    section = require_section(load_yaml(path), 'feasibility', path)
    fraction = require(section, 'limit_fraction', path, positive=True, maximum=1.0)
    return SlotLimits.from_robot_limits(robot, fraction,
                                        require(section, 'min_forward_speed', path, minimum=0.0))


@dataclass(frozen=True)
class Violation:
    """A slot path its robot cannot follow: the worst sample of one ``quantity`` (one of
    :data:`QUANTITIES`) with its time from the path's start [s] and position [m], the value and
    the limit (SI units), how many segments violate it, from when to when."""

    slot: str
    quantity: str
    time: float
    x: float
    y: float
    value: float
    limit: float
    count: int
    first_time: float
    last_time: float
    note: str = ''

    def __str__(self):
        units = {'separation': 'm', 'forward_speed': 'm/s', 'linear_velocity': 'm/s',
                 'angular_velocity': 'rad/s', 'linear_acceleration': 'm/s^2',
                 'angular_acceleration': 'rad/s^2'}[self.quantity]
        bound = ('must be > %.3f' if self.quantity == 'forward_speed' else
                 'must be >= %.3f' if self.quantity == 'separation' else 'limit %.3f') % self.limit
        where = ('' if self.quantity == 'separation' else
                 ' at t = %.2f s (x %.2f m, y %.2f m), %d segment%s from t = %.2f s to %.2f s'
                 % (self.time, self.x, self.y, self.count, '' if self.count == 1 else 's',
                    self.first_time, self.last_time))
        return 'slot %s infeasible: %s %.3f %s, %s%s%s' % (
            self.slot, self.quantity.replace('_', ' '), self.value, units, bound, where,
            ' (%s)' % self.note if self.note else '')


def _segment_values(trajectory):
    """(mid-times, v, w) of each segment of a timed trajectory (its own feed-forward)."""
    t = trajectory.t
    mid = 0.5 * (t[:-1] + t[1:])
    _, _, _, v, w = trajectory.sample(mid)
    return mid, np.asarray(v, dtype=float), np.asarray(w, dtype=float)


def _violation(slot, quantity, values, bad, worst, times, x, y, limit, t0, note=''):
    index = np.flatnonzero(bad)
    i = int(index[worst(values[index])])
    return Violation(slot, quantity, float(times[i] - t0), float(x[i]), float(y[i]),
                     float(values[i]), float(limit), int(index.size),
                     float(times[index[0]] - t0), float(times[index[-1]] - t0), note)


def check_feasibility(reference, formation, limits, slots=None):
    """Every way the slot trajectories break ``limits`` (:class:`SlotLimits`): a list of
    :class:`Violation`, one per slot and quantity (its worst segment), empty when every robot
    can drive its slot. ``slots``: the :func:`slot_trajectories` of ``reference`` (computed
    when None).

    Checked on the slot's own segments, the feed-forward the tracker receives: its speed |v|
    and turn rate |w|, the changes of v and w between consecutive segments over their time
    (the start from rest and the stop at the end belong to the path, as for one robot, and are
    not counted), and its forward speed: the slot's velocity along the formation's heading,
    which must exceed ``min_forward_speed`` wherever the slot moves (it turns negative on the
    inner side of a turn whose radius is smaller than the slot's lateral offset). Slots closer
    than twice the footprint radius collide and are reported as ``separation``.
    """
    if not isinstance(limits, SlotLimits):
        raise FormationError('limits must be SlotLimits, got %r' % (limits,))
    slots = slot_trajectories(reference, formation) if slots is None else slots
    heading = _reference_frames(reference)
    t0 = float(reference.t[0])
    violations = []
    if limits.footprint_radius > 0.0 and len(formation.slots) > 1:
        distance, a, b = formation.min_separation()
        if distance < 2.0 * limits.footprint_radius:
            violations.append(Violation(a, 'separation', 0.0, 0.0, 0.0, distance,
                                        2.0 * limits.footprint_radius, 1, 0.0, 0.0,
                                        'slots %s and %s overlap: footprint radius %.3f m'
                                        % (a, b, limits.footprint_radius)))
    _, ref_v, ref_w = _segment_values(reference)
    mid_heading = 0.5 * (heading[:-1] + heading[1:])
    direction = np.where(ref_v < 0.0, -1.0, 1.0)     # a reversing formation: its motion's sense
    dt = np.diff(reference.t)
    for slot in formation.slots:
        trajectory = slots[slot.name]
        mid, v, w = _segment_values(trajectory)
        mx = 0.5 * (trajectory.x[:-1] + trajectory.x[1:])
        my = 0.5 * (trajectory.y[:-1] + trajectory.y[1:])
        dx, dy = np.diff(trajectory.x), np.diff(trajectory.y)
        moving = np.hypot(dx, dy) > _MOVING_M
        forward = direction * (dx * np.cos(mid_heading) + dy * np.sin(mid_heading)) / dt
        bad = moving & ~(forward > limits.min_forward_speed)
        if bad.any():
            index = np.flatnonzero(bad)
            i = int(index[np.argmin(forward[index])])
            turn = abs(ref_w[i]) > 1e-12
            note = ('%s side of a turn of radius %.2f m; the slot is %.2f m to the %s'
                    % ('inner' if ref_w[i] * slot.left > 0.0 else 'outer',
                       abs(ref_v[i] / ref_w[i]) if turn else math.inf, abs(slot.left),
                       'left' if slot.left > 0.0 else 'right')) if turn else ''
            violations.append(_violation(slot.name, 'forward_speed', forward, bad, np.argmin, mid,
                                         mx, my, limits.min_forward_speed, t0, note))
        for quantity, values, limit in (('linear_velocity', v, limits.max_linear_velocity),
                                        ('angular_velocity', w, limits.max_angular_velocity)):
            bad = np.abs(values) > limit
            if bad.any():
                violations.append(_violation(slot.name, quantity, values, bad,
                                             lambda a: np.argmax(np.abs(a)), mid, mx, my, limit, t0))
        if mid.size > 1:
            gap = np.diff(mid)
            node_x, node_y = trajectory.x[1:-1], trajectory.y[1:-1]
            for quantity, values, limit in (
                    ('linear_acceleration', np.diff(v) / gap, limits.max_linear_acceleration),
                    ('angular_acceleration', np.diff(w) / gap, limits.max_angular_acceleration)):
                bad = np.abs(values) > limit
                if bad.any():
                    violations.append(_violation(slot.name, quantity, values, bad,
                                                 lambda a: np.argmax(np.abs(a)),
                                                 trajectory.t[1:-1], node_x, node_y, limit, t0))
    return violations


@dataclass(frozen=True)
class FormationPlan:
    """The slot trajectories of one path and what keeps them from being driven."""

    formation: Formation
    reference: Trajectory
    slots: dict                       # slot name -> Trajectory
    violations: tuple                 # Violation, ...

    @property
    def feasible(self):
        return not self.violations

    def infeasible_slots(self):
        """Names of the slots with at least one violation (formation order)."""
        bad = {violation.slot for violation in self.violations}
        return tuple(name for name in self.formation.names if name in bad)


def plan_formation(reference, formation, limits):
    """:func:`slot_trajectories` and :func:`check_feasibility` in one :class:`FormationPlan`."""
    slots = slot_trajectories(reference, formation)
    return FormationPlan(formation, reference, slots,
                         tuple(check_feasibility(reference, formation, limits, slots)))


def formation_config(path=None):
    """The ``config/formations.yaml`` mapping (or ``path``'s), for the sections other rooms read
    (``metrics:``)."""
    return load_yaml(_formations_file(path))


__all__ = ['Formation', 'FormationError', 'FormationPlan', 'QUANTITIES', 'Slot',
           'SlotLimits', 'Violation', 'check_feasibility', 'formation_config',
           'formation_from_offsets', 'load_formation', 'load_slot_limits', 'plan_formation',
           'slot_headings', 'slot_positions', 'slot_trajectories']
