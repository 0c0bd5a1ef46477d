"""Reference trajectories and the package's path-projection helper.

A :class:`Trajectory` is a polyline of reference points (x, y) [m] with times t [s] and optional
headings theta [rad]. Timed trajectories are sampled by time (:meth:`Trajectory.sample`): the
reference pose and the feed-forward velocities (V, W) of the unicycle model, eq. (1),
consistent with the polyline. Untimed (geometric) paths are followed by progress along the path,
found with :func:`project_onto_polyline` (which :mod:`robust_tracker.evaluate.metrics` uses as well).

The built-ins reproduce the references of the seed paper's Sect. 6: ``abrupt`` (Figs. 10-11),
``sinusoid`` (Fig. 12, the robot starting off the path), plus ``line_offset``, ``circle`` and
``figure_eight``; every number lives in ``config/trajectories.yaml``. :func:`load_csv` reads a
``t,x,y[,theta]`` file. No rclpy.
"""
from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field
import math
import os

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, require_list, require_section

BUILTIN_TRAJECTORIES = ('abrupt', 'sinusoid', 'line_offset', 'circle', 'figure_eight')
# Built-ins outside the benchmark set above (which benchmarks, tuning and launch files enumerate):
# references for particular experiments, e.g. the convoy's leader speed step.
EXTRA_TRAJECTORIES = ('figure_eight_step', 'line_step', 'stops', 'sharp_corners', 'parking')
CSV_HEADERS = (('t', 'x', 'y'), ('t', 'x', 'y', 'theta'))
_PROJECTION_CHUNK = 1 << 14  # points x segments per block of the batch projection (cache-sized)
# Above this many point-segment pairs the batch projection prunes with a k-d tree instead of
# comparing every pair (same result; the brute force is quadratic in the path's length).
_PROJECTION_BRUTE_FORCE_MAX = 1 << 22


class TrajectoryError(ValueError):
    """A trajectory, its file or a query on it is invalid (the message says why)."""


def _wrap(angles):
    """Angles wrapped to (-pi, pi] (numpy)."""
    wrapped = np.mod(np.asarray(angles, dtype=float) + np.pi, 2.0 * np.pi)
    wrapped = np.where(wrapped <= 0.0, wrapped + 2.0 * np.pi, wrapped)
    return wrapped - np.pi


def _wrap_scalar(angle):
    wrapped = math.fmod(angle + math.pi, 2.0 * math.pi)
    if wrapped <= 0.0:
        wrapped += 2.0 * math.pi
    return wrapped - math.pi


def _readonly(array):
    array = np.array(array, dtype=np.float64, copy=True)
    array.flags.writeable = False
    return array


