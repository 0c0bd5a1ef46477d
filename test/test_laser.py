"""Simulated laser scans (robust_tracker.sim.laser): exact geometry, field of view, conventions, noise."""
import dataclasses
import math

import numpy as np
import pytest

from robust_tracker.config import ConfigError
from robust_tracker.sim.laser import (LaserConfig, LaserInputError, box_corners, laser_config_from,
                                     load_laser_config, simulate_scan, simulate_scans)


@pytest.fixture
def laser():
    return load_laser_config()


def exact(config):
    """The packaged laser without noise (geometry checks must be exact)."""
    return dataclasses.replace(config, range_noise_std=0.0)


def beam_angles(config):
    return config.angle_min + np.arange(config.n_beams) * config.angle_increment


def test_packaged_config_is_a_180_degree_one_degree_scanner(laser):
    assert laser.n_beams == 181
    assert laser.angle_min == pytest.approx(-math.pi / 2)
    assert laser.angle_max == pytest.approx(math.pi / 2)
    assert laser.angle_increment == pytest.approx(math.radians(1.0))
    assert 0.0 < laser.range_min < laser.range_max
    assert simulate_scan((0.0, 0.0, 0.0), laser).shape == (181,)


def test_wall_ranges_are_exact(laser):
    config = exact(laser)
    wall = [(2.0, -5.0, 2.0, 5.0)]                     # x = 2 m, from y = -5 to 5 m
    ranges = simulate_scan((0.0, 0.0, 0.0), config, segments=wall)
    angles = beam_angles(config)
    on_wall = np.abs(2.0 * np.tan(angles)) <= 5.0 - 1e-9
    expected = 2.0 / np.cos(angles[on_wall])
    assert np.all(expected <= config.range_max)
    np.testing.assert_allclose(ranges[on_wall], expected, rtol=0, atol=1e-9)
    assert np.all(np.isposinf(ranges[~on_wall]))        # past the wall's ends: no return


def test_box_ranges_are_exact_for_both_orientations(laser):
    config = exact(laser)
    length, width = 0.44, 0.38
    for heading, half_depth, half_span in ((0.0, length / 2, width / 2),
                                           (math.pi / 2, width / 2, length / 2)):
        ranges = simulate_scan((0.0, 0.0, 0.0), config, boxes=[(3.0, 0.0, heading, length, width)])
        angles = beam_angles(config)
        face = 3.0 - half_depth
        hits = np.abs(face * np.tan(angles)) < half_span - 1e-9
        assert hits.sum() >= 5
        np.testing.assert_allclose(ranges[hits], face / np.cos(angles[hits]), rtol=0, atol=1e-9)
        far = np.abs(angles) > math.atan2(half_span, face - 2 * half_depth) + 1e-3
        assert np.all(np.isposinf(ranges[far]))


def test_box_corners_follow_the_heading():
    corners = box_corners([(1.0, 2.0, math.pi / 2, 0.44, 0.38)])[0]
    np.testing.assert_allclose(sorted(corners[:, 0]), [1 - 0.19, 1 - 0.19, 1 + 0.19, 1 + 0.19], atol=1e-12)
    np.testing.assert_allclose(sorted(corners[:, 1]), [2 - 0.22, 2 - 0.22, 2 + 0.22, 2 + 0.22], atol=1e-12)


def test_circle_and_nearest_obstacle_wins(laser):
    config = exact(laser)
    centre = config.n_beams // 2                        # beam straight ahead
    ranges = simulate_scan((0.0, 0.0, 0.0), config, circles=[(2.0, 0.0, 0.5)],
                           segments=[(4.0, -3.0, 4.0, 3.0)])
    assert ranges[centre] == pytest.approx(1.5, abs=1e-12)      # the circle hides the wall behind it
    # the circle subtends asin(0.5 / 2) = 14.5 deg: the beam 20 deg left passes it and hits the wall
    left = centre + 20
    a = config.angle_min + left * config.angle_increment
    assert ranges[left] == pytest.approx(4.0 / math.cos(a), abs=1e-9)


