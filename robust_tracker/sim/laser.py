"""Simulated 2-D laser scans: what an onboard SICK LMS200-like scanner would return.

In the paper's leader-robot experiment (section 6.1) "the relative position between both robots is
obtained through an external laser sensor". The simulator node uses :func:`simulate_scan` to
produce the ``sensor_msgs/LaserScan`` ranges the follower's laser would see: rays are cast from the
sensor pose against circles (e.g. a person), oriented rectangles (the leader's 0.44 x 0.38 m
Pioneer footprint) and wall segments, and the nearest intersection along each ray is reported.

Conventions (``sensor_msgs/LaserScan``, REP 117): beam ``i`` points at
``angle_min + i * angle_increment`` in the sensor frame (counter-clockwise, 0 = sensor x axis);
a ray that hits nothing within ``range_max`` is ``+inf``; a hit nearer than ``range_min`` is
``-inf``. Pure numpy, no rclpy.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, require_section

_TWO_PI = 2.0 * math.pi


class LaserInputError(ValueError):
    """A pose, obstacle or random generator handed to the laser simulator is unusable."""


@dataclass(frozen=True)
class LaserConfig:
    """Geometry and noise of a planar laser scanner (SI units: m, rad, s).

    ``fov`` is the total field of view centred on the sensor's x axis, sampled every
    ``angular_resolution``; the beam count is ``fov / angular_resolution + 1`` (both ends
    included, e.g. 181 beams for 180 deg at 1 deg). ``mount_*`` is the sensor pose in the robot's
    base frame.
    """

    fov: float                  # rad
    angular_resolution: float   # rad
    range_min: float            # m
    range_max: float            # m
    range_noise_std: float      # m
    scan_rate: float = 10.0     # Hz
    mount_x: float = 0.0        # m
    mount_y: float = 0.0        # m
    mount_yaw: float = 0.0      # rad

    def __post_init__(self):
        for key in ('fov', 'angular_resolution', 'range_min', 'range_max', 'range_noise_std',
                    'scan_rate', 'mount_x', 'mount_y', 'mount_yaw'):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError('laser %s must be a finite number, got %r' % (key, value))
        if not 0.0 < self.fov <= _TWO_PI + 1e-9:
            raise ConfigError('laser fov must be in (0, 360] deg, got %r rad' % (self.fov,))
        if not 0.0 < self.angular_resolution <= self.fov:
            raise ConfigError('laser angular_resolution must be in (0, fov], got %r rad'
                              % (self.angular_resolution,))
        steps = self.fov / self.angular_resolution
        if abs(steps - round(steps)) > 1e-6:
            raise ConfigError('laser fov (%r rad) must be a whole number of angular_resolution (%r rad)'
                              % (self.fov, self.angular_resolution))
        if not 0.0 <= self.range_min < self.range_max:
            raise ConfigError('laser ranges must satisfy 0 <= range_min < range_max, got %r, %r'
                              % (self.range_min, self.range_max))
        if self.range_noise_std < 0.0:
            raise ConfigError('laser range_noise_std must be >= 0, got %r' % (self.range_noise_std,))
        if not self.scan_rate > 0.0:
            raise ConfigError('laser scan_rate must be > 0, got %r' % (self.scan_rate,))

    @property
    def n_beams(self):
        """Number of beams (both ends of the field of view included)."""
        return int(round(self.fov / self.angular_resolution)) + 1

    @property
    def angle_min(self):
        """Angle of the first beam [rad] (``LaserScan.angle_min``)."""
        return -0.5 * self.fov

    @property
    def angle_max(self):
        """Angle of the last beam [rad] (``LaserScan.angle_max``)."""
        return self.angle_min + (self.n_beams - 1) * self.angular_resolution

    @property
    def angle_increment(self):
        """Angle between consecutive beams [rad] (``LaserScan.angle_increment``)."""
        return self.angular_resolution

    @property
    def scan_time(self):
        """Time between scans [s] (``LaserScan.scan_time``)."""
        return 1.0 / self.scan_rate

    @property
    def mount(self):
        """Sensor pose in the robot's base frame, ``(x [m], y [m], yaw [rad])``."""
        return (self.mount_x, self.mount_y, self.mount_yaw)

    def angles(self):
        """Beam angles in the sensor frame [rad], shape ``(n_beams,)``."""
        return self.angle_min + np.arange(self.n_beams) * self.angular_resolution

    def sensor_pose(self, robot_pose):
        """World pose of the sensor for a robot at ``robot_pose`` = (x, y, theta)."""
        x, y, theta = _check_pose(robot_pose, 'robot_pose')
        c, s = math.cos(theta), math.sin(theta)
        return (x + c * self.mount_x - s * self.mount_y,
                y + s * self.mount_x + c * self.mount_y,
                theta + self.mount_yaw)