def _as_vector(value, what, name):
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TrajectoryError('trajectory %r: %s must be numeric, got %r' % (name, what, value)) from None
    if array.ndim != 1:
        raise TrajectoryError('trajectory %r: %s must be a 1-D array, got shape %s'
                              % (name, what, array.shape))
    return array


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Reference path: points (x, y) [m] at times t [s], optional headings theta [rad].

    ``timed=False`` marks an untimed geometric path (``t`` is then only a parameter along it and
    is not required to increase); ``start_pose`` (x, y, theta) is where the robot starts when it
    does not start on the first reference point facing the path (Fig. 12). Arrays are stored as
    read-only float64 copies. Derived data (arc lengths, node headings, segment velocities) is
    computed once here.
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray | None = None
    timed: bool = True
    start_pose: tuple | None = None
    _s: np.ndarray = field(init=False, repr=False, compare=False)
    _heading: np.ndarray = field(init=False, repr=False, compare=False)
    _seg_v: np.ndarray = field(init=False, repr=False, compare=False)
    _seg_w: np.ndarray = field(init=False, repr=False, compare=False)
    _direction: np.ndarray = field(init=False, repr=False, compare=False)
    _lists: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        name = self.name
        if not isinstance(name, str) or not name:
            raise TrajectoryError('trajectory name must be a non-empty string, got %r' % (name,))
        if not isinstance(self.timed, (bool, np.bool_)):
            raise TrajectoryError('trajectory %r: timed must be True or False, got %r' % (name, self.timed))
        arrays = {'t': self.t, 'x': self.x, 'y': self.y}
        if self.theta is not None:
            arrays['theta'] = self.theta
        arrays = {key: _as_vector(value, key, name) for key, value in arrays.items()}
        for key, array in arrays.items():
            if array.size == 0:
                raise TrajectoryError('trajectory %r: %s is empty' % (name, key))
        lengths = {key: array.size for key, array in arrays.items()}
        if len(set(lengths.values())) != 1:
            raise TrajectoryError('trajectory %r: arrays have mismatched lengths %s'
                                  % (name, ', '.join('%s=%d' % item for item in lengths.items())))
        count = lengths['t']
        if count < 2:
            raise TrajectoryError('trajectory %r: needs at least 2 points, got %d' % (name, count))
        for key, array in arrays.items():
            bad = np.flatnonzero(~np.isfinite(array))
            if bad.size:
                raise TrajectoryError('trajectory %r: %s[%d] is %r (NaN/inf not allowed)'
                                      % (name, key, bad[0], float(array[bad[0]])))
        t, x, y = arrays['t'], arrays['x'], arrays['y']
        dt = np.diff(t)
        dx = np.diff(x)
        dy = np.diff(y)
        seg_len = np.hypot(dx, dy)
        if self.timed:
            bad = np.flatnonzero(~(dt > 0.0))
            if bad.size:
                raise TrajectoryError('trajectory %r: t must be strictly increasing, but t[%d] = %r '
                                      'and t[%d] = %r' % (name, bad[0], float(t[bad[0]]),
                                                          bad[0] + 1, float(t[bad[0] + 1])))
        else:
            bad = np.flatnonzero(seg_len == 0.0)
            if bad.size:
                raise TrajectoryError('trajectory %r: untimed path has consecutive duplicate points '
                                      '%d and %d at (%r, %r)' % (name, bad[0], bad[0] + 1,
                                                                 float(x[bad[0]]), float(y[bad[0]])))
        total = float(seg_len.sum())
        if not total > 0.0:
            raise TrajectoryError('trajectory %r: zero total length (all points coincide)' % name)
        start = self.start_pose
        if start is not None:
            try:
                start = tuple(float(value) for value in start)
            except (TypeError, ValueError):
                raise TrajectoryError('trajectory %r: start_pose must be (x, y, theta), got %r'
                                      % (name, self.start_pose)) from None
            if len(start) != 3 or not all(math.isfinite(value) for value in start):
                raise TrajectoryError('trajectory %r: start_pose must be three finite numbers '
                                      '(x, y, theta), got %r' % (name, self.start_pose))
        # segment directions (zero-length segments inherit a neighbour's) and node headings
        moving = seg_len > 0.0
        index = np.where(moving, np.arange(seg_len.size), -1)
        index = np.maximum.accumulate(index)
        first = int(np.argmax(moving))
        index = np.where(index < 0, first, index)
        phi = np.unwrap(np.arctan2(dy, dx)[index])
        if 'theta' in arrays:
            heading = np.unwrap(arrays['theta'])
        else:
            heading = np.empty(count)
            heading[0] = phi[0]
            heading[-1] = phi[-1]
            heading[1:-1] = 0.5 * (phi[:-1] + phi[1:])
        mean_heading = 0.5 * (heading[:-1] + heading[1:])
        direction = np.where(np.cos(phi - mean_heading) < 0.0, -1.0, 1.0)
        if self.timed:
            seg_v = np.where(moving, direction * seg_len / dt, 0.0)
            seg_w = np.diff(heading) / dt
        else:
            seg_v = np.zeros(count - 1)
            seg_w = np.zeros(count - 1)
        setattr_ = object.__setattr__
        setattr_(self, 't', _readonly(t))
        setattr_(self, 'x', _readonly(x))
        setattr_(self, 'y', _readonly(y))
        setattr_(self, 'theta', _readonly(arrays['theta']) if 'theta' in arrays else None)
        setattr_(self, 'timed', bool(self.timed))
        setattr_(self, 'start_pose', start)
        setattr_(self, '_s', _readonly(np.concatenate(([0.0], np.cumsum(seg_len)))))
        setattr_(self, '_heading', _readonly(heading))
        setattr_(self, '_seg_v', _readonly(seg_v))
        setattr_(self, '_seg_w', _readonly(seg_w))
        setattr_(self, '_direction', _readonly(direction))
        # plain-float copies for the scalar fast path of sample()
        setattr_(self, '_lists', (t.tolist(), x.tolist(), y.tolist(), heading.tolist(),
                                  seg_v.tolist(), seg_w.tolist()))

    @classmethod
    def from_path(cls, name, x, y, theta=None, start_pose=None):
        """Untimed geometric path through (x, y); its parameter ``t`` is the arc length [m]."""
        x = _as_vector(x, 'x', name)
        y = _as_vector(y, 'y', name)
        if x.size != y.size:
            raise TrajectoryError('trajectory %r: arrays have mismatched lengths x=%d, y=%d'
                                  % (name, x.size, y.size))
        with np.errstate(invalid='ignore'):
            s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y))))) if x.size else x
        return cls(name, s, x, y, theta, timed=False, start_pose=start_pose)

    # -- geometry ------------------------------------------------------------------------------
    def __len__(self):
        return int(self.t.size)

    @property
    def duration(self):
        """t[-1] - t[0] [s] (for an untimed path: the span of its parameter)."""
        return float(self.t[-1] - self.t[0])

    @property
    def length(self):
        """Arc length of the polyline [m]."""
        return float(self._s[-1])

    @property
    def arc_lengths(self):
        """Cumulative arc length at every point [m] (read-only, starts at 0)."""
        return self._s

    @property
    def travel_directions(self):
        """Per segment, +1 where the heading points along the direction of travel and -1 where it
        opposes it (a segment driven backwards: the navigation stack's convention for pose
        headings); a zero-length segment has its neighbour's direction of travel."""
        return self._direction

    @property
    def headings(self):
        """Reference heading at every point [rad, wrapped]: theta if given, else the path
        direction (the mean of the adjacent segments' directions at interior points)."""
        return _wrap(self._heading)

    def initial_pose(self):
        """Where the robot starts: ``start_pose`` if set, else the first point facing the path."""
        if self.start_pose is not None:
            return self.start_pose
        return float(self.x[0]), float(self.y[0]), float(_wrap(self._heading[0]))

    def final_pose(self):
        """The last reference point and heading (x [m], y [m], theta [rad])."""
        return float(self.x[-1]), float(self.y[-1]), float(_wrap(self._heading[-1]))

    # -- sampling ------------------------------------------------------------------------------
    def sample(self, t):
        """Reference (x, y, theta, v, w) at time(s) ``t`` [s].

        Position and heading are interpolated linearly between the points; v [m/s] and w
        [rad/s] are those of the segment, consistent with the geometry (v = segment length / its
        duration, signed by the heading; w = heading change / duration). Without a given theta
        the heading at a point is the mean direction of its two segments, so a corner's turn is
        spread over the segments on either side of it and w integrates to the turn exactly. Outside [t0, tN] the
        reference is held at the first/last point with v = w = 0 (zero after the end). Scalars
        give floats, arrays give arrays.
        """
        if not self.timed:
            raise TrajectoryError('trajectory %r is an untimed path: it has no time-indexed '
                                  'reference (use project() / sample_arc())' % self.name)
        if type(t) is float or type(t) is int:
            return self._sample_scalar(float(t))
        query = np.asarray(t, dtype=np.float64)
        if not np.all(np.isfinite(query)):
            raise TrajectoryError('trajectory %r: sample time must be finite, got %r' % (self.name, t))
        times = self.t
        last = times.size - 2
        index = np.clip(np.searchsorted(times, query, side='right') - 1, 0, last)
        t0 = times[index]
        span = times[index + 1] - t0
        frac = np.clip((query - t0) / span, 0.0, 1.0)
        x = self.x[index] + frac * (self.x[index + 1] - self.x[index])
        y = self.y[index] + frac * (self.y[index + 1] - self.y[index])
        heading = self._heading
        theta = _wrap(heading[index] + frac * (heading[index + 1] - heading[index]))
        outside = (query < times[0]) | (query >= times[-1])
        v = np.where(outside, 0.0, self._seg_v[index])
        w = np.where(outside, 0.0, self._seg_w[index])
        if query.ndim == 0:
            return float(x), float(y), float(theta), float(v), float(w)
        return x, y, theta, v, w

    def _sample_scalar(self, t):
        if not math.isfinite(t):
            raise TrajectoryError('trajectory %r: sample time must be finite, got %r' % (self.name, t))
        times, xs, ys, heading, seg_v, seg_w = self._lists
        if t < times[0]:
            return xs[0], ys[0], _wrap_scalar(heading[0]), 0.0, 0.0
        if t >= times[-1]:
            return xs[-1], ys[-1], _wrap_scalar(heading[-1]), 0.0, 0.0
        i = bisect_right(times, t) - 1
        frac = (t - times[i]) / (times[i + 1] - times[i])
        return (xs[i] + frac * (xs[i + 1] - xs[i]), ys[i] + frac * (ys[i + 1] - ys[i]),
                _wrap_scalar(heading[i] + frac * (heading[i + 1] - heading[i])), seg_v[i], seg_w[i])

    def sample_arc(self, s):
        """Reference (x, y, theta) at arc length(s) ``s`` [m] along the path, clamped to
        [0, length]; works for timed and untimed paths. theta is linear in arc length on each
        segment between the point headings (:attr:`headings`), as in :meth:`sample`."""
        query = np.asarray(s, dtype=np.float64)
        if not np.all(np.isfinite(query)):
            raise TrajectoryError('trajectory %r: arc length must be finite, got %r' % (self.name, s))
        arc = self._s
        query = np.clip(query, 0.0, arc[-1])
        index = np.clip(np.searchsorted(arc, query, side='right') - 1, 0, arc.size - 2)
        span = arc[index + 1] - arc[index]
        with np.errstate(invalid='ignore', divide='ignore'):
            frac = np.where(span > 0.0, (query - arc[index]) / span, 0.0)
        frac = np.clip(frac, 0.0, 1.0)
        x = self.x[index] + frac * (self.x[index + 1] - self.x[index])
        y = self.y[index] + frac * (self.y[index + 1] - self.y[index])
        heading = self._heading
        theta = _wrap(heading[index] + frac * (heading[index + 1] - heading[index]))
        if query.ndim == 0:
            return float(x), float(y), float(theta)
        return x, y, theta

    def project(self, px, py, hint=None, window=None):
        """:func:`project_onto_polyline` of point(s) (px, py) onto this trajectory."""
        return _project(self.x, self.y, self._s, px, py, hint, window)


