"""Free-space evidence from the last scans: was a point seen through, or hit, by an earlier beam?

A static world ends every beam at its first surface, so no beam ever reaches beyond a surface
point. A beam that does (by a margin, and so do both neighbouring beams: a grazing beam beside an
edge is not evidence) saw free space there. This tells motion apart from what a moving robot's
view does to a static object: a wall fragment whose visible piece slides along the wall as the
robot drives, or a box whose newly seen face appears behind its old one, is never seen through,
while a mover leaves space behind that later beams see through, and enters space that earlier
beams saw through. :class:`ScanMemory` keeps the scans of the last seconds for these questions.
No rclpy.
"""
import math
from collections import deque

import numpy as np


def free_ranges(r, margin, range_min, range_max, out=None, valid=None):
    """Per beam of the scan ranges ``r``: the range up to which the beam and both its neighbours
    (wrapping around the scan's ends) saw free space, less ``margin`` [m]; a point nearer than this
    along the beam was seen through. Only returns within ``range_min``..``range_max`` count: a beam
    with no return (+inf, NaN) or a neighbour without one says nothing (-inf here). REP 117 reads
    +inf as "nothing within range", but real lidars report their dropouts so too: in the real
    recordings at hand 58-66 % of the beams are +inf inside walled rooms. ``out`` (shape ``n + 2``)
    is scratch space, ``valid`` the mask of the returns within range, that may be given."""
    n = r.shape[0]
    ext = np.empty(n + 2) if out is None or out.shape[0] != n + 2 else out
    inner = ext[1:-1]
    np.subtract(r, margin, out=inner)
    if valid is None:
        valid = (r >= range_min) & (r <= range_max)                # NaN compares False
    np.copyto(inner, -np.inf, where=~valid)
    ext[0], ext[-1] = ext[n], ext[1]
    free = np.minimum(ext[:-2], ext[1:-1])
    np.minimum(free, ext[2:], out=free)
    return free


