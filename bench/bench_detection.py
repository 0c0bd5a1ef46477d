"""Leader detection: the scenario suite's table, the Neato lock figures and the cost per scan.

Prints
  1. the scenario suite with ground truth (robust_tracker.perception.scenarios; the simulator's
     ray-caster), one row per scenario: lock rate, mean/p95 position error, wrong-target and
     static-structure scans, time to acquire, time to declare lost (test/test_leader_scenarios.py
     asserts the same numbers);
  2. the lock on the real Neato person_follower bag (if ../shared/data is present), also with the
     laser mounting off by +-3 cm / +-1 deg;
  3. microseconds per scan (wall: median over --repeat passes of each sequence; CPU of this process:
     the fastest pass) of segment_scan alone and of LeaderTracker.update (segmentation + background
     map + all-object tracking + leader outline model + leader filter):
       * synthetic-181: the packaged 181-beam SICK-like laser, a Pioneer circling in a room with a box;
       * synthetic-361: the same scene seen by the Neato-like 360-degree laser (361 beams);
       * real-361: the 181 scans of the Neato person_follower bag.
     The machine may be shared: compare the ratios within one run.

Usage: .venv/bin/python bench/bench_detection.py [--repeat N] [--no-table]
"""
import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robust_tracker.bags.scan_replay import person_lock_share, read_scan_bag, replay_bag  # noqa: E402
from robust_tracker.perception import scenarios  # noqa: E402
from robust_tracker.perception.config import load_leader_follower_config  # noqa: E402
from robust_tracker.perception.leader_tracker import LeaderState, LeaderTracker  # noqa: E402
from robust_tracker.perception.segmentation import segment_scan  # noqa: E402
from robust_tracker.sim.laser import laser_config_from, load_laser_config, simulate_scan  # noqa: E402

# (dx [m], dy [m], dyaw [deg]) added to the laser mounting the tracker is told (issue 11: "a +-3 cm / +-1 deg
# change of the laser's mounting moves the lock rate of one recording between 0.00 and 0.73")
MOUNT_ERRORS = [(0.03, 0.0, 0.0), (-0.03, 0.0, 0.0), (0.0, 0.03, 0.0), (0.0, -0.03, 0.0), (0.0, 0.0, 1.0),
                (0.0, 0.0, -1.0), (0.03, 0.03, 1.0), (-0.03, -0.03, -1.0)]
NEATO = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                     'shared', 'data', 'neato_comprobo24', 'person_follower')


def neato_laser():
    return laser_config_from(scenarios.NEATO_LASER, 'NEATO_LASER')


def synthetic_scans(laser, n=300):
    config = load_leader_follower_config()
    rng = np.random.default_rng(0)
    walls = [(-1.0, 3.0, 6.0, 3.0), (6.0, 3.0, 6.0, -3.0), (6.0, -3.0, -1.0, -3.0), (-1.0, -3.0, -1.0, 3.0)]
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
    records, mount, _ = read_scan_bag(NEATO)
    return load_leader_follower_config(profile='person'), mount, [r.tracker_args() for r in records]


def time_workload(name, config, mount, scans, repeat):
    """Per scan: wall time (median over the passes) and CPU time of this process (fastest pass: on
    a shared machine the least disturbed one) of segment_scan and of LeaderTracker.update."""
    seg = config.segmentation
    seg_times, track_times, track_cpu = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _, _, ranges, amin, inc, rmin, rmax, amax in scans:
            segment_scan(ranges, amin, inc, rmin, rmax, seg.jump_distance, seg.max_gap_beams, seg.min_points, amax)
        seg_times.append((time.perf_counter() - t0) / len(scans))
        tracker = LeaderTracker(config, laser_mount=mount)
        t0, c0 = time.perf_counter(), time.process_time()
        for scan in scans:
            tracker.update(*scan)
        track_times.append((time.perf_counter() - t0) / len(scans))
        track_cpu.append((time.process_time() - c0) / len(scans))
    beams = len(scans[0][2])
    seg_us, track_us = 1e6 * statistics.median(seg_times), 1e6 * statistics.median(track_times)
    print('%-14s %4d scans x %3d beams: segment_scan %7.1f us/scan, LeaderTracker.update %7.1f us/scan '
          '(%.1f x segment_scan; CPU, fastest pass: %.1f us/scan)'
          % (name, len(scans), beams, seg_us, track_us, track_us / seg_us, 1e6 * min(track_cpu)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=20, help='passes over each sequence (median reported)')
    parser.add_argument('--no-table', action='store_true', help='only the timings')
    args = parser.parse_args()
    if not args.no_table:
        config = load_leader_follower_config()
        lasers = {'sick': load_laser_config(), 'neato': neato_laser()}
        results = [scenarios.run_scenario(s, config, lasers[s.laser], simulate_scan, seed=0)[0]
                   for s in scenarios.default_suite()]
        print('Scenario suite (defaults, seed 0; errors against the leader\'s ground-truth centre):')
        print(scenarios.format_table(results))
        print()
        if os.path.isdir(NEATO):
            share, n = person_lock_share(NEATO)
            print('Neato person_follower: measured lock in %d of %d scans (%.3f)' % (round(share * n), n, share))
            _, mount, _ = read_scan_bag(NEATO)
            shares = []
            for dx, dy, dyaw in MOUNT_ERRORS:
                replay = replay_bag(NEATO, laser_mount=(mount[0] + dx, mount[1] + dy, mount[2] + math.radians(dyaw)))
                shares.append(sum(1 for e in replay.estimates if e.state == LeaderState.TRACKING and e.detected))
            print('  with the laser mounting off by +-3 cm / +-1 deg (%d variants): %d..%d of %d scans (%.3f..%.3f)\n'
                  % (len(MOUNT_ERRORS), min(shares), max(shares), n, min(shares) / n, max(shares) / n))
        else:
            print('Neato person_follower: skipped, %s not present\n' % NEATO)
    time_workload('synthetic-181', *synthetic_scans(load_laser_config()), args.repeat)
    time_workload('synthetic-361', *synthetic_scans(neato_laser()), args.repeat)
    real = real_scans()
    if real is None:
        print('real-361       skipped: %s not present' % NEATO)
    else:
        time_workload('real-361', *real, args.repeat)


if __name__ == '__main__':
    main()
