"""Time leader detection per scan: segmentation alone, and segmentation + tracking (LeaderTracker.update).

Two workloads:
  * synthetic: the packaged 181-beam SICK-like laser looking at a Pioneer leader circling in a room
    (walls, a static box), 10 Hz, with range noise;
  * real: the 181 scans (361 beams each) of the Neato person_follower bag, if present.

Usage: .venv/bin/python bench/bench_detection.py [--repeat N]
Prints microseconds per scan (median over N passes of the whole sequence).
"""
import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robust_tracker.sim.laser import load_laser_config, simulate_scan  # noqa: E402
from robust_tracker.bags.scan_replay import read_scan_bag  # noqa: E402
from robust_tracker.perception.config import load_leader_follower_config  # noqa: E402
from robust_tracker.perception.leader_tracker import LeaderTracker  # noqa: E402
from robust_tracker.perception.segmentation import segment_scan  # noqa: E402

NEATO = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                     'shared', 'data', 'neato_comprobo24', 'person_follower')


def synthetic_scans(n=300):
    laser = load_laser_config()
    config = load_leader_follower_config()
    rng = np.random.default_rng(0)
    walls = [(-1.0, 3.0, 6.0, 3.0), (6.0, 3.0, 6.0, -3.0), (6.0, -3.0, -1.0, -3.0)]
    scans = []
    for k in range(n):
        t = 0.1 * k
        a = 0.4 * t
        box = (2.5 + math.cos(a), math.sin(a), a + math.pi / 2, config.leader_length, config.leader_width)
        ranges = simulate_scan(laser.sensor_pose((0.0, 0.0, 0.0)), laser, boxes=[box, (1.0, 2.0, 0.0, 0.4, 0.4)],
                               segments=walls, rng=rng)
        scans.append((t, (0.0, 0.0, 0.0), ranges, laser.angle_min, laser.angle_increment,
                      laser.range_min, laser.range_max, laser.angle_max))
    return config, laser.mount, scans


def real_scans():
    """The Neato bag's scans with interpolated odometry, or None when the data is absent."""
    if not os.path.isdir(NEATO):
        return None
    records, mount = read_scan_bag(NEATO)
    return load_leader_follower_config(profile='person'), mount, [r.tracker_args() for r in records]


def time_workload(name, config, mount, scans, repeat):
    seg = config.segmentation
    seg_times, track_times = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _, _, ranges, amin, inc, rmin, rmax, amax in scans:
            segment_scan(ranges, amin, inc, rmin, rmax, seg.jump_distance, seg.max_gap_beams, seg.min_points, amax)
        seg_times.append((time.perf_counter() - t0) / len(scans))
        tracker = LeaderTracker(config, laser_mount=mount)
        t0 = time.perf_counter()
        for scan in scans:
            tracker.update(*scan)
        track_times.append((time.perf_counter() - t0) / len(scans))
    beams = len(scans[0][2])
    print('%-10s %4d scans x %3d beams: segment_scan %7.1f us/scan, LeaderTracker.update '
          '(segmentation + background map + tracking) %7.1f us/scan'
          % (name, len(scans), beams, 1e6 * statistics.median(seg_times), 1e6 * statistics.median(track_times)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=20, help='passes over each sequence (median reported)')
    args = parser.parse_args()
    time_workload('synthetic', *synthetic_scans(), args.repeat)
    real = real_scans()
    if real is None:
        print('real       skipped: %s not present' % NEATO)
    else:
        time_workload('real', *real, args.repeat)


if __name__ == '__main__':
    main()