# ---------------------------------------------------------------------------------------------
# projection
# ---------------------------------------------------------------------------------------------
_DEFAULTS = {}


def _default(key):
    """A number from config/trajectories.yaml (read once)."""
    if key not in _DEFAULTS:
        path = config_path('trajectories.yaml')
        _DEFAULTS[key] = require(load_yaml(path), key, path, positive=True)
    return _DEFAULTS[key]


def _polyline(xs, ys):
    xs = np.asarray(xs, dtype=np.float64)
    ys = np.asarray(ys, dtype=np.float64)
    if xs.ndim != 1 or ys.ndim != 1 or xs.size != ys.size:
        raise TrajectoryError('polyline: xs and ys must be 1-D arrays of the same length, got %s and %s'
                              % (xs.shape, ys.shape))
    if xs.size < 2:
        raise TrajectoryError('polyline: needs at least 2 points, got %d' % xs.size)
    if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
        raise TrajectoryError('polyline: points must be finite (no NaN/inf)')
    return xs, ys


def _closest_on_segments(x0, y0, dx, dy, px, py):
    """Foot parameter, foot point and squared distance of (px, py) on each segment."""
    length2 = dx * dx + dy * dy
    length2[length2 == 0.0] = 1.0  # a zero-length segment has dx = dy = 0, so u = 0 below
    u = ((px - x0) * dx + (py - y0) * dy) / length2
    np.maximum(u, 0.0, out=u)
    np.minimum(u, 1.0, out=u)
    fx = x0 + u * dx
    fy = y0 + u * dy
    ex = fx - px
    ey = fy - py
    return u, fx, fy, ex * ex + ey * ey


