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


def free_ranges(r, margin, range_min, range_max, out=None):
    """Per beam of the scan ranges ``r``: the range up to which the beam and both its neighbours
    (wrapping around the scan's ends) saw free space, less ``margin`` [m]; a point nearer than this
    along the beam was seen through. Only returns within ``range_min``..``range_max`` count: a beam
    with no return (+inf, NaN) or a neighbour without one says nothing (-inf here). REP 117 reads
    +inf as "nothing within range", but real lidars report their dropouts so too: in the real
    recordings at hand 58-66 % of the beams are +inf inside walled rooms. ``out`` (shape ``n + 2``)
    is scratch space that may be given."""
    n = r.shape[0]
    ext = np.empty(n + 2) if out is None or out.shape[0] != n + 2 else out
    inner = ext[1:-1]
    np.subtract(r, margin, out=inner)
    inner[~((r >= range_min) & (r <= range_max))] = -np.inf       # NaN compares False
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
    were hit (the beam ended within ``hit_tolerance`` of them: something was there then).
    """

    def __init__(self, window, hit_tolerance):
        self.window = window
        self.hit_tolerance = hit_tolerance
        self._scans = deque()

    def clear(self):
        self._scans.clear()

    def add(self, stamp, transform, ranges, free, angle_min, angle_increment, full, leader=None):
        """Remember one scan: ``transform`` = (cos, sin, tx, ty) of the sensor in the odom frame;
        ``leader`` = (x, y, beams) at that scan, or None without a leader: its estimate, and a
        boolean mask of the beams whose returns were its measurement (None when it was not seen).
        Scans older than ``window`` are dropped."""
        self._scans.append((stamp, transform, ranges, free, angle_min, angle_increment, full, leader))
        while self._scans and stamp - self._scans[0][0] > self.window:
            self._scans.popleft()

    def latest(self):
        """The last scan remembered (a tuple as given to :meth:`add`), or None."""
        return self._scans[-1] if self._scans else None

    def scans(self, stamp, min_age, count):
        """Up to ``count`` remembered scans at least ``min_age`` s older than ``stamp``, spread
        over the window (the oldest first)."""
        old = [s for s in self._scans if stamp - s[0] >= min_age]
        if len(old) <= count:
            return old
        step = (len(old) - 1) / (count - 1) if count > 1 else 0.0
        return [old[int(round(k * step))] for k in range(count)]

    @staticmethod
    def look(scan, z):
        """Where the odom points ``z`` (complex) fall in ``scan``: ``(free, dist, ranges, seen,
        beams)``: seen through by the beam towards them and both neighbours (boolean); their
        distance from the sensor; the range of the beam towards them; inside the scan's field of
        view (boolean); the index of that beam. A beam that ends (a valid return) before a point
        or at it has seen it blocked."""
        _, (c, s, tx, ty), r, free, angle_min, inc, full, _ = scan
        w = z - complex(tx, ty)
        dist = np.abs(w)
        w *= complex(c, -s) * complex(math.cos(angle_min), -math.sin(angle_min))
        b = np.arctan2(w.imag, w.real)
        b *= 1.0 / inc
        b = np.rint(b).astype(np.intp)
        n = r.shape[0]
        if full:
            seen = np.ones(b.shape[0], bool)
            b %= n
        else:
            b[b < 0] += int(round(2.0 * math.pi / inc))
            seen = (b >= 1) & (b <= n - 2)
            np.clip(b, 0, n - 1, out=b)
        seen_free = free[b] > dist
        seen_free &= seen
        return seen_free, dist, r[b], seen, b

    def evidence(self, z, stamp, min_age, count, leader_clearance=None):
        """For the odom points ``z`` (complex), against up to ``count`` scans at least ``min_age``
        older (:meth:`scans`): ``(free, hit, observed)`` per point: in how many of them the point
        was seen through; the age [s] of the oldest scan with a leader in which it was hit (-inf
        for none; the beam ended
        within ``hit_tolerance`` of it) by a return that was not the leader's: not of that scan's
        leader measurement, and farther than ``leader_clearance`` [m] from its estimate (something
        else was there then; no hits counted
        where ``leader_clearance`` is None, nor in scans before the leader was acquired, whose
        returns of it were not told apart); in how many the beam towards it saw it either way
        (seen through, or ended at it or before it)."""
        free = np.zeros(z.shape[0], np.intp)
        hit = np.full(z.shape[0], -np.inf)
        observed = np.zeros(z.shape[0], np.intp)
        tol = self.hit_tolerance
        for scan in self.scans(stamp, min_age, count):
            seen_free, dist, rb, seen, b = self.look(scan, z)
            free += seen_free
            blocked = seen & (rb <= dist + tol)            # +inf, NaN: no return, compares False
            observed += seen_free | blocked
            leader = scan[7]
            if leader_clearance is not None and leader is not None:
                h = blocked & (rb >= dist - tol)
                h &= np.abs(z - complex(leader[0], leader[1])) > leader_clearance
                if leader[2] is not None:
                    h &= ~leader[2][b]
                np.maximum(hit, np.where(h, stamp - scan[0], -np.inf), out=hit)
        return free, hit, observed
