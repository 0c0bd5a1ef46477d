"""The leader's outline, learnt over its track, and its centre from the part of it a scan shows
(issue 11, item 2: "estimate the leader's centre from its visible outline ... with the size
learned over the track's life, so that one default serves a person, a Pioneer and a small
robot"). Used by :class:`.leader_tracker.LeaderTracker` for the Kalman filter's measurement
(the paper's section 6.1: the leader's position "obtained through an external laser sensor").

Two kinds of leader, told apart by how they look (numbers: section ``shape:`` of
``config/leader_follower.yaml``):

* **A person** (at leg height): ``person_share`` of the recent detections are groups of two or
  more leg-sized clusters.
  Each leg is a circle (its centre one leg radius behind the visible arc); the person is the mean of
  the legs. A scan that shows one leg only, when the other is hidden in its shadow (the position the
  filter predicts for the other leg lies behind the visible one), places the person half the
  learnt leg separation behind the visible leg along the ray; both legs merged in one cluster place
  it one leg radius behind the chord.
* **A rigid body** (a robot): hardly ever a group (``rigid_multi``), and the widths of its views
  from behind agree (``rigid_spread``). A rectangle ``width x length`` aligned with its heading
  (the direction of its best-seen face, turned to the nearest multiple of 90 deg from the
  direction of motion; kept while it stands). Which faces a scan sees follows from where the sensor
  is relative to the predicted rectangle (a face seen at grazing incidence, subtending less than two
  beams, returns nothing and counts as unseen): a face that is seen gives the centre's coordinate across
  it as that face plus half the rectangle's extent (the depth a view from behind never shows); an
  axis along which only a side is seen takes the middle of its visible span, or, when one end of the
  outline is cut by an occluder or the field of view, its own edge plus half the extent. The
  rectangle's width is the median extent across of the uncut views of its back or front, its
  length the median extent along of the uncut views of a side. Until a side has been seen, the
  length is the configured leader's (section ``leader:``) when the width is that leader's within
  ``rigid_spread``, and the width otherwise (a square): from behind, a convoy's Pioneer is otherwise
  placed half its length minus half its width (3 cm) short.

A leader that is neither (yet) is measured at the tracker's outline centre of its cluster(s).
Only a rigid leader's measurements are checked against its outline (:meth:`LeaderShape.compatible`).

The measurement noise is anisotropic: ``measurement_std`` along the axes the view determines,
``cut_std_factor`` times that along an axis it does not (a cut outline, a person's hidden leg
that is not in the shadow).
"""
import bisect
import math
from collections import deque

import numpy as np