def load_laser_config(path=None):
    """Read the ``laser:`` section of ``config/laser.yaml`` (or ``path``) into a :class:`LaserConfig`."""
    path = path or config_path('laser.yaml')
    return laser_config_from(require_section(load_yaml(path), 'laser', path), path)


def laser_config_from(section, path='<laser>'):
    """A :class:`LaserConfig` from a mapping with the keys of ``config/laser.yaml`` (angles in
    degrees, as in the file), validated."""
    deg = math.radians
    return LaserConfig(
        fov=deg(require(section, 'fov_deg', path, positive=True, maximum=360.0)),
        angular_resolution=deg(require(section, 'angular_resolution_deg', path, positive=True)),
        range_min=require(section, 'range_min', path, minimum=0.0),
        range_max=require(section, 'range_max', path, positive=True),
        range_noise_std=require(section, 'range_noise_std', path, minimum=0.0),
        scan_rate=require(section, 'scan_rate', path, positive=True),
        mount_x=require(section, 'mount_x', path),
        mount_y=require(section, 'mount_y', path),
        mount_yaw=deg(require(section, 'mount_yaw_deg', path)),
    )


def _check_pose(pose, what):
    try:
        x, y, theta = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise LaserInputError('%s must be three numbers (x, y, theta), got %r' % (what, pose)) from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
        raise LaserInputError('%s must be finite, got (%r, %r, %r)' % (what, x, y, theta))
    return x, y, theta


def _as_rows(items, width, what):
    """``items`` as a finite float array of shape (n, width) (n may be 0)."""
    if items is None:
        return np.zeros((0, width))
    try:
        array = np.asarray(items, dtype=float)
    except (TypeError, ValueError):
        raise LaserInputError('%s must be a sequence of %d-number rows, got %r' % (what, width, items)) from None
    if array.size == 0:
        return np.zeros((0, width))
    if array.ndim == 1 and array.shape[0] == width:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != width:
        raise LaserInputError('%s must have rows of %d numbers, got shape %s' % (what, width, array.shape))
    if not np.all(np.isfinite(array)):
        raise LaserInputError('%s must be finite, got %r' % (what, array.tolist()))
    return array


def box_corners(boxes):
    """Corners of oriented rectangles ``(cx, cy, heading, length, width)``, shape ``(n, 4, 2)``.

    ``length`` is measured along ``heading`` (the leader's direction of travel), ``width`` across.
    """
    boxes = _as_rows(boxes, 5, 'boxes')
    if boxes.shape[0] and not np.all(boxes[:, 3:5] > 0.0):
        raise LaserInputError('box length and width must be > 0, got %r' % (boxes[:, 3:5].tolist(),))
    cx, cy, heading, half_l, half_w = (boxes[:, 0], boxes[:, 1], boxes[:, 2],
                                       0.5 * boxes[:, 3], 0.5 * boxes[:, 4])
    local = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])  # (4, 2) unit corners
    lx = local[None, :, 0] * half_l[:, None]
    ly = local[None, :, 1] * half_w[:, None]
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    return np.stack([cx[:, None] + c * lx - s * ly, cy[:, None] + s * lx + c * ly], axis=-1)


