"""Leader detection: the scenario suite's table, the Neato lock figures and the cost per scan.

Prints
  1. the scenario suite with ground truth (robust_tracker.perception.scenarios; the simulator's
     ray-caster), one row per scenario: lock rate, mean/p95 position error, wrong-target and
     static-structure scans, time to acquire, time to declare lost (test/test_leader_scenarios.py
     asserts the same numbers);
  2. the lock on the real Neato person_follower bag (if ../shared/data is present), also with the
     laser mounting off by +-3 cm / +-1 deg; the real lidar recordings with motion-capture ground
     truth of ../shared/data/leader_real scored by leader_replay --truth-topic (issue 20), and the same
     with the scan timing (+-40/80 ms) and the laser yaw (+-0.03 rad) perturbed, 15 runs each, forwards
     and played backwards, and with another 15/30/45 % of the returns lost (4 seeds each), and as a
     coarser laser would see them (every second beam or scan); each
     recording's scan stamp latency measured from its static scene (leader_replay --scan-latency auto);
  2b. the crossing suite (issue 25): a person crossing in front of, through and behind a walking
     leader (leader 0.3, 0.5, 0.8 m/s; crosser 0.5, 0.8, 1.2 m/s; 4 noise seeds): runs and
     wrong-target scans per variant;
  2c. the vehicle suite (scenarios.vehicle_suite: overtakes, a leader pulling away out of range, the
     ego overtaking, a parallel drive; 6 seeds) seen by an RPLIDAR-like laser with 0-50 % of the
     returns lost, per leader shape and dropout (also alone with --vehicles);
  3. microseconds per scan (wall: median over --repeat passes of each sequence; CPU of this process:
     the fastest pass) of segment_scan alone and of LeaderTracker.update (segmentation + background
     map + all-object tracking + leader outline model + leader filter):
       * synthetic-181: the packaged 181-beam SICK-like laser, a Pioneer circling in a room with a box;
       * synthetic-361: the same scene seen by the Neato-like 360-degree laser (361 beams);
       * real-361: the 181 scans of the Neato person_follower bag.
     The machine may be shared: compare the ratios within one run.
  4. with --baseline DIR (a copy of an earlier robust_tracker/perception/ package): that version
     and this one timed in the same process, passes interleaved (CPU, fastest pass), on
     synthetic-361 and real-361, and whether their estimates are identical scan by scan;
  5. with --profile: where LeaderTracker.update spends its time on real-361 (synthetic-361 without
     the data): cProfile's functions by own time (numpy calls count in the function calling them).

  6. with --crossing-angles: only crossings beyond the suite (a person or a Pioneer leader, a person
     or a Pioneer crossing at 45/90/135 deg in front of, through and behind it; 4 seeds), per pair
     and angle the runs with a wrong-target scan or a second track;
  7. with --passes N --workload NAME: only N replays of that workload (synthetic-361 or real-361), no
     output, for an instruction count that does not depend on the machine's load:
       valgrind --tool=callgrind --trace-children=yes .venv/bin/python bench/bench_detection.py --workload real-361 --passes 2
     minus the same with --passes 0, divided by 2 x the scans, is the instructions per scan.

Usage: .venv/bin/python bench/bench_detection.py [--repeat N] [--no-table] [--baseline DIR] [--profile]
       [--crossing-angles] [--vehicles] [--workload NAME --passes N]
"""
import argparse
import cProfile
import dataclasses
import importlib
import importlib.util
import io
import math
import os
import pstats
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
LEADER_REAL = os.path.join(os.path.dirname(os.path.dirname(NEATO)), 'leader_real')
# (bag, laser mounting from its SOURCE.md, truth topics)
REAL_RECORDINGS = [('datmo_two_robots', '-0.104,0.047,-0.100', ['/ground_truth/robot_1', '/ground_truth/robot_2']),
                   ('datmo_intersection', '-0.157,0.038,0.003', ['/ground_truth/red_car']),
                   ('leg_tracker_people_demo', '0,0,0', [])]