class _Window:
    """The last ``size`` values, kept sorted as well (median and quartiles without sorting)."""

    __slots__ = ('recent', 'ordered')

    def __init__(self, size):
        self.recent = deque(maxlen=size)
        self.ordered = []

    def append(self, value):
        if len(self.recent) == self.recent.maxlen:
            del self.ordered[bisect.bisect_left(self.ordered, self.recent[0])]
        self.recent.append(value)
        bisect.insort(self.ordered, value)

    def __len__(self):
        return len(self.ordered)

    def quantile(self, q):
        """The ``q``-quantile (lower order statistic)."""
        return self.ordered[int(q * (len(self.ordered) - 1) + 0.5)]

    def median(self):
        return self.ordered[len(self.ordered) // 2]


class _Tally:
    """The last ``size`` yes/no flags and how many of them are yes."""

    __slots__ = ('recent', 'count')

    def __init__(self, size):
        self.recent = deque(maxlen=size)
        self.count = 0

    def append(self, flag):
        if len(self.recent) == self.recent.maxlen:
            self.count -= self.recent[0]
        self.recent.append(bool(flag))
        self.count += self.recent[-1]

    def __len__(self):
        return len(self.recent)


class LeaderShape:
    """The current leader's outline (one per track: :meth:`LeaderTracker._start_track` makes a new
    one). ``tracker``: the :class:`.config.TrackerConfig` (``measurement_std``,
    ``cut_std_factor``); ``shape``: the :class:`.config.ShapeConfig` (section ``shape:`` of
    ``config/leader_follower.yaml``, whose names the docstrings here use); ``max_extent``: the
    largest plausible leader extent [m] (``gate.max_width``); ``heading`` [rad]: the direction of
    motion at acquisition, if known; ``expected``: (width, length) [m] of the leader the package is
    configured for (section ``leader:``), whose length stands in for a side not yet seen when the
    learnt width is that leader's."""

    def __init__(self, tracker, shape, max_extent, heading=None, expected=None):
        self.cfg = tracker
        self.shape = shape
        self.max_extent = max_extent
        self.expected = expected
        self.face_band = shape.face_band
        self.heading = heading
        self._groups = _Tally(shape.history)       # detections that were groups of clusters
        self._apart = _Tally(shape.history)        # ... seen apart (LeaderView.seen_apart)
        self._legs = _Window(shape.history)        # extents of uncut single leg-sized clusters
        self._separation = _Window(shape.history)  # centre distance of the legs of two-leg views
        self._extents = _Window(shape.history)     # visible extents of uncut single-cluster views
        self._widths = _Window(shape.size_history)
        self._lengths = _Window(shape.size_history)
        self._size = None                          # cached size()
        self._rigid_cache = None                   # cached rigid

    # -- what has been learnt ---------------------------------------------------------------
    @property
    def is_person(self):
        """Most recent detections were groups of leg-sized clusters (a person's legs)."""
        n = len(self._groups)
        return n >= self.shape.min_samples and self._groups.count >= self.shape.person_share * n

    @property
    def single_body(self):
        """Hardly ever a group of clusters: at most ``rigid_multi`` of at least ``min_samples``
        recent detections (a robot, a car; a person's legs are groups in a fifth or more)."""
        n = len(self._groups)
        return n >= self.shape.min_samples and self._groups.count <= self.shape.rigid_multi * n

    @property
    def single_body_through_dropouts(self):
        """:attr:`single_body`, where a group whose clusters only beams without a return separate
        (not :attr:`LeaderView.seen_apart`) does not count as a group, unless the leader :attr:`is_person`:
        a car on an RPLIDAR that loses 60 % of its returns and more is broken up so in a tenth of its
        scans, a person's legs with nothing behind them within range too."""
        n = len(self._apart)
        return (n >= self.shape.min_samples and self._apart.count <= self.shape.rigid_multi * n
                and not self.is_person)

    @property
    def rigid(self):
        """A rigid leader: hardly ever a group of clusters (at most ``rigid_multi`` of the recent
        detections), and the widths of its views from behind (or ahead) agree
        within ``rigid_spread`` (interquartile range of at least ``rigid_samples``; a person's vary
        between one leg and both). :meth:`compatible` applies to it."""
        if self._rigid_cache is None:
            widths = self._widths
            cfg = self.shape
            self._rigid_cache = (len(widths) >= cfg.rigid_samples
                                 and self._groups.count <= cfg.rigid_multi * len(self._groups)
                                 and widths.quantile(0.75) - widths.quantile(0.25) <= cfg.rigid_spread)
        return self._rigid_cache

    def compatible(self, view, sensor, predicted):
        """Can the detection ``view`` (:class:`LeaderView`) be this rigid leader, predicted at
        ``predicted`` and seen from ``sensor``? Not a group of clusters, nor an uncut outline
        narrower than ``min_visible`` of the rectangle's smaller side (whatever the view, a
        rectangle shows at least that), wider than ``max_visible`` of its diagonal once its length
        is known, or, seen from within its width behind or ahead, whose face toward the sensor spans
        less than ``min_visible`` of its width (something else in front of it, merged into the
        cluster). A cut outline (occluded, at the edge of the view) may be any size, and an uncut one
        beside a dropout (``view.bounded`` False) any width that is not too wide."""
        if len(view.legs) != 1:
            return False
        if not (view.own_first and view.own_last):
            return True
        width, length = self.size()
        # an edge beside a dropout may be the leader's dark surface: the visible extent is then a
        # lower bound and proves nothing too narrow (two_robots, scans 102-103: robot_1 as 3 returns
        # between dropouts, 0.08 m of its 0.22 m)
        if view.bounded and view.extent < self.shape.min_visible * min(width, length):
            return False
        if (len(self._lengths) >= self.shape.min_samples
                and view.extent > self.shape.max_visible * math.hypot(width, length)):
            return False
        if self.heading is None:
            return True
        heading = self._view_heading(view)
        ch, sh = math.cos(heading), math.sin(heading)
        tx, ty = sensor
        sv, pv = ty * ch - tx * sh, predicted[1] * ch - predicted[0] * sh
        if not view.bounded or abs(sv - pv) > 0.5 * width:
            return True
        u, v, umin, umax = view.project(heading)[:4]
        su, pu = tx * ch + ty * sh, predicted[0] * ch + predicted[1] * sh
        if su < pu:
            limit = umin + self.face_band
            v = [b for a, b in zip(u, v) if a <= limit]
        else:
            limit = umax - self.face_band
            v = [b for a, b in zip(u, v) if a >= limit]
        span = max(v) - min(v)
        return span >= self.shape.min_visible * width - 2.0 * self.face_band

    def _view_heading(self, view):
        """The heading to judge the uncut ``view`` with: the direction of its own best-seen face,
        turned by a multiple of 90 deg to lie nearest the learnt heading, when within ``max_turn``
        of it; else the learnt heading. The learnt heading is only steered by accepted views, so
        a leader that turned while its views were cut (at the edge of the field of view, behind
        another robot) would otherwise have each uncut view judged against a stale heading and
        rejected, and never be steered back: measured in a convoy, robot_1 seen in plain view by
        robot_2 but rejected for 0.7 s with its heading 20 deg stale, until a piece of robot_0
        took the track."""
        face = self._face_direction(view)
        if face is None:
            return self.heading
        turns = round((self.heading - face) / (0.5 * math.pi))
        heading = face + turns * 0.5 * math.pi
        if abs(math.remainder(heading - self.heading, 2.0 * math.pi)) <= self.shape.max_turn:
            return heading
        return self.heading

    def size(self):
        """``(width, length)`` [m] of the leader's rectangle (across, along its heading), or
        ``(None, None)`` before any uncut view."""
        if self._size is None:
            self._size = self._learnt_size()
        return self._size

    def _learnt_size(self):
        if len(self._widths) >= self.shape.min_samples:
            width = self._widths.median()
        elif self._extents:
            width = self._extents.median()
        else:
            return None, None
        if len(self._lengths) >= self.shape.min_samples:
            length = self._lengths.median()
        elif self.expected is not None and abs(width - self.expected[0]) <= self.shape.rigid_spread:
            length = self.expected[1]
        else:
            length = width
        return min(width, self.max_extent), min(length, self.max_extent)

    def _steer(self, view, velocity):
        """Update the heading: the direction of the best-seen face of an uncut outline, turned by a
        multiple of 90 deg to lie nearest the direction of motion (the filter's velocity, noisy but
        enough to tell the four apart), when within ``max_turn`` of the previous heading (a
        rigid body turns gradually; a face of something merged into the view does not count), by
        ``heading_gain`` of the difference; the
        direction of motion until there is a heading; unchanged while the leader is slower than
        ``min_speed``. A heading more than ``max_turn`` from the direction of motion is stale: the
        leader turned while no face could steer it (two_robots: robot_1 turned 90 deg while it was
        acquired, and its heading stayed at -18 deg for 10 s, every face rejected); the face turned
        nearest the motion then replaces it, when within ``max_turn`` of the motion."""
        vx, vy = velocity
        moving = math.hypot(vx, vy) >= self.shape.min_speed
        if moving:
            motion = math.atan2(vy, vx)
        elif self.heading is None:
            return
        else:
            motion = self.heading
        uncut = len(view.legs) == 1 and view.own_first and view.own_last
        face = self._face_direction(view) if uncut else None
        if face is None:
            if self.heading is None:
                self.heading = motion
            return
        turns = round((motion - face) / (0.5 * math.pi))
        heading = face + turns * 0.5 * math.pi
        if self.heading is None:
            self.heading = heading
            return
        if moving and abs(math.remainder(motion - self.heading, math.pi)) > self.shape.max_turn:
            # stale (mod 180 deg: a leader that reverses keeps its rectangle): the leader turned
            # while no face could steer the heading, and every face of it would be rejected below;
            # restart it from the face nearest the direction of motion, as at the start of the track
            if abs(math.remainder(heading - motion, math.pi)) <= self.shape.max_turn:
                self.heading = heading
            return
        change = math.remainder(heading - self.heading, 2.0 * math.pi)
        if abs(change) <= self.shape.max_turn:
            self.heading += self.shape.heading_gain * change

    def _face_direction(self, view):
        """Direction [rad, mod pi] of the face of the outline with the most returns: the returns are
        split at the one farthest from the chord between the end returns when it lies more than
        ``face_band`` off it (the corner of an L-shaped view); a line fitted to each part. None for
        fewer than 5 returns on it or an RMS distance from its line above ``face_band / 2``.
        Computed in the frame of the current heading (the view's cached projection), once per
        view and heading."""
        base = 0.0 if self.heading is None else self.heading
        faces = view.faces
        if base not in faces:
            faces[base] = self._fit_face(view, base)
        return faces[base]

    def _fit_face(self, view, base):
        """:meth:`_face_direction` computed in the frame of ``base`` [rad]."""
        w = view.project(base)[6]
        n = w.shape[0]
        if n < 5:
            return None
        w = w.tolist()                                   # (a few dozen complex numbers)
        w0 = w[0]
        d = w[-1] - w0
        chord = abs(d)
        if chord < 1e-6:
            return None
        dc = d.conjugate()
        off = [abs(((p - w0) * dc).imag) for p in w]     # distances from the chord (times its length)
        far = max(off)
        if far > self.face_band * chord:
            k = off.index(far)
            w = w[:k + 1] if k + 1 >= n - k else w[k:]
            if len(w) < 5:
                return None
        mean = sum(w) / len(w)
        e = [p - mean for p in w]
        # the scatter as sum e^2 = (suu - svv) + 2i suv and sum |e|^2 = suu + svv; its smaller
        # eigenvalue is the sum of squared residuals about the fitted line
        sq = sum([q * q for q in e])
        residual = 0.5 * (sum([q.real * q.real + q.imag * q.imag for q in e]) - abs(sq))
        if residual > (0.5 * self.face_band) ** 2 * len(w):
            return None                                  # not a straight face (something merged into it)
        return base + 0.5 * math.atan2(sq.imag, sq.real)

    # -- one detection ----------------------------------------------------------------------
    def measure(self, view, sensor, predicted, velocity):
        """Learn from this detection and return the filter's measurement ``(x, y, noise)``
        (odom centre [m]; ``noise`` = (r_xx, r_xy, r_yy) [m^2]).

        ``view``: the detection as :class:`LeaderView`; ``sensor``: the laser's odom position;
        ``predicted``: the filter's predicted centre; ``velocity``: the filter's velocity.
        """
        std = self.cfg.measurement_std
        cut = self.cfg.cut_std_factor * std
        legs = view.legs
        self._groups.append(len(legs) >= 2)
        self._apart.append(len(legs) >= 2 and view.seen_apart)
        self._rigid_cache = None
        uncut_single = len(legs) == 1 and view.own_first and view.own_last
        if uncut_single:
            if len(self._widths) < self.shape.min_samples:
                self._size = None                  # the width is still the extents' median
            self._extents.append(view.extent)
            if view.leg_sized:
                self._legs.append(view.extent)
        if len(legs) == 2:
            (ax, ay), (bx, by) = legs
            self._separation.append(math.hypot(ax - bx, ay - by))
        if self.is_person:
            return self._person(view, sensor, predicted, std, cut)
        # the centre with the heading so far (its projection is the view's cached one), then the
        # heading from this view
        rigid_std = self.shape.rigid_measurement_std     # the outline places a rigid body's centre
        rigid = self._rigid(view, sensor, predicted, rigid_std, self.cfg.cut_std_factor * rigid_std)
        self._steer(view, velocity)
        if rigid is None or not self.rigid:        # not (yet) known to be rigid: the outline centre
            var = std * std if view.own_first and view.own_last else cut * cut
            return view.x, view.y, (var, 0.0, var)
        return rigid

    def _person(self, view, sensor, predicted, std, cut):
        """A person's centre: the mean of the visible legs, or from one leg (see the module)."""
        iso = (std * std, 0.0, std * std)
        if len(view.legs) >= 2 or not self._legs:
            return view.x, view.y, iso if view.own_first and view.own_last else (cut * cut, 0.0, cut * cut)
        leg = self._legs.median()
        tx, ty = sensor
        dx, dy = view.x - tx, view.y - ty
        dist = max(math.hypot(dx, dy), 1e-9)
        ux, uy = dx / dist, dy / dist
        if view.extent >= self.shape.merged_legs * leg:   # both legs in one cluster: a leg radius behind the chord
            back = view.near + 0.5 * leg - dist
            return view.x + back * ux, view.y + back * uy, iso
        if not self._separation:
            return view.x, view.y, (cut * cut, 0.0, cut * cut)
        half = 0.5 * self._separation.median()
        # the other leg where the prediction puts it (mirrored about the predicted centre)
        ox, oy = 2.0 * predicted[0] - view.x - tx, 2.0 * predicted[1] - view.y - ty
        other = math.hypot(ox, oy)
        hidden = (other > dist and abs(ox * uy - oy * ux) <= 0.5 * (view.extent + leg) * other / dist)
        if hidden:                                   # in the visible leg's shadow: right behind it
            return view.x + half * ux, view.y + half * uy, iso
        return view.x, view.y, (cut * cut, 0.0, cut * cut)

    def _rigid(self, view, sensor, predicted, std, cut):
        """The rectangle model's measurement (see the module), learning its size from this view;
        None before the heading or a size is known, or while the leader is not :attr:`rigid`."""
        if self.heading is None:
            return None
        ch, sh = math.cos(self.heading), math.sin(self.heading)
        u, v, umin, umax, vmin, vmax = view.project(self.heading)[:6]
        tx, ty = sensor
        su, sv = tx * ch + ty * sh, ty * ch - tx * sh
        pu, pv = predicted[0] * ch + predicted[1] * sh, predicted[1] * ch - predicted[0] * sh
        width, length = self.size()
        if width is None:
            return None
        back = self._face_seen(su - pu, sv - pv, length, width, view.spacing)   # a face across the heading
        side = self._face_seen(sv - pv, su - pu, width, length, view.spacing)   # a face along the heading
        count = len(u)
        uncut = view.own_first and view.own_last and len(view.legs) == 1 and count >= 2
        near_u = near_v = None                         # the returns of the faces toward the sensor
        if uncut:
            # a size is learnt from a view that shows the face spanning it and, beyond the band of
            # the face across the other axis, at least min_samples returns (no grazing glimpse)
            grow = count / (count - 1.0)               # the edges lie between beams
            band = self.face_band
            # (a length also only when it is at least half the width: the back face of a heading a
            # few degrees off spreads a little along the heading, and is no side)
            long_enough = umax - umin >= 0.5 * width
            if back and side:
                near_u = self._face(u, umin, umax, su < pu)
                near_v = self._face(v, vmin, vmax, sv < pv)
                if count - len(near_v) >= self.shape.min_samples:
                    self._widths.append((vmax - vmin) * grow)
                if long_enough and count - len(near_u) >= self.shape.min_samples:
                    self._lengths.append((umax - umin) * grow)
            elif back:
                self._widths.append((vmax - vmin) * grow)
            elif side and long_enough:
                self._lengths.append((umax - umin) * grow)
            self._size = self._rigid_cache = None
            width, length = self.size()
        if not self.rigid:                              # the measurement would not be used
            return None
        cu, std_u = self._axis(u, umin, umax, su, pu, length, back, view, std, cut, near_u)
        cv, std_v = self._axis(v, vmin, vmax, sv, pv, width, side, view, std, cut, near_v)
        # back to odom; noise diag(std_u^2, std_v^2) rotated by the heading
        x, y = cu * ch - cv * sh, cu * sh + cv * ch
        a, b = std_u * std_u, std_v * std_v
        return x, y, (a * ch * ch + b * sh * sh, (a - b) * ch * sh, a * sh * sh + b * ch * ch)

    @staticmethod
    def _face_seen(off, along, depth, span, spacing):
        """Does a sensor at ``off`` across and ``along`` along a face's axes from the rectangle's
        centre (depth ``depth`` across the face, ``span`` along it) see that face? It lies beyond the
        face, and the face subtends at least two beam ``spacing`` s [rad] (None: any angle): a face
        seen at grazing incidence returns no beam (two_robots, scan 198: the sensor 3.6 deg off a
        0.2 m side at 1 m; the back face's left end taken for it placed the car 0.17 m sideways)."""
        beyond = abs(off) - 0.5 * depth
        if beyond <= 0.0:
            return False
        if spacing is None:
            return True
        return abs(math.atan2(0.5 * span - along, beyond) + math.atan2(0.5 * span + along, beyond)) >= 2.0 * spacing

    def _face(self, w, wmin, wmax, low):
        """The coordinates ``w`` (a list) of the returns within ``face_band`` of the lowest
        (``low``) or the highest of them, ``wmin``/``wmax``: the face toward the sensor."""
        if low:
            limit = wmin + self.face_band
            return [a for a in w if a <= limit]
        limit = wmax - self.face_band
        return [a for a in w if a >= limit]

    def _axis(self, w, wmin, wmax, sw, pw, extent, face_seen, view, std, cut, near=None):
        """Centre coordinate (and its std) along one axis of the rectangle (see the module; ``w``:
        the coordinates of the returns, a list); ``near``: the face's coordinates
        (:meth:`_face`), when already known."""
        if face_seen:                                   # the face across this axis, toward the sensor
            face = self._face(w, wmin, wmax, sw < pw) if near is None else near
            return sum(face) / len(face) + (0.5 * extent if sw < pw else -0.5 * extent), std
        if view.own_first and view.own_last or wmax - wmin >= extent:
            return 0.5 * (wmin + wmax), std
        first, last = w[0], w[-1]
        if view.own_first:
            return first + math.copysign(0.5 * extent, last - first), cut
        if view.own_last:
            return last + math.copysign(0.5 * extent, first - last), cut
        return pw, 10.0 * cut                           # both ends cut: the prediction


class LeaderView:
    """One detection of the leader as :class:`LeaderShape` reads it: ``x, y`` the outline centre of
    :class:`.leader_tracker.LeaderTracker` (odom), ``legs`` the odom centres of its clusters,
    ``points`` (x array, y array) of its returns in beam order (odom), ``own_first``/``own_last``
    whether its ends are its own edges, ``extent`` the visible extent and ``near`` the nearest range
    of a single cluster [m], ``leg_sized`` whether it is (a group of) leg-sized clusters; ``z``:
    the points as complex numbers x + i y, if at hand (made from ``points`` otherwise);
    ``bounded``: both its own edges are proven by a farther return on the next beam, not by a beam
    that returned nothing (a real lidar's dropout on a dark surface looks the same as open space);
    ``spacing``: the scan's beam spacing [rad], if known; ``seen_apart``: of a group of clusters, whether a
    beam between two of them returned from farther (seen apart, as a person's legs), not only beams
    that returned nothing (one body broken up by a real lidar's dropouts looks the same)."""

    __slots__ = ('x', 'y', 'legs', 'points', 'own_first', 'own_last', 'extent', 'near', 'leg_sized', '_projections',
                 'faces', 'z', 'bounded', 'spacing', 'seen_apart')

    def __init__(self, x, y, legs, points, own_first, own_last, extent, near, leg_sized, z=None, bounded=True,
                 spacing=None, seen_apart=True):
        self.x, self.y, self.legs, self.points = x, y, legs, points
        self.own_first, self.own_last, self.extent, self.near = own_first, own_last, extent, near
        self.leg_sized = leg_sized
        self.z = z
        self.bounded = bounded
        self.spacing = spacing
        self.seen_apart = seen_apart
        self._projections = {}
        self.faces = {}        # LeaderShape._face_direction's results, by the heading it worked in

    def project(self, heading):
        """``(u, v, u_min, u_max, v_min, v_max, w)``: the points along and across ``heading`` [rad]
        (``u``, ``v`` lists, ``w = u + i v`` an array; kept for every heading asked for: a detection
        is judged and measured in two)."""
        cached = self._projections.get(heading)
        if cached is None:
            z = self.z
            if z is None:
                px, py = self.points
                z = self.z = px + 1j * py
            w = z * complex(math.cos(heading), -math.sin(heading))
            u, v = w.real.tolist(), w.imag.tolist()   # a few dozen floats: cheaper as lists
            cached = self._projections[heading] = (u, v, min(u), max(u), min(v), max(v), w)
        return cached


def view_points(seg, ks):
    """Points (x, y arrays, beam order) and the same as complex numbers of clusters ``ks`` of
    :class:`.segmentation.Segments` ``seg`` (the tracker clusters odom-frame points)."""
    if len(ks) == 1:
        a, b = seg.starts[ks[0]], seg.ends[ks[0]]
        return (seg.px[a:b], seg.py[a:b]), seg.z[a:b]
    z = np.concatenate([seg.z[seg.starts[k]:seg.ends[k]] for k in ks])
    return (z.real, z.imag), z
