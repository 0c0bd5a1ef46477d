"""Free-space evidence (robust_tracker.perception.free_space): which beams saw through a point, and
what a moving robot's view of a static scene can never produce. Scenes ray-cast with the
simulator's laser, no ROS."""
import math

import numpy as np
import pytest

from robust_tracker.perception.free_space import ScanMemory, free_ranges
from robust_tracker.sim.laser import load_laser_config, simulate_scan

LASER = load_laser_config()
MARGIN = 0.15
WALL = [(-1.0, 2.0, 6.0, 2.0), (6.0, 2.0, 6.0, -2.0), (6.0, -2.0, -1.0, -2.0)]   # within range_max (8 m)


def scan(pose, boxes=()):
    """(transform, ranges, free ranges) of the packaged laser at ``pose`` (x, y, yaw) in a room."""
    ranges = simulate_scan(LASER.sensor_pose(pose), LASER, boxes=list(boxes), segments=WALL)
    x, y, yaw = LASER.sensor_pose(pose)
    free = free_ranges(ranges, MARGIN, LASER.range_min, LASER.range_max)
    return (math.cos(yaw), math.sin(yaw), x, y), ranges, free


def remember(memory, stamp, pose, boxes=(), leader=None):
    transform, ranges, free = scan(pose, boxes)
    memory.add(stamp, transform, ranges, free, LASER.angle_min, LASER.angle_increment, False, leader)
    return transform, ranges, free


def box_face(x, y, width, n=7):
    """Points on the face of a box centred (x, y), facing -x (the robot looks along +x)."""
    return (x - width / 2) + 1j * np.linspace(y - width / 2 + 0.03, y + width / 2 - 0.03, n)


def test_a_beam_without_a_return_says_nothing():
    r = np.array([3.0, 3.0, np.inf, 3.0, 3.0, np.nan, 3.0, 0.01, 3.0])
    free = free_ranges(r, MARGIN, 0.1, 8.0)
    # each beam: the smallest of itself and both neighbours, less the margin; a beam or a neighbour
    # without a valid return (+inf, NaN, below range_min) gives -inf: nothing was seen through there
    assert free[0] == pytest.approx(3.0 - MARGIN)
    assert np.isneginf(free[1:4]).all() and np.isneginf(free[4:9]).all()
    r = np.full(9, 3.0)
    r[4] = 2.0
    assert free_ranges(r, MARGIN, 0.1, 8.0)[3:6] == pytest.approx(2.0 - MARGIN)


def test_a_static_box_is_never_seen_through_from_a_moving_robot():
    memory = ScanMemory(2.0, 0.10)
    box = (4.0, 0.3, 0.0, 0.4, 0.4)
    for k in range(20):                      # the robot drives past the box: its visible faces change
        remember(memory, 0.1 * k, (0.1 * k, -1.0 + 0.05 * k, 0.4 - 0.02 * k), [box])
    face = box_face(4.0, 0.3, 0.4)
    free, observed = memory.entered(face, 2.0, 0.0, 4)
    assert observed.sum() > 0 and free.sum() == 0


def test_a_box_driving_away_hid_its_own_places_and_they_say_nothing():
    """A box receding along the line of sight from a standing robot at 1 m/s: every earlier beam
    towards where it is now ended on its own back face of then, 0.1 m nearer per 0.1 s. Those beams
    saw nothing of the places (not "observed"); counted as seen there, the places looked blocked
    and never seen through, the verdict of a static face. A box standing behind another one
    (farther than the mover can have travelled since) still counts as seen blocked."""
    memory = ScanMemory(2.0, 0.10)
    for k in range(10):
        remember(memory, 0.1 * k, (0.0, 0.0, 0.0), [(2.0 + 0.1 * k, 0.0, 0.0, 0.4, 0.4)])
    now = box_face(2.9, 0.0, 0.4)
    free, observed = memory.entered(now, 0.9, 0.3, 4, speed=1.0)
    assert observed.sum() == 0 and free.sum() == 0
    _, observed_static = memory.entered(now, 0.9, 0.3, 4)
    assert (observed_static > 0).all()                 # as a static object's places: hidden by what stood in front
    memory = ScanMemory(2.0, 0.10)
    for k in range(10):                                # a box standing 1.5 m in front of the face
        remember(memory, 0.1 * k, (0.0, 0.0, 0.0), [(1.4, 0.0, 0.0, 0.4, 0.4)])
    _, observed = memory.entered(now, 0.9, 0.3, 4, speed=1.0)
    assert (observed > 0).all()