def real_recordings():
    """Each real recording through leader_replay (with --truth-topic where it has truth)."""
    import contextlib
    import io
    import tempfile
    from robust_tracker.bags.leader_replay import main as replay_main
    if not os.path.isdir(LEADER_REAL):
        print('Real lidar recordings: skipped, %s not present\n' % LEADER_REAL)
        return
    print('Real lidar recordings with motion-capture ground truth (leader_replay --truth-topic, defaults):')
    with tempfile.TemporaryDirectory() as tmp:
        for name, offset, truths in REAL_RECORDINGS:
            args = ['--bag', os.path.join(LEADER_REAL, name), '--laser-offset=' + offset,
                    '--output', os.path.join(tmp, name + '.csv')]
            for topic in truths:
                args += ['--truth-topic', topic]
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                replay_main(args)
            print('  %s: %s' % (name, (out.getvalue() or err.getvalue()).strip().replace('leader_replay: ', '')))
    print()


# the scan timing and laser heading errors of the perturbed replays: a driver that stamps a scan at its
# end rather than its start (one 12 Hz scan: 80 ms), a mounting estimated by registration (+-1.7 deg)
PERTURBED_LATENCIES = (-0.08, -0.04, 0.0, 0.04, 0.08)     # s
PERTURBED_YAWS = (-0.03, 0.0, 0.03)                       # rad


def perturbed_table():
    """The recordings with truth replayed with the scan timing and laser yaw perturbed
    (:func:`robust_tracker.bags.leader_replay.perturbed_runs`): a stand-in for recordings of other robots."""
    from robust_tracker.bags.leader_replay import perturbed_runs
    if not os.path.isdir(LEADER_REAL):
        return
    print('The same recordings with the pose taken %s s before each scan stamp and the laser yaw off by %s rad '
          '(%d runs each; leader_replay.perturbed_runs):'
          % ('/'.join('%+g' % v for v in PERTURBED_LATENCIES), '/'.join('%+g' % v for v in PERTURBED_YAWS),
             len(PERTURBED_LATENCIES) * len(PERTURBED_YAWS)))
    print('Played backwards too (reversed: every vehicle drives its path backwards through the same room).')
    print('| recording | runs with a static lock | static-lock scans | longest static run s | locked elsewhere '
          '| locked on the truth | held, worst run | runs not acquired within 1 s | mean error mm, worst run |')
    print('|---|---|---|---|---|---|---|---|---|')
    for label, path, mount, truths, reverse in _recordings_both_ways():
        runs = perturbed_runs(path, mount, truths, PERTURBED_LATENCIES, PERTURBED_YAWS, reverse=reverse)
        print('| %s | %s |' % (label, _replay_cells(runs)))
    print()


def _recordings_both_ways():
    """(label, bag path, laser mounting, truth topics, reverse) of each real recording with truth,
    forwards and played backwards."""
    for name, offset, truths in REAL_RECORDINGS:
        if truths:
            for reverse in (False, True):
                yield (name + (', reversed' if reverse else ''), os.path.join(LEADER_REAL, name),
                       tuple(float(v) for v in offset.split(',')), truths, reverse)


def _replay_cells(runs):
    """The table cells of a set of scored replays ((_, _, TruthScore, longest static run) each):
    runs with a static lock, static-lock scans, the longest static run, scans locked elsewhere and
    on the truth, the worst run's held share, runs not acquired within 1 s, the worst run's mean
    error [mm]."""
    scores = [run[2] for run in runs]
    errors = [s.mean_error for s in scores if math.isfinite(s.mean_error)]
    held = [s.held for s in scores if math.isfinite(s.held)]
    return '%d of %d | %d | %.2f | %d | %d | %s | %d | %s' % (
        sum(1 for s in scores if s.static_locks), len(runs), sum(s.static_locks for s in scores),
        max(run[3] for run in runs), sum(s.locked_elsewhere for s in scores),
        sum(s.locked_on_truth for s in scores), '%.3f' % min(held) if held else '-',
        sum(1 for s in scores if not s.time_to_acquire <= 1.0),
        '%.0f' % (1000 * max(errors)) if errors else '-')


# another share of the returns lost at random on top of the recordings' own dropouts
DROPOUT_SHARES = (0.15, 0.3, 0.45)
DROPOUT_SEEDS = (0, 1, 2, 3)


