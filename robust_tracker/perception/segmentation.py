"""Scan segmentation: a ``sensor_msgs/LaserScan``'s ranges split into clusters of neighbouring
returns (centroid in the sensor frame, width, point count), inf/NaN/out-of-range readings
ignored. The first stage of leader detection (paper, section 6.1)."""
import math
from dataclasses import dataclass

import numpy as np

from .config import DetectionInputError, default_config, finite_number

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Cluster:
    """A group of neighbouring laser returns.

    ``x, y``: centroid of the returns in the sensor frame [m]; ``width``: distance between the first
    and the last return [m]; ``n_points``: number of returns; ``first_index``/``last_index``: beam
    indices of the first and last return (``last_index < first_index`` for a cluster that wraps
    around the end of a 360 deg scan); ``min_range``: nearest return [m].
    """

    x: float
    y: float
    width: float
    n_points: int
    first_index: int
    last_index: int
    min_range: float

    @property
    def range(self):
        """Distance from the sensor to the centroid [m]."""
        return math.hypot(self.x, self.y)

    @property
    def bearing(self):
        """Direction of the centroid in the sensor frame [rad]."""
        return math.atan2(self.y, self.x)


class Segments:
    """Cluster arrays (internal, vectorised form of a list of :class:`Cluster`).

    ``z``: every valid return (sensor frame, complex x + i y) in cluster order, ``px, py`` its real
    and imaginary parts, ``rv`` their ranges (arrays);
    cluster ``k`` owns the returns ``starts[k]:ends[k]`` (returns of clusters dropped by
    ``min_points`` belong to none). The per-cluster fields (``width``, ``count``, ``first``,
    ``last``, ``starts``, ``ends``) are lists: a scan has a few clusters, read one by one.
    Centroids (``x, y``) and nearest ranges (``min_range``) are computed (as arrays) when first
    asked for.
    """

    __slots__ = ('width', 'count', 'first', 'last', 'z', 'px', 'py', 'rv', 'starts', 'ends', '_x', '_y', '_min_range')

    def __init__(self, width, count, first, last, z, rv, starts, ends):
        self.width, self.count, self.first, self.last = width, count, first, last
        self.z, self.px, self.py, self.rv, self.starts, self.ends = z, z.real, z.imag, rv, starts, ends
        self._x = self._y = self._min_range = None

    @staticmethod
    def empty(z=None, rv=None):
        return Segments([], [], [], [], np.zeros(0, complex) if z is None else z, np.zeros(0) if rv is None else rv,
                        [], [])

    def __len__(self):
        return len(self.width)

    def _centroids(self):
        csx = np.concatenate(([0.0], np.cumsum(self.px)))
        csy = np.concatenate(([0.0], np.cumsum(self.py)))
        starts, ends, count = (np.array(v, np.intp) for v in (self.starts, self.ends, self.count))
        self._x = (csx[ends] - csx[starts]) / count
        self._y = (csy[ends] - csy[starts]) / count

    @property
    def x(self):
        """Centroid x of each cluster [m]."""
        if self._x is None:
            self._centroids()
        return self._x

    @property
    def y(self):
        """Centroid y of each cluster [m]."""
        if self._y is None:
            self._centroids()
        return self._y

    @property
    def min_range(self):
        """Nearest return of each cluster [m]."""
        if self._min_range is None:
            if len(self):
                # minimum over [start, end) of each cluster: reduceat over interleaved bounds, every other slice
                bounds = [v for a, b in zip(self.starts, self.ends) for v in (a, b)]
                self._min_range = np.minimum.reduceat(np.append(self.rv, np.inf), bounds)[::2]
            else:
                self._min_range = np.zeros(0)
        return self._min_range

    def centroid(self, k):
        """``(x, y, min_range)`` of cluster ``k`` (floats)."""
        if self._x is None:                     # one cluster: its own sums (a few dozen floats: as lists)
            a, b = self.starts[k], self.ends[k]
            mean = sum(self.z[a:b].tolist()) / (b - a)
            return mean.real, mean.imag, min(self.rv[a:b].tolist())
        return float(self._x[k]), float(self._y[k]), float(self.min_range[k])

    def cluster(self, k, transform=None):
        """Cluster ``k`` as a :class:`Cluster`; with ``transform`` = (cos, sin, tx, ty) its centroid
        ``p`` is given as ``R^T (p - t)`` (the points' frame -> the frame of the pose (R, t))."""
        x, y, near = self.centroid(k)
        if transform is not None:
            c, s, tx, ty = transform
            dx, dy = x - tx, y - ty
            x, y = c * dx + s * dy, c * dy - s * dx
        return Cluster(x, y, self.width[k], self.count[k], self.first[k], self.last[k], near)