def project_onto_polyline(xs, ys, px, py, hint=None, window=None, arc_lengths=None):
    """Closest point of the polyline (xs, ys) to the point (px, py) [m].

    Returns ``(arc_s, distance, segment_index, foot_x, foot_y)``: the arc length [m] from the
    first point to the foot of the perpendicular, the distance [m] to it, the segment
    (``i`` joins points ``i`` and ``i + 1``) and the foot point itself. Without ``hint`` the whole
    polyline is searched (the first segment wins a tie). With ``hint`` (a previous segment
    index) only segments from ``hint`` up to ``window`` metres of path ahead of it are searched
    (default ``projection.window_m`` in ``config/trajectories.yaml``), so progress along a path
    that crosses itself (the figure-eight) never jumps to the other branch.

    ``px, py`` may be arrays (no hint then); the results are then arrays. ``arc_lengths``
    (cumulative, as :attr:`Trajectory.arc_lengths`) saves recomputing them. Vectorised numpy.
    """
    xs, ys = _polyline(xs, ys)
    if arc_lengths is None:
        arc_lengths = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(ys)))))
    else:
        arc_lengths = np.asarray(arc_lengths, dtype=np.float64)
        if arc_lengths.shape != xs.shape:
            raise TrajectoryError('projection: arc_lengths must have one entry per point')
    return _project(xs, ys, arc_lengths, px, py, hint, window)


def _project(xs, ys, arc_lengths, px, py, hint, window):
    segments = xs.size - 1
    if type(px) is float and type(py) is float:
        if not (math.isfinite(px) and math.isfinite(py)):
            raise TrajectoryError('projection: the point must be finite, got (%r, %r)' % (px, py))
        return _project_one(xs, ys, arc_lengths, px, py, hint, window, segments)
    point_x = np.asarray(px, dtype=np.float64)
    point_y = np.asarray(py, dtype=np.float64)
    if point_x.shape != point_y.shape:
        raise TrajectoryError('projection: px and py must have the same shape, got %s and %s'
                              % (point_x.shape, point_y.shape))
    if not (np.isfinite(point_x).all() and np.isfinite(point_y).all()):
        raise TrajectoryError('projection: the point must be finite, got (%r, %r)' % (px, py))
    if point_x.ndim > 0:
        if hint is not None:
            raise TrajectoryError('projection: a hint is only accepted for a single point')
        return _project_many(xs, ys, arc_lengths, point_x.ravel(), point_y.ravel(), point_x.shape)
    return _project_one(xs, ys, arc_lengths, float(point_x), float(point_y), hint, window, segments)


def _project_one(xs, ys, arc_lengths, px, py, hint, window, segments):
    if hint is None:
        lo, hi = 0, segments
    else:
        if isinstance(hint, bool) or not isinstance(hint, (int, np.integer)):
            raise TrajectoryError('projection: hint must be a segment index (int), got %r' % (hint,))
        if not 0 <= hint < segments:
            raise TrajectoryError('projection: hint %d outside the segments 0..%d' % (hint, segments - 1))
        if window is None:
            window = _default('projection.window_m')
        if not window >= 0.0:
            raise TrajectoryError('projection: window must be >= 0 m, got %r' % (window,))
        lo = int(hint)
        hi = int(np.searchsorted(arc_lengths, arc_lengths[lo] + window, side='right'))
        hi = min(segments, max(hi, lo + 1))
    x0 = xs[lo:hi]
    y0 = ys[lo:hi]
    dx = xs[lo + 1:hi + 1] - x0
    dy = ys[lo + 1:hi + 1] - y0
    u, fx, fy, d2 = _closest_on_segments(x0, y0, dx, dy, px, py)
    best = int(np.argmin(d2))
    index = lo + best
    arc = arc_lengths[index] + u[best] * (arc_lengths[index + 1] - arc_lengths[index])
    return float(arc), math.sqrt(float(d2[best])), index, float(fx[best]), float(fy[best])