def test_sensor_pose_and_mounting(laser):
    config = exact(laser)
    robot = (1.0, 2.0, math.pi / 2)                      # facing +y
    sx, sy, sth = config.sensor_pose(robot)
    assert (sx, sy) == pytest.approx((1.0 - config.mount_y, 2.0 + config.mount_x))
    assert sth == pytest.approx(math.pi / 2 + config.mount_yaw)
    ranges = simulate_scan((sx, sy, sth), config, segments=[(-5.0, 5.0, 5.0, 5.0)])   # wall y = 5
    assert ranges[config.n_beams // 2] == pytest.approx(5.0 - sy, abs=1e-12)


def test_field_of_view_and_resolution_are_respected(laser):
    config = exact(laser)
    behind = simulate_scan((0.0, 0.0, 0.0), config, circles=[(-2.0, 0.0, 0.5)])
    assert np.all(np.isposinf(behind))                  # a 180 deg scanner does not see behind
    side = simulate_scan((0.0, 0.0, 0.0), config, circles=[(0.0, 2.0, 0.3)])
    assert np.isfinite(side[-1]) and side[-1] == pytest.approx(1.7, abs=1e-9)   # last beam: +90 deg
    fine = dataclasses.replace(config, fov=math.radians(90.0), angular_resolution=math.radians(0.5))
    assert fine.n_beams == 181
    assert fine.angle_min == pytest.approx(-math.pi / 4)
    assert fine.angle_max == pytest.approx(math.pi / 4)
    ranges = simulate_scan((0.0, 0.0, 0.0), fine, segments=[(2.0, -5.0, 2.0, 5.0)])
    np.testing.assert_allclose(ranges, 2.0 / np.cos(beam_angles(fine)), atol=1e-9)
    with pytest.raises(ConfigError):
        dataclasses.replace(config, fov=math.radians(100.0), angular_resolution=math.radians(3.0))


def test_out_of_range_readings_follow_laserscan_convention(laser):
    config = exact(laser)
    beyond = config.range_max + 1.0
    far = simulate_scan((0.0, 0.0, 0.0), config, segments=[(beyond, -50.0, beyond, 50.0)])
    assert np.all(np.isposinf(far))                     # beyond range_max: +inf
    near = simulate_scan((0.0, 0.0, 0.0), config, circles=[(config.range_min / 2 + 0.01, 0.0, 0.01)])
    assert np.isneginf(near[config.n_beams // 2])       # below range_min: -inf (REP 117)
    assert not np.any(np.isnan(near))


def test_noise_is_seeded_gaussian_with_the_configured_std(laser):
    assert laser.range_noise_std > 0
    wall = [(3.0, -50.0, 3.0, 50.0)]
    clean = simulate_scan((0.0, 0.0, 0.0), laser, segments=wall)
    first = simulate_scan((0.0, 0.0, 0.0), laser, segments=wall, rng=7)
    again = simulate_scan((0.0, 0.0, 0.0), laser, segments=wall, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(first, again)
    rng = np.random.default_rng(3)
    hit = np.isfinite(clean)
    errors = np.concatenate([simulate_scan((0.0, 0.0, 0.0), laser, segments=wall, rng=rng)[hit] - clean[hit]
                             for _ in range(40)])
    assert errors.size > 5000
    assert abs(errors.mean()) < 4 * laser.range_noise_std / math.sqrt(errors.size)
    assert errors.std() == pytest.approx(laser.range_noise_std, rel=0.05)


def test_bad_input_raises_value_errors(laser):
    with pytest.raises(LaserInputError):
        simulate_scan((0.0, float('nan'), 0.0), laser)
    with pytest.raises(LaserInputError):
        simulate_scan((0.0, 0.0), laser)
    with pytest.raises(LaserInputError):
        simulate_scan((0.0, 0.0, 0.0), laser, boxes=[(1.0, 0.0, 0.0, 0.0, 0.38)])
    with pytest.raises(LaserInputError):
        simulate_scan((0.0, 0.0, 0.0), laser, circles=[(1.0, 0.0, -0.1)])
    with pytest.raises(LaserInputError):
        simulate_scan((0.0, 0.0, 0.0), laser, segments=[(1.0, 0.0, float('inf'), 1.0)])
    with pytest.raises(LaserInputError):
        simulate_scan((0.0, 0.0, 0.0), laser, rng='seed')
    with pytest.raises(LaserInputError):
        simulate_scan((0.0, 0.0, 0.0), 'not a config')
    assert issubclass(LaserInputError, ValueError)


def test_config_loader_rejects_bad_files(tmp_path):
    good = tmp_path / 'laser.yaml'
    good.write_text('laser:\n  fov_deg: 270\n  angular_resolution_deg: 0.5\n  range_min: 0.05\n'
                    '  range_max: 20\n  range_noise_std: 0.03\n  scan_rate: 15\n  mount_x: 0.1\n'
                    '  mount_y: 0\n  mount_yaw_deg: 90\n')
    config = load_laser_config(str(good))
    assert config.n_beams == 541
    assert config.mount_yaw == pytest.approx(math.pi / 2)
    missing = tmp_path / 'missing.yaml'
    missing.write_text(good.read_text().replace('  range_max: 20\n', ''))
    with pytest.raises(ConfigError, match='range_max'):
        load_laser_config(str(missing))
    inverted = tmp_path / 'inverted.yaml'
    inverted.write_text(good.read_text().replace('range_min: 0.05', 'range_min: 30'))
    with pytest.raises(ConfigError, match='range_min'):
        load_laser_config(str(inverted))
    with pytest.raises(ConfigError):
        LaserConfig(fov=math.pi, angular_resolution=math.radians(1.0), range_min=0.1, range_max=8.0,
                    range_noise_std=-0.01)


# ---------------------------------------------------------------------------------------------
# simulate_scans: all the robots' lasers in one call (issue 14)
# ---------------------------------------------------------------------------------------------
def _scanner(fov_deg, resolution_deg):
    return laser_config_from({'fov_deg': fov_deg, 'angular_resolution_deg': resolution_deg,
                              'range_min': 0.1, 'range_max': 8.0, 'range_noise_std': 0.0,
                              'scan_rate': 10.0, 'mount_x': 0.0, 'mount_y': 0.0, 'mount_yaw_deg': 0.0})


def _same_ranges(a, b):
    a, b = np.asarray(a), np.asarray(b)
    both_inf = np.isinf(a) & np.isinf(b) & (np.sign(a) == np.sign(b))
    with np.errstate(invalid='ignore'):
        close = np.abs(a - b) <= 1e-9
    return bool(np.all(both_inf | close))


@pytest.mark.parametrize('fov_deg, resolution_deg', [(180.0, 1.0), (360.0, 0.5), (270.0, 0.5),
                                                     (90.0, 0.5), (10.0, 0.25)])
def test_batched_scans_equal_one_scan_per_sensor(fov_deg, resolution_deg):
    """Random scenes: every row of simulate_scans is simulate_scan of that sensor with the other
    boxes (its own skipped) and the walls, for wide, full-circle and narrow fans (a box near the
    sensor spans more than the fan, a box behind it may show at both ends of a 270 deg fan)."""
    config = _scanner(fov_deg, resolution_deg)
    rng = np.random.default_rng(5)
    for _ in range(150):
        n, m = int(rng.integers(1, 6)), int(rng.integers(0, 8))
        poses = np.c_[rng.uniform(-3, 3, (n, 2)), rng.uniform(-4, 4, n)]
        boxes = np.c_[rng.uniform(-3, 3, (m, 2)), rng.uniform(-4, 4, m), rng.uniform(0.1, 1.0, (m, 2))]
        walls = rng.uniform(-5, 5, (int(rng.integers(0, 4)), 4))
        skip = rng.integers(-1, m, n) if m else None
        batched = simulate_scans(poses, config, boxes, walls, skip=skip)
        assert batched.shape == (n, config.n_beams)
        for i in range(n):
            others = [boxes[j] for j in range(m) if skip is None or j != skip[i]]
            assert _same_ranges(batched[i], simulate_scan(poses[i], config, boxes=others,
                                                          segments=walls))


def test_batched_scan_sees_the_robot_ahead_and_not_itself(laser):
    config = exact(laser)
    boxes = [(0.0, 0.0, 0.0, 0.44, 0.38), (1.5, 0.0, 0.0, 0.44, 0.38)]  # robot 0 behind robot 1
    sensors = [(0.16, 0.0, 0.0), (1.66, 0.0, 0.0)]                     # their front lasers
    ranges = simulate_scans(sensors, config, boxes, skip=[0, 1])
    middle = config.n_beams // 2
    assert ranges[0, middle] == pytest.approx(1.5 - 0.22 - 0.16)        # the rear face ahead
    assert np.all(np.isinf(ranges[1]))                                  # nothing ahead of robot 1
    # without the skip a sensor inside its own body sees its own front face, 6 cm away:
    # nearer than range_min (REP 117: -inf)
    own = simulate_scans(sensors[:1], config, boxes[:1])
    assert own[0, middle] == -np.inf


def test_batched_noise_is_the_single_scan_noise(laser):
    box, wall = [(1.5, 0.0, 0.0, 0.44, 0.38)], [(2.0, -5.0, 2.0, 5.0)]
    one = simulate_scan((0.0, 0.0, 0.0), laser, boxes=box, segments=wall, rng=3)
    batched = simulate_scans([(0.0, 0.0, 0.0)], laser, box, wall, rng=3)
    assert _same_ranges(batched[0], one)
    noisy = simulate_scans([(0.0, 0.0, 0.0)] * 2, laser, box, wall, rng=3)
    assert not np.allclose(noisy[0], noisy[1])             # one draw per beam of every sensor


def test_batched_scans_refuse_bad_input(laser):
    with pytest.raises(LaserInputError, match='sensor_poses'):
        simulate_scans([(0.0, float('nan'), 0.0)], laser)
    with pytest.raises(LaserInputError, match='skip'):
        simulate_scans([(0.0, 0.0, 0.0)], laser, [(1.0, 0.0, 0.0, 0.4, 0.4)], skip=[0, 1])
    with pytest.raises(LaserInputError, match='length and width'):
        simulate_scans([(0.0, 0.0, 0.0)], laser, [(1.0, 0.0, 0.0, 0.0, 0.4)])
    with pytest.raises(LaserInputError):
        simulate_scans([(0.0, 0.0, 0.0)], 'not a config')
    assert simulate_scans(np.zeros((0, 3)), laser).shape == (0, laser.n_beams)
