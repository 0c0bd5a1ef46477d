"""The multi-robot world of the simulator (robust_tracker.sim.multi_robot, issue 14): N robots on
one clock, each laser seeing the walls and the other robots' footprints."""
import math

import numpy as np
import pytest

from robust_tracker.reference.trajectories import builtin_trajectory
from robust_tracker.sim.laser import load_laser_config, simulate_scan
from robust_tracker.sim.multi_robot import (MultiRobotWorld, RobotSpec, TrajectoryDriver,
                                            check_namespace, lineup_poses)
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.sim.simulator import PioneerSimulator, SimulatorError

FOOTPRINT = (0.44, 0.38)   # m, config/leader_follower.yaml leader.footprint_length/width


@pytest.fixture(scope='module')
def limits():
    return load_robot_limits()


@pytest.fixture(scope='module')
def laser():
    return load_laser_config()


def test_lineup_puts_each_robot_spacing_behind_the_one_ahead():
    poses = lineup_poses((1.0, 2.0, math.pi / 2), 4, 0.8)
    assert poses[0] == pytest.approx((1.0, 2.0, math.pi / 2))
    for ahead, behind in zip(poses[:-1], poses[1:]):
        assert behind[2] == pytest.approx(math.pi / 2)
        assert (ahead[0] - behind[0], ahead[1] - behind[1]) == pytest.approx((0.0, 0.8))
    with pytest.raises(SimulatorError, match='spacing'):
        lineup_poses((0.0, 0.0, 0.0), 2, 0.0)
    with pytest.raises(SimulatorError, match='at least one'):
        lineup_poses((0.0, 0.0, 0.0), 0, 1.0)


@pytest.mark.parametrize('name, ok', [('robot_0', True), ('r2d2', True), ('', False),
                                      ('0robot', False), ('robot-1', False), ('a/b', False),
                                      ('_x', False)])
def test_namespaces_are_single_ros_name_tokens(name, ok):
    assert (check_namespace(name) is None) == ok


def test_each_robot_moves_on_its_own_commands_like_a_lone_simulator(limits, laser):
    poses = lineup_poses((0.0, 0.0, 0.0), 3, 1.0)
    world = MultiRobotWorld([RobotSpec('robot_%d' % i, p, FOOTPRINT, seed=i)
                             for i, p in enumerate(poses)], limits, laser)
    alone = PioneerSimulator(limits, poses[1])
    for k in range(300):
        if k % 10 == 0:
            world.command(1, 0.4, 0.2)
            alone.command(0.4, 0.2)
        world.step(0.01)
        alone.step(0.01)
    assert world.time == pytest.approx(3.0)
    assert world.state(1)[:3] == pytest.approx(alone.pose, abs=1e-12)
    assert world.state(1)[3:] == pytest.approx(alone.velocity, abs=1e-12)
    for i in (0, 2):                                   # never commanded: at rest where they started
        assert world.state(i) == pytest.approx(tuple(poses[i]) + (0.0, 0.0))
    assert world.poses().shape == (3, 3)
    with pytest.raises(SimulatorError):
        world.step(0.0)


def test_every_laser_sees_the_others_and_never_itself(limits, laser):
    """A column of three facing +x, 1 m apart: each laser (0.16 m ahead of its robot's centre)
    sees the rear face of the robot ahead, 1 - 0.22 - 0.16 = 0.62 m, straight ahead; the front
    robot sees nothing; hiding a robot removes it from the others' scans."""
    poses = lineup_poses((2.0, 0.0, 0.0), 3, 1.0)
    world = MultiRobotWorld([RobotSpec('robot_%d' % i, p, FOOTPRINT) for i, p in enumerate(poses)],
                            limits, laser)
    scans = world.scan()
    middle = laser.n_beams // 2
    assert scans.shape == (3, laser.n_beams)
    assert np.all(np.isinf(scans[0]))
    for k in (1, 2):
        assert scans[k, middle] == pytest.approx(1.0 - 0.5 * FOOTPRINT[0] - laser.mount_x)
    # the same as one scan against the other two boxes
    boxes = world.boxes()
    for k in range(3):
        others = [boxes[j] for j in range(3) if j != k]
        expected = simulate_scan(laser.sensor_pose(poses[k]), laser, boxes=others)
        assert np.array_equal(np.isinf(scans[k]), np.isinf(expected))
        finite = np.isfinite(expected)
        assert scans[k][finite] == pytest.approx(expected[finite], abs=1e-9)
    hidden = world.scan(hidden=(1,))
    assert hidden[2, middle] == pytest.approx(2.0 - 0.5 * FOOTPRINT[0] - laser.mount_x)  # robot 0 now
    assert np.all(np.isinf(hidden[0]))


def test_walls_and_range_noise(limits, laser):
    world = MultiRobotWorld([RobotSpec('a', (0.0, 0.0, 0.0), FOOTPRINT),
                             RobotSpec('b', (0.0, 2.0, 0.0), FOOTPRINT)], limits, laser,
                            walls=[(3.0, -5.0, 3.0, 5.0)])
    exact = world.scan()
    middle = laser.n_beams // 2
    assert exact[:, middle] == pytest.approx([3.0 - laser.mount_x] * 2)
    noisy_a = world.scan(np.random.default_rng(4))
    noisy_b = world.scan(np.random.default_rng(4))
    assert np.array_equal(noisy_a, noisy_b)                      # seeded: reproducible
    assert 0.0 < np.std(noisy_a[:, middle - 10:middle + 10] - exact[:, middle - 10:middle + 10]) < 0.05


def test_a_trajectory_driven_robot_is_seen_but_takes_no_commands(limits, laser):
    trajectory = builtin_trajectory('circle')
    driver = TrajectoryDriver(trajectory, (1.5, 0.0, 0.0), start_delay=1.0)
    world = MultiRobotWorld([RobotSpec('', (0.0, 0.0, 0.0), FOOTPRINT),
                             RobotSpec('leader', (1.5, 0.0, 0.0), FOOTPRINT, laser=False, driver=driver)],
                            limits, laser)
    assert world.scanning == (0,)
    assert world.commanded(0) and not world.commanded(1)
    with pytest.raises(SimulatorError, match='trajectory'):
        world.command(1, 0.1, 0.0)
    for _ in range(300):
        world.step(0.01)
    assert world.state(1) == pytest.approx(driver.state(3.0))
    assert world.odom_pose(1) == pytest.approx(driver.state(3.0)[:3])
    assert world.scan().shape == (1, laser.n_beams)


def test_bad_worlds_are_refused(limits, laser):
    with pytest.raises(SimulatorError, match='at least one'):
        MultiRobotWorld([], limits, laser)
    with pytest.raises(SimulatorError, match='unique'):
        MultiRobotWorld([RobotSpec('a', (0, 0, 0)), RobotSpec('a', (1, 0, 0))], limits, laser)
    with pytest.raises(SimulatorError, match='footprint'):
        MultiRobotWorld([RobotSpec('a', (0, 0, 0), (0.0, 0.3))], limits, laser)
    with pytest.raises(SimulatorError, match='LaserConfig'):
        MultiRobotWorld([RobotSpec('a', (0, 0, 0))], limits, None)
    with pytest.raises(SimulatorError, match='pose'):
        MultiRobotWorld([RobotSpec('a', (0, math.nan, 0))], limits, laser)
    with pytest.raises(SimulatorError, match='untimed'):
        TrajectoryDriver(builtin_trajectory('circle').__class__.from_path('p', [0, 1], [0, 0]),
                         (0, 0, 0))