def dropout_table():
    """The recordings with truth replayed with more of their returns lost
    (:func:`robust_tracker.bags.leader_replay.dropout_runs`), forwards and played backwards."""
    from robust_tracker.bags.leader_replay import dropout_runs
    if not os.path.isdir(LEADER_REAL):
        return
    print('The same recordings with another %s of the returns lost at random (%d seeds each; '
          'leader_replay.dropout_runs), forwards and played backwards:'
          % ('/'.join('%g' % v for v in DROPOUT_SHARES), len(DROPOUT_SEEDS)))
    print('| recording | lost | runs with a static lock | static-lock scans | longest static run s '
          '| locked elsewhere | locked on the truth | held, worst run | runs not acquired within 1 s '
          '| mean error mm, worst run |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for label, path, mount, truths, reverse in _recordings_both_ways():
        runs = dropout_runs(path, mount, truths, DROPOUT_SHARES, DROPOUT_SEEDS, reverse=reverse)
        for share in DROPOUT_SHARES:
            print('| %s | %g | %s |' % (label, share, _replay_cells([run for run in runs if run[0] == share])))
    print()


# a coarser laser on the same robot: every second beam (2 deg) or every second scan (6 Hz), both phases
COARSER_VARIANTS = ((2, 1, 0), (2, 1, 1), (1, 2, 0), (1, 2, 1))   # (beam step, scan step, phase)


def coarser_table():
    """The recordings with truth replayed as a coarser laser would have seen them
    (:func:`robust_tracker.bags.leader_replay.coarser_runs`), forwards and played backwards."""
    from robust_tracker.bags.leader_replay import coarser_runs
    if not os.path.isdir(LEADER_REAL):
        return
    print('The same recordings seen by a coarser laser: every second beam (2 deg) or every second scan '
          '(6 Hz), both phases (leader_replay.coarser_runs), forwards and played backwards:')
    print('| recording | laser | runs with a static lock | static-lock scans | longest static run s '
          '| locked elsewhere | locked on the truth | held, worst run | runs not acquired within 1 s '
          '| mean error mm, worst run |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for label, path, mount, truths, reverse in _recordings_both_ways():
        runs = coarser_runs(path, mount, truths, COARSER_VARIANTS, reverse=reverse)
        for what, beams in (('every second beam', 2), ('every second scan', 1)):
            print('| %s | %s | %s |' % (label, what, _replay_cells([run for run in runs if run[0][0] == beams])))
    print()


def latency_table():
    """Each real recording's scan stamp latency as ``leader_replay --scan-latency auto`` measures it
    (:func:`robust_tracker.perception.scan_timing.estimate_scan_latency`), and the recordings with truth
    scored with it."""
    from robust_tracker.bags.leader_replay import perturbed_runs
    from robust_tracker.perception.scan_timing import estimate_scan_latency
    bags = [(os.path.join(os.path.dirname(NEATO), name), None, []) for name in ('drive_square', 'person_follower')]
    bags += [(os.path.join(LEADER_REAL, name), tuple(float(v) for v in offset.split(',')), truths)
             for name, offset, truths in REAL_RECORDINGS if truths]
    rows = []
    for path, offset, truths in bags:
        if not os.path.isdir(path):
            continue
        records, mount, _ = read_scan_bag(path)
        offset = offset or mount
        estimate = estimate_scan_latency(records, offset, load_leader_follower_config().scan_timing)
        figures = '-'
        if truths and estimate is not None and estimate.chosen:
            [(_, _, score, _)] = perturbed_runs(path, offset, truths, (estimate.chosen,), (0.0,))
            figures = ('%d on the truth, %d elsewhere (%d static), held %.3f, error %.0f / %.0f mm'
                       % (score.locked_on_truth, score.locked_elsewhere, score.static_locks, score.held,
                          1000 * score.mean_error, 1000 * score.p95_error))
        rows.append('| %s | %s | %s | %s | %s |' % (
            os.path.basename(path), '-' if estimate is None else '%.3f s' % estimate.latency,
            '-' if estimate is None else '%.1f (%d)' % (estimate.z, estimate.blocks),
            'no' if estimate is None or not estimate.significant else 'yes', figures))
    if rows:
        print('Scan stamp latency measured from the static scene (leader_replay --scan-latency auto):')
        print('| recording | estimate | z (blocks) | used | scored with it |')
        print('|---|---|---|---|---|')
        print('\n'.join(rows))
        print()


def crossing_table(seeds=4, leader_speeds=(0.3, 0.5, 0.8)):
    """The crossing suite: per variant, runs with a wrong-target scan and the wrong-target scans."""
    config = load_leader_follower_config()
    laser = load_laser_config()
    print('Crossing suite (%d seeds per variant; person leader, default config):' % seeds)
    print('| leader m/s | place | crosser m/s | runs with a wrong-target scan | wrong-target scans | track lost |')
    print('|---|---|---|---|---|---|')
    total = runs = 0
    for scenario in scenarios.crossing_suite(leader_speeds=leader_speeds):
        bad = wrong = lost = 0
        for seed in range(seeds):
            result, history = scenarios.run_scenario(scenario, config, laser, simulate_scan, seed=seed)
            bad += result.wrong_target > 0
            wrong += result.wrong_target
            lost += any(e.state == LeaderState.LOST for _, _, e, _ in history)
            runs += 1
        total += wrong
        place, crosser, leader = scenario.name[len('crossing_'):].rsplit('_', 2)
        print('| %s | %s | %s | %d of %d | %d | %d |' % (leader, place.replace('_', ' '), crosser, bad, seeds, wrong, lost))
    print('%d runs, %d wrong-target scans\n' % (runs, total))


# m, centre to centre: closer than this, the crosser and the leader touch or overlap (a person's
# 0.25 m radius and a Pioneer's 0.19 m half width; two Pioneers side by side: 0.38 m)
BODIES_TOUCH = 0.45


def closest_approach(scenario, period=0.1):
    """Smallest distance [m] between the leader's and the crosser's centres (a person crosser's: the
    mean of its legs) over ``scenario``, sampled every ``period`` s."""
    closest = math.inf
    for k in range(int(round(scenario.duration / period))):
        t = k * period
        boxes, circles = scenario.movers(t)
        if boxes:
            centre = boxes[0][:2]
        elif circles:
            centre = (sum(c[0] for c in circles) / len(circles), sum(c[1] for c in circles) / len(circles))
        else:
            continue
        x, y = scenario.leader(t)[:2]
        closest = min(closest, math.hypot(centre[0] - x, centre[1] - y))
    return closest


def crossing_angles_table(seeds=4, leader_speeds=(0.3, 0.6), crosser_speeds=(0.5, 1.0), angles=(45, 90, 135)):
    """Crossings beyond the suite: a person or a Pioneer leader, a person or a Pioneer crossing at
    45/90/135 deg in front of, through and behind it: per pair and angle, runs with a wrong-target
    scan or a second track, how many of those the crosser touched or overlapped the leader in
    (:data:`BODIES_TOUCH`), and the wrong-target scans."""
    config = load_leader_follower_config()
    laser = load_laser_config()
    print('Crossings at an angle (%d seeds; leader %s m/s, crosser %s m/s; in front, through, behind;'
          ' default config):' % (seeds, '/'.join('%.1f' % v for v in leader_speeds),
                                 '/'.join('%.1f' % v for v in crosser_speeds)))
    print('| leader | crosser | angle deg | runs with a wrong-target scan or a second track | of them, the bodies '
          'within %.2f m | wrong-target scans |' % BODIES_TOUCH)
    print('|---|---|---|---|---|---|')
    for shape, crosser in (('person', 'person'), ('pioneer', 'person'), ('person', 'pioneer'), ('pioneer', 'pioneer')):
        for angle in angles:
            bad = touching = wrong = runs = 0
            for u in leader_speeds:
                for place in scenarios.CROSSING_PLACES:
                    for v in crosser_speeds:
                        scenario = scenarios.crossing_scenario(place, v, leader_speed=u, angle=angle,
                                                               crosser=crosser, shape=shape)
                        touch = closest_approach(scenario) < BODIES_TOUCH
                        for seed in range(seeds):
                            result, history = scenarios.run_scenario(scenario, config, laser, simulate_scan,
                                                                     seed=seed)
                            tracks = len({e.track_id for _, _, e, _ in history if e.track_id})
                            failed = result.wrong_target > 0 or tracks > 1
                            bad += failed
                            touching += failed and touch
                            wrong += result.wrong_target
                            runs += 1
            print('| %s | %s | %d | %d of %d | %d | %d |' % (shape, crosser, angle, bad, runs, touching, wrong))
    print()


# dropouts of the vehicle suite: a dark car body and grazing walls return little (the datmo recordings'
# RPLIDAR loses 10-50 % of the returns on them)
VEHICLE_DROPOUTS = (0.0, 0.2, 0.4, 0.5)


def vehicle_table(seeds=6, shapes=('pioneer', 'small_robot'), dropouts=VEHICLE_DROPOUTS):
    """The vehicle suite (overtakes, a leader pulling away, the ego overtaking, a parallel drive;
    scenarios.vehicle_suite) seen by the RPLIDAR-like laser: per leader shape and dropout, the runs
    with a static lock and their scans; apart from the parallel drive (where either vehicle is one
    ahead) the runs with a lock off the leader, and those in which the moving leader was not
    acquired within 1 s; the parallel drive's runs locked on its second vehicle; the mean lock rate
    and the worst run's mean error where the leader was locked."""
    config = load_leader_follower_config()
    laser = laser_config_from(scenarios.RPLIDAR_LASER, 'RPLIDAR_LASER')
    print('Vehicle suite (%d scenes, %d seeds; RPLIDAR-like laser, default config):'
          % (len(scenarios.vehicle_suite()), seeds))
    print('| leader | dropout | runs with a static lock | static-lock scans | other scenes: runs off the leader '
          '| other scenes: not acquired within 1 s | parallel drive: runs on the second vehicle '
          '| lock rate, mean | mean error mm, worst run |')
    print('|---|---|---|---|---|---|---|---|---|')
    for shape in shapes:
        for dropout in dropouts:
            runs = [(scenario.name.startswith('parallel'),
                     scenarios.run_scenario(scenario, config, laser, simulate_scan, seed=seed)[0])
                    for scenario in scenarios.vehicle_suite(shape, dropout) for seed in range(seeds)]
            results = [r for _, r in runs]
            others = [r for parallel, r in runs if not parallel]
            rates = [r.lock_rate for r in results if math.isfinite(r.lock_rate)]
            errors = [r.mean_error for r in results if math.isfinite(r.mean_error)]
            print('| %s | %.1f | %d of %d | %d | %d of %d | %d of %d | %d of %d | %.3f | %.0f |'
                  % (shape, dropout, sum(1 for r in results if r.static_locks), len(results),
                     sum(r.static_locks for r in results), sum(1 for r in others if r.wrong_target), len(others),
                     sum(1 for r in others if not (r.time_to_acquire is not None and r.time_to_acquire <= 1.0)),
                     len(others), sum(1 for parallel, r in runs if parallel and r.wrong_target > r.static_locks),
                     len(runs) - len(others), statistics.mean(rates) if rates else math.nan,
                     1e3 * max(errors) if errors else math.nan))
            sys.stdout.flush()
    print()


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


def load_baseline(directory):
    """An earlier copy of the perception package (``directory``), imported as a sibling of this one
    (``robust_tracker.perception_baseline``): its (leader_tracker, config) modules."""
    init = os.path.join(directory, '__init__.py')
    if not os.path.isfile(init):
        sys.exit('--baseline: %s is not a copy of robust_tracker/perception (no __init__.py)' % directory)
    name = 'robust_tracker.perception_baseline'
    spec = importlib.util.spec_from_file_location(name, init, submodule_search_locations=[directory])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return importlib.import_module(name + '.leader_tracker'), importlib.import_module(name + '.config')


def _estimate_key(e):
    """Everything an estimate says, comparable across two versions of the package."""
    return (str(e.state), e.track_id, e.position, e.velocity,
            None if e.covariance is None else e.covariance.tolist(), e.range, e.bearing, e.detected, e.coasting,
            None if e.cluster is None else dataclasses.astuple(e.cluster), None if e.event is None else str(e.event),
            getattr(e, 'width', None), getattr(e, 'length', None))


def _cpu_pass(module, config, mount, scans):
    tracker = module.LeaderTracker(config, laser_mount=mount)
    c0 = time.process_time()
    estimates = [tracker.update(*scan) for scan in scans]
    return (time.process_time() - c0) / len(scans), estimates


def compare_baseline(directory, repeat):
    """Per scan, CPU fastest pass of the baseline and of this version, passes interleaved."""
    old_tracker, old_config = load_baseline(directory)
    workloads = [('synthetic-361', old_config.load_leader_follower_config()) + synthetic_scans(neato_laser())]
    real = real_scans()
    if real is not None:
        workloads.append(('real-361', old_config.load_leader_follower_config(profile='person')) + real)
    current = sys.modules[LeaderTracker.__module__]
    for name, config_old, config, mount, scans in workloads:
        old_times, new_times = [], []
        for _ in range(repeat):
            t, old_estimates = _cpu_pass(old_tracker, config_old, mount, scans)
            old_times.append(t)
            t, new_estimates = _cpu_pass(current, config, mount, scans)
            new_times.append(t)
        same = all(_estimate_key(a) == _estimate_key(b) for a, b in zip(old_estimates, new_estimates))
        print('%-14s baseline %6.1f us/scan, this version %6.1f us/scan (x%.2f faster); estimates identical: %s'
              % (name, 1e6 * min(old_times), 1e6 * min(new_times), min(old_times) / min(new_times),
                 'yes' if same else 'NO'))
    if real is None:
        print('real-361       skipped: %s not present' % NEATO)


def profile_update(repeat):
    """cProfile of LeaderTracker.update over ``repeat`` passes: the top functions by own time."""
    real = real_scans()
    name, (config, mount, scans) = ('real-361', real) if real is not None else ('synthetic-361',
                                                                                 synthetic_scans(neato_laser()))
    profiler = cProfile.Profile()
    for _ in range(repeat):
        tracker = LeaderTracker(config, laser_mount=mount)
        profiler.enable()
        for scan in scans:
            tracker.update(*scan)
        profiler.disable()
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out)
    stats.sort_stats('tottime').print_stats(20)
    print('Profile of LeaderTracker.update on %s (%d passes; cProfile slows it ~1.5x):' % (name, repeat))
    print('\n'.join(line for line in out.getvalue().splitlines() if line.strip()))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=20, help='passes over each sequence (median reported)')
    parser.add_argument('--no-table', action='store_true', help='only the timings')
    parser.add_argument('--crossing-angles', action='store_true',
                        help='only the crossings at an angle, with person and Pioneer leaders and crossers')
    parser.add_argument('--vehicles', action='store_true',
                        help='only the vehicle suite (RPLIDAR-like laser, dropouts 0-0.5)')
    parser.add_argument('--baseline', metavar='DIR',
                        help='a copy of an earlier robust_tracker/perception/ to time against this one')
    parser.add_argument('--profile', action='store_true', help='print where LeaderTracker.update spends its time')
    parser.add_argument('--workload', choices=('synthetic-361', 'real-361'), help='with --passes: only replay this')
    parser.add_argument('--passes', type=int, help='replays of --workload, nothing printed (for callgrind)')
    args = parser.parse_args()
    if args.workload is not None and args.passes is not None:
        config, mount, scans = synthetic_scans(neato_laser()) if args.workload == 'synthetic-361' else real_scans()
        for _ in range(args.passes):
            tracker = LeaderTracker(config, laser_mount=mount)
            for scan in scans:
                tracker.update(*scan)
        return
    if args.crossing_angles:
        crossing_angles_table()
        return
    if args.vehicles:
        vehicle_table()
        return
    if args.baseline or args.profile:
        if args.baseline:
            compare_baseline(os.path.abspath(args.baseline), args.repeat)
        if args.profile:
            profile_update(min(args.repeat, 5))
        return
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
        real_recordings()
        perturbed_table()
        dropout_table()
        coarser_table()
        latency_table()
        crossing_table()
        vehicle_table()
    time_workload('synthetic-181', *synthetic_scans(load_laser_config()), args.repeat)
    time_workload('synthetic-361', *synthetic_scans(neato_laser()), args.repeat)
    real = real_scans()
    if real is None:
        print('real-361       skipped: %s not present' % NEATO)
    else:
        time_workload('real-361', *real, args.repeat)


if __name__ == '__main__':
    main()
