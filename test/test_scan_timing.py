"""The scan latency estimate (perception/scan_timing.py) on simulated scans of known timing: a robot
that turns on the spot and drives in a walled room with furniture, its scans taken ``latency`` before
their stamps. No rclpy."""
import math
from dataclasses import dataclass

import numpy as np
import pytest

from robust_tracker.config import ConfigError
from robust_tracker.perception.config import load_leader_follower_config
from robust_tracker.perception.scan_timing import estimate_scan_latency
from robust_tracker.sim.laser import load_laser_config, simulate_scan

WALLS = [(-3.0, 3.0, 5.0, 3.0), (5.0, 3.0, 5.0, -2.5), (5.0, -2.5, -3.0, -2.5), (-3.0, -2.5, -3.0, 3.0),
         (1.0, 1.5, 2.2, 1.9)]
FURNITURE = [(3.5, -1.0, 0.3, 0.6, 0.4), (-1.5, 1.8, 1.0, 0.5, 0.5), (0.5, -1.8, 0.0, 0.8, 0.3)]
SCAN_PERIOD = 0.1       # s


@dataclass(frozen=True)
class Record:
    stamp: float
    ego_pose: tuple
    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float


def motion(t):
    """Robot pose at ``t`` [s]: turns on the spot (0.5 rad/s for 2 s, then back), drives 0.3 m/s,
    pauses, again: the yaw rate and speed change every 2 s, which is what tells the latency."""
    phase, within = divmod(t, 8.0)
    x = 0.3 * 2.0 * phase                      # 0.6 m per cycle, driven in the third 2 s
    yaw = 0.0
    if within < 2.0:
        yaw = 0.5 * within
    elif within < 4.0:
        yaw = 1.0 - 0.5 * (within - 2.0)
    elif within < 6.0:
        x += 0.3 * (within - 4.0)
    else:
        x += 0.6
    return (x - 1.0, 0.2 * math.sin(0.3 * phase), yaw)


def recording(latency, seconds=40.0, still=False, seed=0):
    """Scans taken at ``t`` and stamped ``t + latency``, each with the pose at its stamp."""
    laser = load_laser_config()
    rng = np.random.default_rng(seed)
    records = []
    for k in range(int(seconds / SCAN_PERIOD)):
        t = k * SCAN_PERIOD
        taken = motion(0.0 if still else t)
        stamped = motion(0.0 if still else t + latency)
        ranges = simulate_scan(laser.sensor_pose(taken), laser, boxes=FURNITURE, segments=WALLS, rng=rng)
        records.append(Record(t + latency, stamped, ranges, laser.angle_min, laser.angle_increment,
                              laser.range_min, laser.range_max))
    return records, laser.mount


@pytest.mark.parametrize('latency', [0.25, 0.1, -0.05])
def test_the_latency_of_late_or_early_stamps_is_recovered(latency):
    records, mount = recording(latency)
    estimate = estimate_scan_latency(records, mount, load_leader_follower_config().scan_timing)
    assert estimate.significant, estimate
    assert abs(estimate.chosen - latency) <= 0.02, estimate


def test_right_stamps_are_kept():
    records, mount = recording(0.0)
    estimate = estimate_scan_latency(records, mount, load_leader_follower_config().scan_timing)
    assert abs(estimate.latency) <= 0.02 and abs(estimate.chosen) <= 0.02, estimate


def test_a_robot_that_never_moves_tells_nothing():
    records, mount = recording(0.2, seconds=5.0, still=True)
    assert estimate_scan_latency(records, mount, load_leader_follower_config().scan_timing) is None


def test_too_short_a_recording_is_not_significant():
    """2 s of motion: fewer blocks than scan_timing.min_blocks, so the stamps are kept."""
    records, mount = recording(0.25, seconds=2.0)
    estimate = estimate_scan_latency(records, mount, load_leader_follower_config().scan_timing)
    assert estimate is not None and not estimate.significant and estimate.chosen == 0.0


def test_the_candidates_span_the_configured_range():
    cfg = load_leader_follower_config().scan_timing
    candidates = cfg.candidates
    assert candidates[0] == cfg.latency_min and abs(candidates[-1] - cfg.latency_max) < 1e-9
    assert 0.0 in candidates


@pytest.mark.parametrize('key, value', [('gaps', []), ('gaps', [0, 2]), ('gaps', [1.5]), ('latency_step', 0.0),
                                        ('latency_min', 0.1), ('min_blocks', 1)])
def test_a_bad_scan_timing_section_is_a_config_error(tmp_path, key, value):
    import yaml
    from robust_tracker.config import config_path
    with open(config_path('leader_follower.yaml'), encoding='utf-8') as handle:
        data = yaml.safe_load(handle)
    data['scan_timing'][key] = value
    path = tmp_path / 'leader_follower.yaml'
    path.write_text(yaml.safe_dump(data), encoding='utf-8')
    with pytest.raises(ConfigError, match='scan_timing'):
        load_leader_follower_config(str(path))