def test_a_box_that_moved_left_free_space_that_later_beams_see_through():
    memory = ScanMemory(2.0, 0.10)
    for k in range(10):                      # a box moving across in front of a standing robot
        remember(memory, 0.1 * k, (0.0, 0.0, 0.0), [(3.0, -0.5 + 0.1 * k, 0.0, 0.4, 0.4)])
    now = box_face(3.0, 0.4, 0.4)            # where it is now: seen through 0.9 s ago
    free, observed = memory.entered(now, 1.0, 0.5, 4)
    assert (free > 0).mean() >= 0.5
    # and its old face is seen through by the last scan
    transform, ranges, free = scan((0.0, 0.0, 0.0), [(3.0, 0.4, 0.0, 0.4, 0.4)])
    old = box_face(3.0, -0.5, 0.4)
    seen = ScanMemory.seen_through((1.0, transform, ranges, free, LASER.angle_min, LASER.angle_increment, False),
                                   old)
    assert seen.mean() >= 0.5


def test_static_structure_is_what_returns_not_the_leaders_hit_before():
    memory = ScanMemory(2.0, 0.10)
    box = (3.0, 0.5, 0.0, 0.3, 0.3)
    for k in range(15):
        # a leader far from the box, its measurement the beams 80-85
        remember(memory, 0.1 * k, (0.0, 0.0, 0.0), [box], leader=(1.5, -1.0, [(80, 85)]))
    face = box_face(3.0, 0.5, 0.3)
    assert memory.static(face, 1.5, 4, 0.3).all()
    # the leader's own returns never count, nor where it stood (within the clearance)
    assert not memory.static(face, 1.5, 4, 5.0).any()
    # hits that must be at least 2 s old: none in a 1.4 s memory
    assert not memory.static(face, 1.5, 4, 0.3, hit_age=2.0).any()
    # scans without a leader (before one was acquired) do not count
    other = ScanMemory(2.0, 0.10)
    for k in range(15):
        remember(other, 0.1 * k, (0.0, 0.0, 0.0), [box])
    assert not other.static(face, 1.5, 4, 0.3).any()


def test_a_point_seen_through_is_not_static():
    memory = ScanMemory(2.0, 0.10)
    for k in range(10):                      # a person stands at (3, 0.5) for 0.5 s, then walks off
        boxes = [(3.0, 0.5, 0.0, 0.3, 0.3)] if k < 5 else []
        remember(memory, 0.1 * k, (0.0, 0.0, 0.0), boxes, leader=(1.5, -1.0, None))
    assert not memory.static(box_face(3.0, 0.5, 0.3), 1.0, 10, 0.3).any()


def test_the_memory_forgets_old_scans_and_another_geometry():
    memory = ScanMemory(1.0, 0.10)
    for k in range(30):
        remember(memory, 0.1 * k, (0.0, 0.0, 0.0), [(3.0, 0.5, 0.0, 0.3, 0.3)], leader=(1.0, 1.0, None))
    assert len(memory._select(2.9, 0.0, 100)) <= 11
    transform, ranges, free = scan((0.0, 0.0, 0.0))
    memory.add(3.0, transform, ranges[:-1], free[:-1], LASER.angle_min, LASER.angle_increment, False)
    assert len(memory._select(3.0, 0.0, 100)) == 1