def check_scan(ranges, angle_min, angle_increment, range_min, range_max, angle_max=None):
    """Validated ``(ranges array, angle_min, angle_increment, range_min, range_max)``."""
    try:
        r = np.asarray(ranges, dtype=float)
    except (TypeError, ValueError):
        raise DetectionInputError('ranges must be a sequence of numbers') from None
    if r.ndim != 1 or r.shape[0] == 0:
        raise DetectionInputError('ranges must be a non-empty 1-D sequence, got shape %s' % (r.shape,))
    angle_min = finite_number(angle_min, 'angle_min')
    angle_increment = finite_number(angle_increment, 'angle_increment')
    if not angle_increment > 0.0:
        raise DetectionInputError('angle_increment must be > 0 rad, got %r' % (angle_increment,))
    if r.shape[0] * angle_increment > _TWO_PI + 1.5 * angle_increment:
        raise DetectionInputError('%d beams of %r rad cover more than 360 deg'
                                  % (r.shape[0], angle_increment))
    range_min = finite_number(range_min, 'range_min')
    range_max = finite_number(range_max, 'range_max')
    if not 0.0 <= range_min < range_max:
        raise DetectionInputError('need 0 <= range_min < range_max, got %r, %r' % (range_min, range_max))
    if angle_max is not None:
        angle_max = finite_number(angle_max, 'angle_max')
        expected = int(round((angle_max - angle_min) / angle_increment)) + 1
        if r.shape[0] != expected:
            raise DetectionInputError(
                'ranges has %d beams but angle_min=%r, angle_max=%r, angle_increment=%r imply %d'
                % (r.shape[0], angle_min, angle_max, angle_increment, expected))
    return r, angle_min, angle_increment, range_min, range_max


def beam_layout(n_beams, angle_increment):
    """``(n, full_circle)``: beams used and whether the scan closes on itself (the last beam
    neighbours the first); a 361st beam that repeats the first direction is dropped."""
    period = int(round(_TWO_PI / angle_increment))
    if n_beams >= period:
        return period, True
    return n_beams, False


def segment_arrays(r, angle_min, angle_increment, range_min, range_max, jump_distance, max_gap_beams,
                   min_points):
    """Vectorised clustering of a validated scan; returns :class:`Segments`."""
    n, full_circle = beam_layout(r.shape[0], angle_increment)
    r = r[:n]
    valid = (r >= range_min) & (r <= range_max)            # NaN compares False
    idx = valid.nonzero()[0]
    rv = r[idx]
    ang = angle_min + idx * angle_increment
    return segment_points(idx, rv, rv * np.exp(1j * ang), n, full_circle, jump_distance, max_gap_beams, min_points)


