"""A world of several simulated robots that see each other with their lasers.

The seed paper closes (Sect. 7) with multi-robot systems as its future work; its leader following
(Sect. 6.1) has one follower measuring one leader with a laser. :class:`MultiRobotWorld` is the
pure core of ``pioneer_sim_node`` for any number of robots: each robot is either a
:class:`~robust_tracker.sim.simulator.PioneerSimulator` driven by velocity commands (eq. (1)
behind the onboard velocity loop) or a :class:`TrajectoryDriver` moving exactly along a timed
reference; every robot has a rectangular footprint, and each robot with a laser sees the walls
and every other robot's footprint (:func:`robust_tracker.sim.laser.simulate_scans`, all scans in
one vectorised call). Stepping costs one closed-form step per commanded robot, so the cost grows
linearly with the number of robots. No rclpy.
"""
from dataclasses import dataclass
import math
from typing import Optional, Tuple

import numpy as np

from .laser import LaserConfig, simulate_scans
from .obstacles import boxes_overlap
from .robot import OdometryNoise, RobotLimits
from .simulator import PioneerSimulator, SimulatorError
from ..reference.angles import wrap_angle

_NAME_CHARS = set('abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_')


def check_namespace(name):
    """Why ``name`` is not a usable robot namespace (one ROS name token), or ``None`` if it is."""
    if not isinstance(name, str) or not name:
        return 'a robot namespace must be a non-empty string, got %r' % (name,)
    if name[0].isdigit() or name[0] == '_' or not set(name) <= _NAME_CHARS:
        return ('robot namespace %r must start with a letter and hold only letters, digits and _'
                % (name,))
    return None


def lineup_poses(start_pose, count, spacing):
    """Start poses of ``count`` robots in a column: robot 0 at ``start_pose`` = (x, y, theta),
    robot i ``i * spacing`` metres behind it along its heading, all facing the same way."""
    x, y, theta = (float(v) for v in start_pose)
    if not (isinstance(count, int) and count >= 1):
        raise SimulatorError('a column needs at least one robot, got %r' % (count,))
    spacing = float(spacing)
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise SimulatorError('robot spacing must be a finite number > 0 m, got %r' % (spacing,))
    c, s = math.cos(theta), math.sin(theta)
    return [(x - i * spacing * c, y - i * spacing * s, theta) for i in range(count)]


class TrajectoryDriver:
    """A robot moving exactly along a timed :class:`~robust_tracker.reference.trajectories.Trajectory`.

    The trajectory is moved rigidly so that its first point and heading land on ``start_pose``
    (world frame); the robot waits there for ``start_delay`` seconds, then follows the
    reference of eq. (1) (pose and feed-forward V, W) and stops at its last point.
    """

    def __init__(self, trajectory, start_pose, start_delay=0.0):
        if not trajectory.timed:
            raise SimulatorError('leader trajectory %r is untimed; a leader needs a timed one'
                                 % trajectory.name)
        start_delay = float(start_delay)
        if not (math.isfinite(start_delay) and start_delay >= 0.0):
            raise SimulatorError('leader_start_delay must be a finite number >= 0 s, got %r'
                                 % (start_delay,))
        self.trajectory = trajectory
        self.start_delay = start_delay
        self._origin = (float(trajectory.x[0]), float(trajectory.y[0]),
                        float(trajectory.headings[0]))
        self._start = tuple(float(v) for v in start_pose)
        rotation = self._start[2] - self._origin[2]
        self._rotation = rotation
        self._cos, self._sin = math.cos(rotation), math.sin(rotation)

    @property
    def duration(self):
        """Time [s] from the start of the simulation until the robot stops."""
        return self.start_delay + self.trajectory.duration

    def state(self, t):
        """World (x [m], y [m], theta [rad], V [m/s], W [rad/s]) at simulated time ``t``."""
        x, y, theta, v, w = self.trajectory.sample(float(t) - self.start_delay + float(self.trajectory.t[0]))
        dx, dy = x - self._origin[0], y - self._origin[1]
        return (self._start[0] + self._cos * dx - self._sin * dy,
                self._start[1] + self._sin * dx + self._cos * dy,
                wrap_angle(theta + self._rotation), v, w)


@dataclass(frozen=True)
class RobotSpec:
    """One robot of a :class:`MultiRobotWorld`.

    ``name``: its namespace ('' for the single robot of a one-robot world); ``pose``: start pose
    (x [m], y [m], theta [rad]) in the world frame; ``footprint``: (length along its heading,
    width) [m] of the body the other lasers see; ``laser``: it carries the world's laser;
    ``driver``: a :class:`TrajectoryDriver` (moves along its trajectory) or ``None`` (a
    :class:`PioneerSimulator` driven by :meth:`MultiRobotWorld.command`); ``seed`` and
    ``odom_noise``: of its simulator (odometry noise model, ``None`` = exact odometry).
    """

    name: str
    pose: Tuple[float, float, float]
    footprint: Tuple[float, float] = (0.44, 0.38)
    laser: bool = True
    driver: Optional[TrajectoryDriver] = None
    seed: Optional[int] = None
    odom_noise: Optional[OdometryNoise] = None