def _squared_distances(px, py, x0, y0, dx, dy, inverse):
    """Squared distance from each point (rows) to each segment (columns), the same arithmetic
    for the brute-force blocks and the candidate sets of :func:`_nearest_segments_pruned`."""
    ex = x0[None, :] - px[:, None]      # from the point to the segment starts
    ey = y0[None, :] - py[:, None]
    u = ex * dx
    u += ey * dy
    u *= -inverse
    np.clip(u, 0.0, 1.0, out=u)
    ex += u * dx                        # from the point to the feet
    ey += u * dy
    ex *= ex
    ey *= ey
    ex += ey
    return ex


def _nearest_segments_pruned(px, py, x0, y0, dx, dy, inverse):
    """Index of the closest segment to each point, like the brute-force search (the first
    segment wins a tie) but in O((points + segments) log segments) for paths of many segments.

    A k-d tree holds the segment midpoints m_i; a segment of half-length h_i is no closer to p
    than |p - m_i| - h_i. The segment j of the nearest midpoint bounds the answer by
    D_j = dist(p, segment j), so only midpoints within D_j + max h_i can hold the closest segment;
    those candidates are compared exactly.
    """
    from scipy.spatial import cKDTree
    mx, my = x0 + 0.5 * dx, y0 + 0.5 * dy
    half = 0.5 * np.sqrt(dx * dx + dy * dy)
    reach = float(np.max(half))
    tree = cKDTree(np.column_stack((mx, my)))
    _, nearest = tree.query(np.column_stack((px, py)))
    nearest = np.asarray(nearest, dtype=np.intp)
    bound = np.sqrt(_squared_distances_pairwise(px, py, x0[nearest], y0[nearest], dx[nearest],
                                                dy[nearest], inverse[nearest]))
    radius = (bound + reach) * (1.0 + 1e-9) + 1e-12   # a float-rounding margin, never tighter
    seg = np.empty(px.size, dtype=np.intp)
    for k in range(px.size):
        candidates = np.array(sorted(tree.query_ball_point((px[k], py[k]), radius[k])),
                              dtype=np.intp)
        d2 = _squared_distances(px[k:k + 1], py[k:k + 1], x0[candidates], y0[candidates],
                                dx[candidates], dy[candidates], inverse[candidates])[0]
        seg[k] = candidates[int(np.argmin(d2))]
    return seg


def _squared_distances_pairwise(px, py, x0, y0, dx, dy, inverse):
    """Squared distance from point k to segment k (arrays of equal length)."""
    ex = x0 - px
    ey = y0 - py
    u = np.clip(-(ex * dx + ey * dy) * inverse, 0.0, 1.0)
    ex = ex + u * dx
    ey = ey + u * dy
    return ex * ex + ey * ey


def _project_many(xs, ys, arc_lengths, px, py, shape):
    x0 = xs[:-1]
    y0 = ys[:-1]
    dx = np.diff(xs)
    dy = np.diff(ys)
    length2 = dx * dx + dy * dy
    inverse = np.divide(1.0, length2, out=np.zeros_like(length2), where=length2 > 0.0)
    count = px.size
    if count * x0.size > _PROJECTION_BRUTE_FORCE_MAX and x0.size > 1:
        seg = _nearest_segments_pruned(px, py, x0, y0, dx, dy, inverse)
    else:
        seg = np.empty(count, dtype=np.intp)
        chunk = max(1, _PROJECTION_CHUNK // max(1, x0.size))
        for start in range(0, count, chunk):
            stop = min(count, start + chunk)
            seg[start:stop] = np.argmin(_squared_distances(
                px[start:stop], py[start:stop], x0, y0, dx, dy, inverse), axis=1)
    u, fx, fy, d2 = _closest_on_segments(x0[seg], y0[seg], dx[seg], dy[seg], px, py)
    arc = arc_lengths[seg] + u * (arc_lengths[seg + 1] - arc_lengths[seg])
    return (arc.reshape(shape), np.sqrt(d2).reshape(shape), seg.reshape(shape),
            fx.reshape(shape), fy.reshape(shape))


# ---------------------------------------------------------------------------------------------
# built-in trajectories
# ---------------------------------------------------------------------------------------------
def _time_grid(duration, period, extra=()):
    """Times 0, period, 2 period, ..., duration, plus ``extra`` (corner times), sorted unique.

    Regular times closer than half a period to an extra time are dropped, so no segment next to
    a corner is shorter than half a period (a sliver would give a huge feed-forward w).
    """
    grid = np.arange(0.0, duration, period)
    extra = np.asarray(extra, dtype=float)
    if extra.size:
        gap = np.min(np.abs(grid[:, None] - extra[None, :]), axis=1)
        grid = grid[(gap >= 0.5 * period) | (grid == 0.0)]
    grid = np.concatenate((grid, extra, [duration]))
    grid = np.unique(grid)
    keep = np.concatenate(([True], np.diff(grid) > 1e-9 * max(1.0, duration)))
    grid = grid[keep]
    grid[-1] = duration
    return grid


def _pair(section, key, path):
    return require_list(section, key, path, length=2)


def _abrupt(cfg, period, path, name='abrupt'):
    """A polyline driven at ``speed``, standing still ``dwell[i]`` seconds at waypoint i if the
    section has a ``dwell`` list (one per waypoint)."""
    speed = require(cfg, 'speed', path, positive=True)
    points = cfg.get('waypoints')
    if not isinstance(points, list) or len(points) < 2:
        raise ConfigError('%s: %s.waypoints must be a list of at least 2 [x, y] points'
                          % (path, name))
    corners = np.array([require_list({'p': point}, 'p', path, length=2) for point in points])
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(corners, axis=0).T))))
    if np.any(np.diff(arc) <= 0.0):
        raise ConfigError('%s: %s.waypoints has repeated consecutive points' % (path, name))
    dwell = (np.array(require_list(cfg, 'dwell', '%s: %s' % (path, name), length=len(points)))
             if 'dwell' in cfg else np.zeros(len(points)))
    if np.any(dwell < 0.0):
        raise ConfigError('%s: %s.dwell must be >= 0 s' % (path, name))
    # (time, arc) knots: arrival at each waypoint, and departure after its dwell
    arrival = arc / speed + np.concatenate(([0.0], np.cumsum(dwell[:-1])))
    departure = arrival + dwell
    knot_t = np.ravel(np.column_stack([arrival, departure]))
    knot_s = np.repeat(arc, 2)
    keep = np.concatenate(([True], np.diff(knot_t) > 0.0))
    knot_t, knot_s = knot_t[keep], knot_s[keep]
    t = _time_grid(knot_t[-1], period, knot_t)
    s = np.interp(t, knot_t, knot_s)
    return Trajectory(name, t, np.interp(s, arc, corners[:, 0]), np.interp(s, arc, corners[:, 1]))