class ScanMemory:
    """The scans of the last ``window`` seconds, each with the sensor's pose in the odometry frame,
    its ranges and its :func:`free_ranges`, and the leader at that scan (if any): its estimate and
    the beams of its measurement.

    :meth:`evidence` tells, for odom points, in which earlier scans they lay in free space (the
    beam towards them reached beyond them: something has moved there since) and in which they
    were hit (the beam ended within ``hit_tolerance`` of them: something was there then). The
    scans are kept as rows of arrays, so that a question about several scans is one array
    operation each.
    """

    def __init__(self, window, hit_tolerance):
        self.window = window
        self.hit_tolerance = hit_tolerance
        self._geometry = None
        self._start = self._rows = 0      # a ring: row k of the memory is (start + k) % capacity

    def clear(self):
        self._geometry = None
        self._start = self._rows = 0

    _FIELDS = ('_stamp', '_origin', '_rotation', '_ranges', '_free', '_leader', '_own')

    def _allocate(self, n, capacity):
        """Arrays for ``capacity`` scans of ``n`` beams, the remembered ones copied in order."""
        order = (self._start + np.arange(self._rows)) % self._stamp.shape[0] if self._rows else None
        shapes = {'_stamp': (capacity,), '_origin': (capacity,), '_rotation': (capacity,), '_leader': (capacity,),
                  '_ranges': (capacity, n), '_free': (capacity, n), '_own': (capacity, n)}
        kinds = {'_origin': complex, '_rotation': complex, '_leader': complex, '_own': bool}
        for name in self._FIELDS:
            array = np.zeros(shapes[name], kinds.get(name, float))
            if order is not None:
                array[:self._rows] = getattr(self, name)[order]
            setattr(self, name, array)
        self._start = 0

    def add(self, stamp, transform, ranges, free, angle_min, angle_increment, full, leader=None):
        """Remember one scan: ``transform`` = (cos, sin, tx, ty) of the sensor in the odom frame;
        ``leader`` = (x, y, beams) at that scan, or None without a leader: its estimate, and the
        beams whose returns were its measurement as (first, last) index pairs (``last < first``:
        wrapping around a 360 deg scan's end; None when it was not seen).
        Scans older than ``window`` are dropped; another scan geometry forgets the earlier scans."""
        n = ranges.shape[0]
        geometry = (n, angle_min, angle_increment, full)
        if geometry != self._geometry:
            self._start = self._rows = 0
            self._allocate(n, 16)
            self._geometry = geometry
            self._turn = complex(math.cos(angle_min), -math.sin(angle_min))
        capacity = self._stamp.shape[0]
        while self._rows and stamp - self._stamp[self._start] > self.window:
            self._start = (self._start + 1) % capacity
            self._rows -= 1
        if self._rows == capacity:
            self._allocate(n, 2 * capacity)
            capacity *= 2
        k = (self._start + self._rows) % capacity
        c, s, tx, ty = transform
        self._stamp[k] = stamp
        self._origin[k] = complex(tx, ty)
        self._rotation[k] = complex(c, -s) * self._turn
        self._ranges[k] = ranges
        self._free[k] = free
        own = self._own[k]
        own[:] = False
        if leader is None:
            self._leader[k] = complex(math.nan, math.nan)
        else:
            self._leader[k] = complex(leader[0], leader[1])
            for first, last in leader[2] or ():
                if first <= last:
                    own[first:last + 1] = True
                else:
                    own[first:] = True
                    own[:last + 1] = True
        self._rows += 1

    def _select(self, stamp, min_age, count, with_leader=False):
        """Row indices (into the arrays) of up to ``count`` scans at least ``min_age`` s older than
        ``stamp`` (``with_leader``: only those that had a leader), spread over the window (the
        oldest first)."""
        capacity, start = self._stamp.shape[0], self._start
        rows = [(start + k) % capacity for k in range(self._rows)]
        limit = stamp - min_age
        while rows and self._stamp[rows[-1]] > limit:
            rows.pop()
        if with_leader:
            rows = [k for k in rows if not math.isnan(self._leader[k].real)]
        if len(rows) > count:
            step = (len(rows) - 1) / (count - 1)
            rows = [rows[int(k * step + 0.5)] for k in range(count)]
        return np.array(rows, np.intp)

    def _where(self, z, rows):
        """For the odom points ``z`` (complex) in the scans ``rows``: their distances from each
        sensor, flat indices of the beams towards them into the rows laid end to end, and whether
        they lie in the field of view (None: full circles). Arrays (scans, points)."""
        n, _, inc, full = self._geometry
        w = z - self._origin[rows, None]
        dist = np.abs(w)
        w *= self._rotation[rows, None]
        b = np.arctan2(w.imag, w.real)
        b *= 1.0 / inc
        b = np.rint(b, out=b).astype(np.intp)
        inside = None
        if full:
            b %= n
        else:
            b[b < 0] += int(round(2.0 * math.pi / inc))
            inside = (b >= 1) & (b <= n - 2)
            np.clip(b, 0, n - 1, out=b)
        b += rows[:, None] * n
        return dist, b, inside

    @staticmethod
    def _beams(scan, w):
        """Beam indices towards the points ``w`` (complex, from the sensor of ``scan``, odom axes)
        and whether they lie inside its field of view (None: a full circle, all do)."""
        _, (c, s, _, _), r, _, angle_min, inc, full = scan[:7]
        v = w * (complex(c, -s) * complex(math.cos(angle_min), -math.sin(angle_min)))
        b = np.arctan2(v.imag, v.real)
        b *= 1.0 / inc
        b = np.rint(b, out=b).astype(np.intp)
        n = r.shape[0]
        if full:
            b %= n
            return b, None
        b[b < 0] += int(round(2.0 * math.pi / inc))
        inside = (b >= 1) & (b <= n - 2)
        np.clip(b, 0, n - 1, out=b)
        return b, inside

    @classmethod
    def seen_through(cls, scan, z):
        """Per odom point of ``z`` (complex): did ``scan`` (as :meth:`look` takes it) see through it,
        the beam towards it and both neighbours reaching beyond it (:func:`free_ranges`)?"""
        w = z - complex(scan[1][2], scan[1][3])
        b, inside = cls._beams(scan, w)
        seen = scan[3][b] > np.abs(w)
        if inside is not None:
            seen &= inside
        return seen

    @classmethod
    def look(cls, scan, z):
        """Where the odom points ``z`` (complex) fall in one ``scan`` = (stamp, (cos, sin, tx, ty),
        ranges, free ranges, angle_min, angle_increment, full circle): ``(free, dist, ranges,
        seen)``: seen through by the beam towards them and both neighbours (boolean); their
        distance from the sensor; the range of the beam towards them; inside the scan's field of
        view (boolean). A beam that ends (a valid return) before a point or at it has seen it
        blocked."""
        w = z - complex(scan[1][2], scan[1][3])
        dist = np.abs(w)
        b, inside = cls._beams(scan, w)
        seen_free = scan[3][b] > dist
        if inside is None:
            inside = np.ones(b.shape[0], bool)
        else:
            seen_free &= inside
        return seen_free, dist, scan[2][b], inside

    def entered(self, z, stamp, min_age, count):
        """For the odom points ``z`` (complex), against up to ``count`` scans at least ``min_age``
        older (spread over the window): ``(free, observed)``, per point in how many of them it was
        seen through (something has moved there since), and in how many the beam towards it saw
        it either way (seen through, or ended at it or before it)."""
        m = z.shape[0]
        rows = self._select(stamp, min_age, count) if self._rows else ()
        if not len(rows) or not m:
            return np.zeros(m, np.intp), np.zeros(m, np.intp)
        dist, b, inside = self._where(z, rows)
        seen_free = self._free.reshape(-1)[b] > dist
        blocked = self._ranges.reshape(-1)[b] <= dist + self.hit_tolerance   # +inf, NaN: no return
        if inside is not None:
            seen_free &= inside
            blocked &= inside
        blocked |= seen_free
        return seen_free.sum(axis=0), blocked.sum(axis=0)

    def static(self, z, stamp, count, clearance, hit_age=0.0):
        """Per odom point of ``z`` (complex): was it there before, and has it stayed? Against up to
        ``count`` scans of the window that had a leader: hit by one at least ``hit_age`` old (the
        beam ended within ``hit_tolerance`` of it) with a return that was not the leader's (not of
        its measurement, and farther than ``clearance`` [m] from its estimate: something else was
        there then), and never seen through by any. Scans before the leader was acquired do not
        count: their returns of it were not told apart."""
        m = z.shape[0]
        rows = self._select(stamp, 0.0, count, with_leader=True) if self._rows else ()
        if not len(rows) or not m:
            return np.zeros(m, bool)
        dist, b, inside = self._where(z, rows)
        through = (self._free.reshape(-1)[b] > dist).any(axis=0)
        hit = np.abs(self._ranges.reshape(-1)[b] - dist) <= self.hit_tolerance   # NaN: False
        hit &= ~self._own.reshape(-1)[b]
        hit &= np.abs(z - self._leader[rows, None]) > clearance
        if inside is not None:
            hit &= inside
        if hit_age > 0.0:
            hit &= (self._stamp[rows] <= stamp - hit_age)[:, None]
        hit = hit.any(axis=0)
        hit &= ~through
        return hit