class MultiRobotWorld:
    """N robots on one simulated clock; each laser sees the walls and the other robots.

    ``robots``: a sequence of :class:`RobotSpec` (unique names); ``limits``: the
    :class:`RobotLimits` of every commanded robot; ``laser``: the :class:`LaserConfig` of every
    robot with ``laser=True`` (mounted at ``laser.mount``); ``walls``: ``(m, 4)`` world segments;
    ``obstacles``: box rows ``(cx, cy, heading, length, width)``
    (:func:`robust_tracker.sim.obstacles.obstacle_rows`), seen by every laser and hit by every
    commanded robot: a step that would take a robot's footprint into one is undone
    (:meth:`PioneerSimulator.stop_at`) and counted in :attr:`collisions`.
    """

    def __init__(self, robots, limits, laser=None, walls=None, obstacles=None):
        robots = list(robots)
        if not robots:
            raise SimulatorError('a world needs at least one robot')
        if not isinstance(limits, RobotLimits):
            raise SimulatorError('limits must be a RobotLimits, got %r' % (type(limits).__name__,))
        names = [spec.name for spec in robots]
        if len(set(names)) != len(names):
            raise SimulatorError('robot names must be unique, got %r' % (names,))
        if any(spec.laser for spec in robots) and not isinstance(laser, LaserConfig):
            raise SimulatorError('robots with a laser need a LaserConfig, got %r' % (type(laser).__name__,))
        self.robots = tuple(robots)
        self.names = tuple(names)
        self.laser = laser
        self.walls = np.zeros((0, 4)) if walls is None else np.asarray(walls, dtype=float).reshape(-1, 4)
        self._sims = []
        for spec in robots:
            length, width = (float(v) for v in spec.footprint)
            if not (length > 0.0 and width > 0.0 and math.isfinite(length) and math.isfinite(width)):
                raise SimulatorError('robot %r: footprint must be two finite lengths > 0 m, got %r'
                                     % (spec.name, spec.footprint))
            self._sims.append(None if spec.driver is not None else
                              PioneerSimulator(limits, spec.pose, seed=spec.seed,
                                               odom_noise=spec.odom_noise))
        self._size = np.array([[float(v) for v in spec.footprint] for spec in robots])
        self._scanning = np.array([i for i, spec in enumerate(robots) if spec.laser], dtype=int)
        self._time = 0.0
        self.index = {name: i for i, name in enumerate(names)}
        self.collisions = [0] * len(robots)
        self.set_obstacles(obstacles)

    def set_obstacles(self, obstacles):
        """Replace the obstacles (box rows, see the class docstring; None or empty: none)."""
        self.obstacles = (np.zeros((0, 5)) if obstacles is None else
                          np.asarray(obstacles, dtype=float).reshape(-1, 5))

    def __len__(self):
        return len(self.robots)

    @property
    def time(self):
        """Simulated time [s]."""
        return self._time

    @property
    def scanning(self):
        """Indices of the robots that carry a laser, in the row order of :meth:`scan`."""
        return tuple(int(i) for i in self._scanning)

    def commanded(self, i):
        """True when robot ``i`` is driven by velocity commands (not by a trajectory)."""
        return self._sims[i] is not None

    def command(self, i, v, w):
        """Command robot ``i``: linear ``v`` [m/s], angular ``w`` [rad/s], issued now."""
        sim = self._sims[i]
        if sim is None:
            raise SimulatorError('robot %r drives along a trajectory and takes no commands'
                                 % (self.names[i],))
        sim.command(v, w, sim.time)

    def step(self, h):
        """Advance every robot by ``h`` seconds (one exact step of each simulator)."""
        if not h > 0.0:
            raise SimulatorError('dt must be > 0 s, got %r' % (h,))
        obstacles = self.obstacles if self.obstacles.shape[0] else None
        for i, sim in enumerate(self._sims):
            if sim is None:
                continue
            before = sim.pose if obstacles is not None else None
            sim.step(h)
            if obstacles is not None and boxes_overlap(
                    np.concatenate((sim.pose, self._size[i])), obstacles).any():
                sim.stop_at(before)
                self.collisions[i] += 1
        self._time += h

    def state(self, i):
        """True (x, y, theta, V, W) of robot ``i``."""
        sim = self._sims[i]
        if sim is None:
            return self.robots[i].driver.state(self._time)
        return sim.pose + sim.velocity

    def odom_pose(self, i):
        """Pose robot ``i``'s odometry reports (its true pose for a trajectory-driven robot)."""
        sim = self._sims[i]
        return self.state(i)[:3] if sim is None else sim.odom_pose

    def poses(self):
        """True poses of all robots, ``(n, 3)``."""
        return np.array([self.state(i)[:3] for i in range(len(self.robots))])

    def boxes(self, poses=None):
        """The robots' footprints as ``laser`` box rows ``(cx, cy, heading, length, width)``, ``(n, 5)``."""
        poses = self.poses() if poses is None else poses
        return np.concatenate([poses, self._size], axis=1)

    def scan(self, rng=None, hidden=()):
        """Ranges of every laser-carrying robot (rows in :attr:`scanning` order), ``(k, n_beams)``.

        Each laser sits at ``laser.mount`` on its robot's true pose and sees the walls, the
        obstacles and every other robot's footprint except those whose indices are in ``hidden``; ``rng`` adds the
        laser's range noise (:func:`~robust_tracker.sim.laser.simulate_scans`).
        """
        if self._scanning.size == 0:
            return np.zeros((0, 0 if self.laser is None else self.laser.n_beams))
        poses = self.poses()
        mx, my, myaw = self.laser.mount
        p = poses[self._scanning]
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        sensors = np.stack([p[:, 0] + c * mx - s * my, p[:, 1] + s * mx + c * my, p[:, 2] + myaw], axis=1)
        visible = np.array([i not in hidden for i in range(len(self.robots))])
        boxes = np.concatenate((self.boxes(poses)[visible], self.obstacles))
        order = np.cumsum(visible) - 1                           # index among the visible boxes
        skip = np.where(visible[self._scanning], order[self._scanning], -1)
        return simulate_scans(sensors, self.laser, boxes=boxes, segments=self.walls, skip=skip, rng=rng)