def _sinusoid(cfg, period, path):
    x0, y0 = _pair(cfg, 'origin', path)
    amplitude = require(cfg, 'amplitude', path, minimum=0.0)
    wavelength = require(cfg, 'wavelength', path, positive=True)
    length_x = require(cfg, 'length_x', path, positive=True)
    speed_x = require(cfg, 'speed_x', path, positive=True)
    start = require_list(cfg, 'start_pose', path, length=3)
    t = _time_grid(length_x / speed_x, period)
    k = 2.0 * math.pi / wavelength
    phase = k * speed_x * t
    x = x0 + speed_x * t
    y = y0 + amplitude * np.sin(phase)
    theta = np.arctan2(amplitude * k * speed_x * np.cos(phase), speed_x)
    return Trajectory('sinusoid', t, x, y, theta, start_pose=tuple(start))


def _line_offset(cfg, period, path):
    x0, y0 = _pair(cfg, 'origin', path)
    heading = require(cfg, 'heading', path)
    length = require(cfg, 'length', path, positive=True)
    speed = require(cfg, 'speed', path, positive=True)
    offset = require(cfg, 'lateral_offset', path)
    t = _time_grid(length / speed, period)
    s = speed * t
    x = x0 + s * math.cos(heading)
    y = y0 + s * math.sin(heading)
    start = (x0 - offset * math.sin(heading), y0 + offset * math.cos(heading), heading)
    return Trajectory('line_offset', t, x, y, np.full(t.size, heading), start_pose=start)


def _circle(cfg, period, path):
    cx, cy = _pair(cfg, 'center', path)
    radius = require(cfg, 'radius', path, positive=True)
    speed = require(cfg, 'speed', path, positive=True)
    laps = require(cfg, 'laps', path, positive=True)
    t = _time_grid(laps * 2.0 * math.pi * radius / speed, period)
    angle = speed * t / radius              # swept angle, counter-clockwise from the bottom
    x = cx + radius * np.sin(angle)
    y = cy - radius * np.cos(angle)
    return Trajectory('circle', t, x, y, angle)


def _figure_eight(cfg, period, path):
    cx, cy = _pair(cfg, 'center', path)
    a = require(cfg, 'half_width', path, positive=True)
    duration = require(cfg, 'period', path, positive=True)
    t = _time_grid(duration, period)
    omega = 2.0 * math.pi / duration
    x = cx + a * np.sin(omega * t)
    y = cy + 0.5 * a * np.sin(2.0 * omega * t)
    theta = np.arctan2(a * omega * np.cos(2.0 * omega * t), a * omega * np.cos(omega * t))
    return Trajectory('figure_eight', t, x, y, theta)