def box_segments(boxes):
    """The four edges of each oriented rectangle as segments ``(x1, y1, x2, y2)``, shape ``(4n, 4)``."""
    corners = box_corners(boxes)
    if corners.shape[0] == 0:
        return np.zeros((0, 4))
    nxt = np.roll(corners, -1, axis=1)
    return np.concatenate([corners, nxt], axis=-1).reshape(-1, 4)


def ray_distances(origin, directions, circles=(), segments=()):
    """Distance along each unit ray to the nearest circle or segment (``inf`` where nothing is hit).

    ``origin`` = (x, y); ``directions`` shape ``(n, 2)`` unit vectors; ``circles`` rows
    ``(cx, cy, radius)``; ``segments`` rows ``(x1, y1, x2, y2)``. A ray starting inside a circle
    reports distance 0 (the sensor is inside an obstacle).
    """
    ox, oy = float(origin[0]), float(origin[1])
    dx, dy = directions[:, 0], directions[:, 1]
    best = np.full(directions.shape[0], np.inf)

    segments = _as_rows(segments, 4, 'segments')
    if segments.shape[0]:
        ax, ay = segments[:, 0] - ox, segments[:, 1] - oy           # (m,) segment start rel. origin
        ex, ey = segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1]
        denom = dx[:, None] * ey[None, :] - dy[:, None] * ex[None, :]  # cross(d, e), (n, m)
        with np.errstate(divide='ignore', invalid='ignore'):
            t = (ax[None, :] * ey[None, :] - ay[None, :] * ex[None, :]) / denom   # along the ray
            u = (ax[None, :] * dy[:, None] - ay[None, :] * dx[:, None]) / denom   # along the segment
        hit = (np.abs(denom) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))

    circles = _as_rows(circles, 3, 'circles')
    if circles.shape[0]:
        if not np.all(circles[:, 2] > 0.0):
            raise LaserInputError('circle radii must be > 0, got %r' % (circles[:, 2].tolist(),))
        fx, fy = ox - circles[:, 0], oy - circles[:, 1]               # (k,) origin rel. centre
        b = dx[:, None] * fx[None, :] + dy[:, None] * fy[None, :]     # (n, k)
        c = (fx * fx + fy * fy - circles[:, 2] ** 2)[None, :]
        disc = b * b - c
        root = np.sqrt(np.maximum(disc, 0.0))
        near = -b - root
        inside = c <= 0.0
        t = np.where(inside, 0.0, near)
        hit = inside | ((disc >= 0.0) & (near >= 0.0))
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    return best


def _generator(rng):
    if rng is None or isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng))
    raise LaserInputError('rng must be None, an int seed or a numpy Generator, got %r' % (rng,))


def simulate_scan(sensor_pose, config, circles=(), boxes=(), segments=(), rng=None):
    """Ranges [m] of one scan taken from ``sensor_pose`` = (x, y, theta) in the world frame.

    Obstacles (world frame): ``circles`` rows ``(cx, cy, radius)``; ``boxes`` rows
    ``(cx, cy, heading, length, width)`` (e.g. the leader's Pioneer footprint, length along its
    heading); ``segments`` rows ``(x1, y1, x2, y2)`` (walls). Each beam reports the nearest
    intersection; with ``rng`` (a ``numpy.random.Generator`` or an int seed) Gaussian noise of
    ``config.range_noise_std`` is added to every return (one draw per beam, so a seeded generator
    gives a reproducible sequence of scans); ``rng=None`` gives the exact geometric ranges.
    Readings beyond ``range_max`` (or no return) are ``+inf``, readings below ``range_min`` are
    ``-inf`` (REP 117). Returns an array of shape ``(config.n_beams,)``, beam ``i`` at angle
    ``config.angle_min + i * config.angle_increment``. Use :meth:`LaserConfig.sensor_pose` to get
    the sensor pose from the robot pose.
    """
    if not isinstance(config, LaserConfig):
        raise LaserInputError('config must be a LaserConfig, got %r' % (type(config).__name__,))
    x, y, theta = _check_pose(sensor_pose, 'sensor_pose')
    generator = _generator(rng)
    world = theta + config.angles()
    directions = np.stack([np.cos(world), np.sin(world)], axis=1)
    walls = _as_rows(segments, 4, 'segments')
    edges = box_segments(boxes)
    ranges = ray_distances((x, y), directions, circles=circles,
                           segments=np.concatenate([walls, edges], axis=0))
    if generator is not None and config.range_noise_std > 0.0:
        noise = generator.normal(0.0, config.range_noise_std, size=ranges.shape)
        hit = np.isfinite(ranges)
        ranges = np.where(hit, ranges + noise, ranges)
    too_far = ~(ranges <= config.range_max)        # also catches the +inf of "no return"
    too_near = ranges < config.range_min
    ranges = np.where(too_far, np.inf, ranges)
    ranges[too_near] = -np.inf
    return ranges