def segment_points(idx, rv, z, n, full_circle, jump_distance, max_gap_beams, min_points):
    """Clustering of given returns: beam indices ``idx`` (increasing), ranges ``rv`` and sensor-frame
    points ``z`` (complex, x + i y) of ``n`` beams (``full_circle``: beam ``n - 1`` neighbours beam 0).
    Consecutive returns join when at most ``max_gap_beams`` beams lie between them and they are at
    most ``jump_distance`` apart; clusters of fewer than ``min_points`` returns are dropped. Returns
    :class:`Segments` (``z``: the points, in cluster order). The cluster bounds are lists (a scan
    has a few dozen breaks at most)."""
    m = idx.shape[0]
    if m == 0:
        return Segments.empty()
    # a break after return i: a gap of more than max_gap_beams beams or a jump (the points are finite)
    breaks = ((idx[1:] - idx[:-1] > max_gap_beams + 1) | (np.abs(z[1:] - z[:-1]) > jump_distance)).nonzero()[0]
    # each cluster as (first return, last return), the one across the seam of a closed scan first
    lasts = breaks.tolist()
    lasts.append(m - 1)
    firsts = [0]
    firsts += [e + 1 for e in lasts[:-1]]
    if full_circle and len(lasts) > 1:
        gap = idx.item(0) + n - idx.item(m - 1) - 1
        if gap <= max_gap_beams and abs(z.item(0) - z.item(m - 1)) <= jump_distance:
            # the last cluster continues into the first: rotate the points so it comes first
            shift = firsts[-1]
            count_last = m - shift
            z = np.concatenate((z[shift:], z[:shift]))
            rv, idx = np.concatenate((rv[shift:], rv[:shift])), np.concatenate((idx[shift:], idx[:shift]))
            lasts = [e + count_last for e in lasts[:-1]]
            firsts = [0] + [a + count_last for a in firsts[1:-1]]
    starts, ends, count, first, last, chords = [], [], [], [], [], []
    zget, iget = z.item, idx.item
    for a, e in zip(firsts, lasts):
        if e - a >= min_points - 1:
            starts.append(a)
            ends.append(e + 1)                          # ends exclusive
            count.append(e + 1 - a)
            first.append(iget(a))
            last.append(iget(e))
            chords.append(zget(e) - zget(a))
    if not starts:
        return Segments.empty(z, rv)
    # (numpy's abs and Python's differ in the last bit: a scan with 8 breaks or more takes numpy's)
    width = np.abs(chords).tolist() if breaks.shape[0] >= 8 else [abs(c) for c in chords]
    return Segments(width, count, first, last, z, rv, starts, ends)


def segment_scan(ranges, angle_min, angle_increment, range_min, range_max, jump_distance=None,
                 max_gap_beams=None, min_points=None, angle_max=None):
    """Split one laser scan into clusters of neighbouring returns.

    Beam ``i`` lies at ``angle_min + i * angle_increment`` [rad] in the sensor frame
    (``sensor_msgs/LaserScan``). Readings that are inf, NaN, below ``range_min`` or above
    ``range_max`` are ignored. Consecutive valid returns belong to the same cluster when at most
    ``max_gap_beams`` invalid beams lie between them and they are at most ``jump_distance`` [m]
    apart (a range jump or a wide gap starts a new cluster); clusters with fewer than
    ``min_points`` returns are dropped. A scan that covers 360 deg closes on itself (a cluster
    across the seam is one cluster). Unset thresholds come from ``config/leader_follower.yaml``.
    With ``angle_max`` given, the number of ranges must match it.

    Returns a list of :class:`Cluster` in beam order. Raises :class:`DetectionInputError` for a
    malformed scan (wrong shape or length, non-positive increment, bad range limits).
    """
    defaults = default_config().segmentation
    jump_distance = defaults.jump_distance if jump_distance is None else finite_number(jump_distance, 'jump_distance')
    max_gap_beams = defaults.max_gap_beams if max_gap_beams is None else int(max_gap_beams)
    min_points = defaults.min_points if min_points is None else int(min_points)
    if not jump_distance > 0 or max_gap_beams < 0 or min_points < 1:
        raise DetectionInputError('need jump_distance > 0, max_gap_beams >= 0, min_points >= 1, got %r, %r, %r'
                                  % (jump_distance, max_gap_beams, min_points))
    r, angle_min, angle_increment, range_min, range_max = check_scan(
        ranges, angle_min, angle_increment, range_min, range_max, angle_max)
    seg = segment_arrays(r, angle_min, angle_increment, range_min, range_max, jump_distance,
                   max_gap_beams, min_points)
    return [seg.cluster(k) for k in range(len(seg))]