def _speed_step_profile(length, cfg, period, path):
    """``(t, s)``: times [s] and arc coordinates [m] of a path of ``length`` driven at a constant
    path speed ``speed`` that steps up by ``speed_step`` at ``step_time`` (``cfg``): the leader's
    speed step of the convoy's string-stability test (a step in V only; W follows the path's
    curvature)."""
    v0 = require(cfg, 'speed', path, positive=True)
    dv = require(cfg, 'speed_step', path)
    t_step = require(cfg, 'step_time', path, minimum=0.0)
    v1 = v0 + dv
    if not v1 > 0.0:
        raise ConfigError('%s: speed + speed_step must be > 0 m/s, got %r' % (path, v1))
    s_step = v0 * t_step
    duration = length / v0 if s_step >= length else t_step + (length - s_step) / v1
    t = _time_grid(duration, period, extra=(t_step,) if 0.0 < t_step < duration else ())
    s = np.where(t <= t_step, v0 * t, s_step + v1 * (t - t_step))
    s[-1] = length
    return t, s


def _figure_eight_step(cfg, period, path):
    """The figure-eight's lemniscate (``center``, ``half_width``, ``laps`` figures) with the speed
    step of :func:`_speed_step_profile`."""
    cx, cy = _pair(cfg, 'center', path)
    a = require(cfg, 'half_width', path, positive=True)
    laps = require(cfg, 'laps', path, positive=True)
    u = np.linspace(0.0, 2.0 * math.pi * laps, int(20000 * laps) + 1)
    gx, gy = cx + a * np.sin(u), cy + 0.5 * a * np.sin(2.0 * u)
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(gx), np.diff(gy)))))
    t, s = _speed_step_profile(float(arc[-1]), cfg, period, path)
    along = np.interp(s, arc, u)
    x, y = cx + a * np.sin(along), cy + 0.5 * a * np.sin(2.0 * along)
    theta = np.arctan2(a * np.cos(2.0 * along), a * np.cos(along))
    return Trajectory('figure_eight_step', t, x, y, theta)


def _line_step(cfg, period, path):
    """A straight line (``start``, ``heading_deg``, ``length``) with the speed step of
    :func:`_speed_step_profile`: the convoy's step response without curvature, so that what
    grows down the chain is the follow loop's own doing."""
    sx, sy = _pair(cfg, 'start', path)
    heading = math.radians(require(cfg, 'heading_deg', path))
    length = require(cfg, 'length', path, positive=True)
    t, s = _speed_step_profile(length, cfg, period, path)
    return Trajectory('line_step', t, sx + s * math.cos(heading), sy + s * math.sin(heading),
                      np.full(t.shape, heading))


def _leg_poses(start, direction, length, turn, s):
    """Poses (x, y, heading) at arc lengths ``s`` along one leg from ``start`` (x, y, heading):
    straight (``turn`` 0) or a circular arc turning the heading by ``turn`` [rad] over
    ``length``, driven forwards (``direction`` +1) or backwards (-1: the heading opposes the
    direction of travel)."""
    x0, y0, heading0 = start
    curvature = turn / length
    heading = heading0 + curvature * s
    if curvature == 0.0:
        x = x0 + direction * s * math.cos(heading0)
        y = y0 + direction * s * math.sin(heading0)
    else:
        x = x0 + direction * (np.sin(heading) - math.sin(heading0)) / curvature
        y = y0 - direction * (np.cos(heading) - math.cos(heading0)) / curvature
    return x, y, heading


def _parking(cfg, period, path):
    """A manoeuvre of straight and circular legs, each driven forwards or backwards (pose headings
    opposing the travel), at one constant ``speed`` along the path: the direction of travel
    reverses at once at a cusp, as a planner that stamps its poses at a constant speed gives it."""
    start = tuple(require_list(cfg, 'start', path, length=3))
    speed = require(cfg, 'speed', path, positive=True)
    legs = cfg.get('legs')
    if not isinstance(legs, list) or not legs:
        raise ConfigError('%s: parking.legs must be a list of [direction, length, turn] legs' % path)
    legs = [require_list({'leg': leg}, 'leg', path, length=3) for leg in legs]
    if any(direction not in (-1.0, 1.0) or not length > 0.0 for direction, length, _ in legs):
        raise ConfigError('%s: parking.legs: direction must be 1 or -1 and length > 0' % path)
    edges = np.concatenate(([0.0], np.cumsum([length for _, length, _ in legs])))
    t = _time_grid(edges[-1] / speed, period, edges / speed)
    s = np.minimum(t * speed, edges[-1])
    x, y, theta = np.empty(s.size), np.empty(s.size), np.empty(s.size)
    pose = start
    for k, (direction, length, turn) in enumerate(legs):
        inside = (s >= edges[k]) & ((s < edges[k + 1]) | (k == len(legs) - 1))
        x[inside], y[inside], theta[inside] = _leg_poses(pose, direction, length, turn,
                                                         s[inside] - edges[k])
        end = _leg_poses(pose, direction, length, turn, np.array([length]))
        pose = (float(end[0][0]), float(end[1][0]), float(end[2][0]))
    return Trajectory('parking', t, x, y, theta)


_BUILDERS = {'stops': lambda *a: _abrupt(*a, name='stops'),
             'sharp_corners': lambda *a: _abrupt(*a, name='sharp_corners'),
             'abrupt': _abrupt, 'sinusoid': _sinusoid, 'line_offset': _line_offset,
             'circle': _circle, 'figure_eight': _figure_eight,
             'figure_eight_step': _figure_eight_step, 'line_step': _line_step,
             'parking': _parking}


