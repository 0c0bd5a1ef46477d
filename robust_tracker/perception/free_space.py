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

    :meth:`entered` and :meth:`static` tell, for odom points, in which earlier scans they lay in
    free space (the beam towards them reached beyond them: something has moved there since) and in
    which they were hit (the beam ended within ``hit_tolerance`` of them: something was there then);
    the scans asked about are laid end to end, so that each question is one array operation.
    """

    def __init__(self, window, hit_tolerance):
        self.window = window
        self.hit_tolerance = hit_tolerance
        self._scans = deque()
        self._geometry = None

    def clear(self):
        self._scans.clear()
        self._geometry = None

    def add(self, stamp, transform, ranges, free, angle_min, angle_increment, full, leader=None):
        """Remember one scan: ``transform`` = (cos, sin, tx, ty) of the sensor in the odom frame;
        ``ranges`` and ``free`` (:func:`free_ranges`) are kept as given (not to be changed later);
        ``leader`` = (x, y, beams) at that scan, or None without a leader: its estimate, and the
        beams whose returns were its measurement as (first, last) index pairs (``last < first``:
        wrapping around a 360 deg scan's end; None when it was not seen). Scans older than
        ``window`` are dropped; another scan geometry forgets the earlier scans."""
        geometry = (ranges.shape[0], angle_min, angle_increment, full)
        if geometry != self._geometry:
            self._scans.clear()
            self._geometry = geometry
            self._turn = complex(math.cos(angle_min), -math.sin(angle_min))
        scans = self._scans
        while scans and stamp - scans[0][0] > self.window:
            scans.popleft()
        c, s, tx, ty = transform
        scans.append((stamp, complex(tx, ty), complex(c, -s) * self._turn, ranges, free,
                      None if leader is None else complex(leader[0], leader[1]),
                      None if leader is None else leader[2]))

    def _select(self, stamp, min_age, count, with_leader=False):
        """Up to ``count`` remembered scans at least ``min_age`` s older than ``stamp``
        (``with_leader``: only those that had a leader), spread over the window (oldest first)."""
        limit = stamp - min_age
        rows = [scan for scan in self._scans if scan[0] <= limit and (scan[5] is not None or not with_leader)]
        if len(rows) > count:
            step = (len(rows) - 1) / (count - 1)
            rows = [rows[int(k * step + 0.5)] for k in range(count)]
        return rows

    def _where(self, z, rows):
        """For the odom points ``z`` (complex) in the scans ``rows``: their distances from each
        sensor, flat indices of the beams towards them into the scans' ranges laid end to end, and
        whether they lie in the field of view (None: full circles). Arrays (scans, points)."""
        n, _, inc, full = self._geometry
        k = len(rows)
        w = z - np.array([scan[1] for scan in rows])[:, None]
        dist = np.abs(w)
        w *= np.array([scan[2] for scan in rows])[:, None]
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
        b += np.arange(0, k * n, n)[:, None]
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

    def entered(self, z, stamp, min_age, count, speed=0.0):
        """For the odom points ``z`` (complex), against up to ``count`` scans at least ``min_age``
        older (spread over the window): ``(free, observed)``, per point in how many of them it was
        seen through (something has moved there since), and in how many the beam towards it saw
        it either way (seen through, or ended at it or before it). The points are an object's that
        moves at ``speed`` [m/s]: a beam that ended before a point by more than ``hit_tolerance``
        but by no more than the object has travelled since may have ended on the object itself
        (driving away, it hid where it is now) and saw nothing of the point. Counting such beams
        as "seen there" judged a receding leader static whenever dropouts left too few beams to see
        the space it had left."""
        m = z.shape[0]
        rows = self._select(stamp, min_age, count)
        if not rows or not m:
            return np.zeros(m, np.intp), np.zeros(m, np.intp)
        dist, b, inside = self._where(z, rows)
        seen_free = np.concatenate([scan[4] for scan in rows])[b] > dist
        short = dist - np.concatenate([scan[3] for scan in rows])[b]                 # inf, NaN: no
        travelled = speed * (stamp - np.array([scan[0] for scan in rows]))[:, None]
        tol = self.hit_tolerance
        blocked = (short >= -tol) & ((short <= tol) | (short > travelled + tol))
        if inside is not None:
            seen_free &= inside
            blocked &= inside
        blocked |= seen_free
        return seen_free.sum(axis=0), blocked.sum(axis=0)

    def static(self, z, stamp, count, clearance, hit_age=0.0, with_leader=True):
        """Per odom point of ``z`` (complex): was it there before, and has it stayed? Against up to
        ``count`` scans of the window that had a leader: hit by one at least ``hit_age`` old (the
        beam ended within ``hit_tolerance`` of it) with a return that was not the leader's (not of
        its measurement, and farther than ``clearance`` [m] from its estimate: something else was
        there then), and never seen through by any. Scans before the leader was acquired do not
        count: their returns of it were not told apart. Without ``with_leader`` every scan counts
        (for a point no leader is tracked on: its hits are someone else's in any case)."""
        m = z.shape[0]
        rows = self._select(stamp, 0.0, count, with_leader=with_leader)
        if not rows or not m:
            return np.zeros(m, bool)
        dist, b, inside = self._where(z, rows)
        through = (np.concatenate([scan[4] for scan in rows])[b] > dist).any(axis=0)
        hit = np.abs(np.concatenate([scan[3] for scan in rows])[b] - dist) <= self.hit_tolerance   # NaN: no
        n = self._geometry[0]
        own = [(q * n, first, last) for q, scan in enumerate(rows) for first, last in scan[6] or ()]
        if own:
            mine = np.zeros(len(rows) * n, bool)
            for base, first, last in own:
                if first <= last:
                    mine[base + first:base + last + 1] = True
                else:
                    mine[base + first:base + n] = True
                    mine[base:base + last + 1] = True
            hit &= ~mine[b]
        hit &= np.abs(z - np.array([complex(math.inf, 0.0) if scan[5] is None else scan[5]
                                    for scan in rows])[:, None]) > clearance
        if inside is not None:
            hit &= inside
        if hit_age > 0.0:
            hit &= (np.array([scan[0] for scan in rows]) <= stamp - hit_age)[:, None]
        hit = hit.any(axis=0)
        hit &= ~through
        return hit