def _check_poses(poses, what):
    """``poses`` as a finite float array of shape (n, 3) rows (x, y, theta)."""
    array = _as_rows(poses, 3, what)
    return array


def simulate_scans(sensor_poses, config, boxes=(), segments=(), skip=None, rng=None):
    """Ranges [m] of one scan from each of ``n`` sensors at once, shape ``(n, config.n_beams)``.

    The batched form of :func:`simulate_scan` for a world of several robots: every sensor (row
    ``(x, y, theta)`` of ``sensor_poses``, world frame) sees the wall ``segments`` and the oriented
    ``boxes`` (rows ``(cx, cy, heading, length, width)``: the robots' footprints), except the box
    ``skip[i]`` for sensor ``i`` (its own body; ``-1`` or ``skip=None``: none). Row ``i`` is what
    :func:`simulate_scan` returns for sensor ``i`` with the same obstacles (the box test is the
    slab method, exact like the box's four edges as segments: a ray from inside a box reports the
    edge where it leaves). A box farther from a sensor than ``range_max`` plus its half diagonal
    is never tested against that sensor's beams, so with bounded density the cost grows linearly
    with the number of robots. ``rng`` as in :func:`simulate_scan`: one draw per beam of every
    sensor, row by row (for one sensor the same draws as :func:`simulate_scan`).
    """
    if not isinstance(config, LaserConfig):
        raise LaserInputError('config must be a LaserConfig, got %r' % (type(config).__name__,))
    poses = _check_poses(sensor_poses, 'sensor_poses')
    n = poses.shape[0]
    generator = _generator(rng)
    beams = config.n_beams
    best = np.full((n, beams), np.inf)
    if n == 0:
        return best
    world = poses[:, 2:3] + config.angles()[None, :]            # (n, B)
    dx, dy = np.cos(world), np.sin(world)

    walls = _as_rows(segments, 4, 'segments')
    if walls.shape[0]:
        ax = walls[None, :, 0] - poses[:, 0:1]                  # (n, m) segment start rel. sensor
        ay = walls[None, :, 1] - poses[:, 1:2]
        ex = (walls[:, 2] - walls[:, 0])[None, None, :]
        ey = (walls[:, 3] - walls[:, 1])[None, None, :]
        ddx, ddy = dx[:, :, None], dy[:, :, None]
        denom = ddx * ey - ddy * ex                              # (n, B, m)
        ax, ay = ax[:, None, :], ay[:, None, :]
        with np.errstate(divide='ignore', invalid='ignore'):
            t = (ax * ey - ay * ex) / denom
            u = (ax * ddy - ay * ddx) / denom
        # a parallel beam divides by 0: t and u are then inf or NaN and the beam misses
        t[~((t >= 0.0) & (u >= 0.0) & (u <= 1.0))] = np.inf
        best = np.minimum(best, t.min(axis=2))

    boxes = _as_rows(boxes, 5, 'boxes')
    if boxes.shape[0]:
        if not np.all(boxes[:, 3:5] > 0.0):
            raise LaserInputError('box length and width must be > 0, got %r' % (boxes[:, 3:5].tolist(),))
        m = boxes.shape[0]
        if skip is None:
            skip = np.full(n, -1)
        skip = np.asarray(skip, dtype=int).reshape(-1)
        if skip.shape[0] != n:
            raise LaserInputError('skip needs one box index per sensor (%d), got %d' % (n, skip.shape[0]))
        hx, hy = 0.5 * boxes[:, 3], 0.5 * boxes[:, 4]
        reach = config.range_max + np.hypot(hx, hy)
        gap = np.hypot(boxes[None, :, 0] - poses[:, 0:1], boxes[None, :, 1] - poses[:, 1:2])
        near = (gap <= reach[None, :]) & (np.arange(m)[None, :] != skip[:, None])
        si, bj = np.nonzero(near)
        if si.size:
            # only the beams within the box's angular extent seen from the sensor are tested
            radius = np.hypot(hx, hy)[bj]
            d = gap[si, bj]
            inside = d <= radius
            half = np.where(inside, math.pi, np.arcsin(np.minimum(1.0, radius / np.maximum(d, 1e-12))))
            bearing = np.arctan2(boxes[bj, 1] - poses[si, 1], boxes[bj, 0] - poses[si, 0]) - poses[si, 2]
            centre = config.angle_min + 0.5 * config.fov              # the fan's middle beam
            rel = (bearing - centre + math.pi) % _TWO_PI - math.pi    # box bearing from it
            res = config.angular_resolution
            lo = np.floor((rel - half + 0.5 * config.fov) / res)      # first beam of the window
            # a box wider than the fan's blind gap may show at both ends of it: test every beam
            count = np.ceil(2.0 * half / res) + 2.0
            every = inside | (2.0 * half >= _TWO_PI - config.fov - 2.0 * res) | (count >= beams)
            lo = np.where(every, 0.0, lo)
            count = np.where(every, beams, count)
            width = int(min(beams, count.max()))
            if config.fov < _TWO_PI - 1e-9:
                # windows may wrap past the fan's ends: clip them to it (beams outside see nothing)
                lo = np.clip(lo, -width, beams)
            index = lo.astype(int)[:, None] + np.arange(width)[None, :]     # (P, W) beam indices
            if config.fov >= _TWO_PI - 1e-9:
                index %= beams
                valid = np.ones(index.shape, dtype=bool)
            else:
                valid = (index >= 0) & (index < beams)
                seen = valid.any(axis=1)          # boxes wholly outside the fan cost nothing more
                si, bj, index, valid = si[seen], bj[seen], index[seen], valid[seen]
                index = np.clip(index, 0, beams - 1)
            bdx, bdy = dx[si[:, None], index], dy[si[:, None], index]
            c, s = np.cos(boxes[bj, 2])[:, None], np.sin(boxes[bj, 2])[:, None]
            rx, ry = (poses[si, 0] - boxes[bj, 0])[:, None], (poses[si, 1] - boxes[bj, 1])[:, None]
            lox, loy = c * rx + s * ry, -s * rx + c * ry          # sensor in the box frame (P, 1)
            ldx, ldy = c * bdx + s * bdy, -s * bdx + c * bdy      # beams in the box frame (P, W)
            bx, by = hx[bj][:, None], hy[bj][:, None]
            with np.errstate(divide='ignore', invalid='ignore'):
                tx1, tx2 = (-bx - lox) / ldx, (bx - lox) / ldx
                ty1, ty2 = (-by - loy) / ldy, (by - loy) / ldy
            near_t = np.fmax(np.fmin(tx1, tx2), np.fmin(ty1, ty2))
            far_t = np.fmin(np.fmax(tx1, tx2), np.fmax(ty1, ty2))
            hit = valid & (near_t <= far_t) & (far_t >= 0.0)
            t = np.where(hit, np.where(near_t >= 0.0, near_t, far_t), np.inf)
            flat = best.reshape(-1)
            np.minimum.at(flat, (si[:, None] * beams + index).reshape(-1), t.reshape(-1))
            best = flat.reshape(n, beams)

    if generator is not None and config.range_noise_std > 0.0:
        noise = generator.normal(0.0, config.range_noise_std, size=best.shape)
        best = np.where(np.isfinite(best), best + noise, best)
    too_far = ~(best <= config.range_max)
    too_near = best < config.range_min
    best = np.where(too_far, np.inf, best)
    best[too_near] = -np.inf
    return best