def builtin_trajectory(name, config_file=None):
    """The built-in trajectory ``name`` (one of :data:`BUILTIN_TRAJECTORIES`), every number read
    from ``config_file`` (default ``config/trajectories.yaml``)."""
    if name not in _BUILDERS:
        raise TrajectoryError('unknown trajectory %r; valid names: %s'
                              % (name, ', '.join(BUILTIN_TRAJECTORIES + EXTRA_TRAJECTORIES)))
    path = config_file or config_path('trajectories.yaml')
    data = load_yaml(path)
    period = require(data, 'sample_period', path, positive=True)
    section = require_section(data, name, path)
    return _BUILDERS[name](section, period, path)


def check_max_coordinate(xs, ys, max_coordinate, where):
    """Raise :class:`TrajectoryError` for the first point farther than ``max_coordinate`` [m]
    from the origin in x or y (tracker_node's ``max_path_coordinate``: beyond it no reference is
    usable, and near 1e300 the squares in the arc lengths and projections overflow).
    ``where(i)`` names point ``i`` in the message (e.g. ``'path: pose 5'``)."""
    xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    far = np.flatnonzero(np.maximum(np.abs(xs), np.abs(ys)) > max_coordinate)
    if far.size:
        i = int(far[0])
        raise TrajectoryError('%s at (%g, %g) lies beyond max_path_coordinate = %g m' % (
            where(i), xs[i], ys[i], max_coordinate))


# ---------------------------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------------------------
def load_csv(path, name=None, max_coordinate=None):
    """Read a timed trajectory from a CSV file with header ``t,x,y`` or ``t,x,y,theta``
    (s, m, m, rad). Blank lines and lines starting with ``#`` are skipped. Any problem raises
    :class:`TrajectoryError` naming the file and line: a cell that is not a finite number, and,
    with ``max_coordinate`` [m], a point beyond it (:func:`check_max_coordinate`)."""
    try:
        with open(path, 'r', encoding='utf-8-sig') as handle:
            lines = handle.read().splitlines()
    except FileNotFoundError:
        raise TrajectoryError('%s: file not found' % path) from None
    except IsADirectoryError:
        raise TrajectoryError('%s: is a directory, not a CSV file' % path) from None
    except UnicodeDecodeError:
        raise TrajectoryError('%s: not a UTF-8 text file' % path) from None
    except OSError as error:
        raise TrajectoryError('%s: cannot read (%s)' % (path, error.strerror)) from None
    rows = [(number, line) for number, line in enumerate(lines, start=1)
            if line.strip() and not line.lstrip().startswith('#')]
    expected = ' or '.join("'%s'" % ','.join(header) for header in CSV_HEADERS)
    if not rows:
        raise TrajectoryError('%s: empty file, expected the header %s' % (path, expected))
    number, header_line = rows[0]
    header = tuple(cell.strip().lower() for cell in header_line.split(','))
    if header not in CSV_HEADERS:
        raise TrajectoryError('%s:%d: header must be %s, got %r' % (path, number, expected, header_line))
    columns = [[] for _ in header]
    for number, line in rows[1:]:
        cells = line.split(',')
        if len(cells) != len(header):
            raise TrajectoryError('%s:%d: expected %d values (%s), got %d'
                                  % (path, number, len(header), ','.join(header), len(cells)))
        for column, (key, cell) in enumerate(zip(header, cells)):
            try:
                value = float(cell)
            except ValueError:
                raise TrajectoryError('%s:%d: column %s: %r is not a number'
                                      % (path, number, key, cell.strip())) from None
            if not math.isfinite(value):
                raise TrajectoryError('%s:%d: column %s: %r is not finite' % (path, number, key, cell.strip()))
            columns[column].append(value)
    if len(rows) < 3:
        raise TrajectoryError('%s: needs at least 2 data rows, got %d' % (path, len(rows) - 1))
    if max_coordinate is not None:
        check_max_coordinate(columns[1], columns[2], max_coordinate,
                             lambda i: '%s:%d: point' % (path, rows[i + 1][0]))
    if name is None:
        name = os.path.splitext(os.path.basename(str(path)))[0] or 'csv'
    theta = columns[3] if len(header) == 4 else None
    try:
        return Trajectory(name, columns[0], columns[1], columns[2], theta)
    except TrajectoryError as error:
        raise TrajectoryError('%s: %s' % (path, error)) from None


def save_csv(trajectory, path):
    """Write a timed trajectory as ``t,x,y,theta`` (theta: given or path-derived headings)."""
    if not trajectory.timed:
        raise TrajectoryError('trajectory %r is untimed; CSV files hold timed trajectories' % trajectory.name)
    theta = trajectory.theta if trajectory.theta is not None else trajectory.headings
    with open(path, 'w', encoding='utf-8') as handle:
        handle.write('t,x,y,theta\n')
        for row in zip(trajectory.t, trajectory.x, trajectory.y, theta):
            handle.write('%s\n' % ','.join(repr(float(value)) for value in row))
