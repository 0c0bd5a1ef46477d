"""Offline leader-detection replay: check a detector setting on your own recording.

    python -m robust_tracker.bags.leader_replay --bag BAG --scan-topic /scan --pose-topic /odom \\
        [--laser-offset X,Y,YAW] [--config YAML] [--profile NAME] [--scan-latency S|auto] \\
        --output estimates.csv [--truth-topic /ground_truth/NAME ...] [--json]

(issue 11 asked for ``python -m robust_tracker.leader_detection --bag BAG --scan-topic T --pose-topic T
[--laser-offset X,Y,YAW] [--config YAML] --output estimates.csv``: these are its options; the command
lives in ``bags/`` because it reads bags, and only ``bags/`` and ``nodes/`` may use ROS types)
reads the bag (rosbag2 mcap or sqlite3, ROS 1 ``.bag``, through ``rosbags``; no ROS needed), runs
every scan through :class:`robust_tracker.perception.leader_tracker.LeaderTracker` with the robot
pose interpolated from the pose topic (``nav_msgs/Odometry`` or ``geometry_msgs/PoseStamped``) and
writes one CSV row per scan::

    stamp,state,track_id,x,y,vx,vy,width,length

in the pose topic's frame (s, m, m/s; x..length empty while SEARCHING or LOST, width/length empty
until an uncut view of the leader; width/length: the size of its outline across/along its heading
learnt over the track, the length equal to the width until a side has been seen). The laser mounting comes from the bag's ``/tf_static`` (pose child
frame -> scan frame) unless ``--laser-offset`` gives it (x [m], y [m], yaw [rad] in the robot's
base frame). Bad input (no such bag, missing topic, wrong type, unreadable config) exits with
status 2 and a one-line error. At the end one summary line goes to stderr.

With ``--truth-topic`` (repeated for each vehicle that may be the leader; ``PoseStamped`` or
``Odometry`` in the pose topic's frame) the replay is scored against that ground truth
(:func:`robust_tracker.evaluate.leader_truth.score_leader`): each row gains ``truth`` (the target
the lock is on, ``other`` for something else, empty when not locked), ``truth_distance`` (m to the
nearest target) and ``static`` (1 when a lock on something else sits on static structure), and the
figures are printed on stdout: scans locked on the truth (within 0.3 m), locked on something else
and of those on static structure, time to acquire after a target first moves in the gate, the share
held, mean / p95 / max error while locked, id switches; ``--json`` prints them as one JSON object.
A truth topic that is missing, empty, of another type or in another frame exits with status 2.

``--scan-latency S`` looks the robot pose up at ``stamp - S`` (a driver that stamps its scans late);
``--scan-latency auto`` estimates ``S`` from the recording's static scene
(:func:`robust_tracker.perception.scan_timing.estimate_scan_latency`), uses it when it is
significant (else 0) and says so in one line on stderr: the value to give the leader_follower
node's ``scan_latency`` parameter.
"""
import argparse
import csv
import dataclasses
import json
import math
import sys

import numpy as np

from ..config import ConfigError
from ..perception.config import DetectionInputError, load_leader_follower_config
from ..evaluate.leader_truth import OTHER, TruthTrack, scan_points, score_leader
from ..reference.frames import compose
from ..perception.leader_tracker import LeaderState, LeaderTracker
from ..perception.scan_timing import estimate_scan_latency
from .scan_replay import read_scan_bag, read_truth_topics

CSV_HEADER = ('stamp', 'state', 'track_id', 'x', 'y', 'vx', 'vy', 'width', 'length')
TRUTH_HEADER = ('truth', 'truth_distance', 'static')
AUTO = 'auto'       # --scan-latency auto: estimated from the recording (perception.scan_timing)


def parse_offset(text):
    """``'X,Y,YAW'`` -> (x, y, yaw) floats (m, m, rad)."""
    try:
        values = tuple(float(v) for v in text.split(','))
    except ValueError:
        raise DetectionInputError('--laser-offset must be X,Y,YAW numbers (m, m, rad), got %r' % (text,)) from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise DetectionInputError('--laser-offset must be three finite numbers X,Y,YAW (m, m, rad), got %r'
                                  % (text,))
    return values


def _fmt(value):
    return '' if value is None else '%.6f' % value


def estimate_row(estimate):
    """One CSV row (list of strings) for a :class:`LeaderEstimate`."""
    if estimate.position is None:
        x = y = vx = vy = None
    else:
        (x, y), (vx, vy) = estimate.position, estimate.velocity
    return ['%.9f' % estimate.stamp, estimate.state.value, str(estimate.track_id),
            _fmt(x), _fmt(y), _fmt(vx), _fmt(vy), _fmt(estimate.width), _fmt(estimate.length)]


def score_records(records, estimates, laser_offset, truths, config):
    """The tracker's ``estimates`` over a bag's scan ``records`` (:func:`.scan_replay.read_scan_bag`)
    scored against ``truths`` (:func:`.evaluate.leader_truth.score_leader`; no truths: every lock
    is on something else), the laser at ``laser_offset`` in the robot's frame."""
    sensors = [compose(r.ego_pose, laser_offset) for r in records]
    points = [scan_points(r.ranges, r.angle_min, r.angle_increment, r.range_min, r.range_max, sensor)
              for r, sensor in zip(records, sensors)]
    scans = [(sensor, r.ranges, r.angle_min, r.angle_increment, r.range_min, r.range_max)
             for r, sensor in zip(records, sensors)]
    return score_leader([r.stamp for r in records], [r.ego_pose for r in records], estimates, points, truths,
                        config.gate, config.segmentation.min_points, scans)


def reversed_records(records, truths):
    """The recording played backwards: scans and truth poses in reverse order, each stamp ``t``
    mirrored to ``first + last - t`` of the scans' span. Every vehicle, the robot's own included,
    then drives its path backwards through the same room: another recording of the same scene
    (a rotating laser's beams are taken in the other order, a skew of one scan period at most)."""
    mirror = records[0].stamp + records[-1].stamp
    flipped = [dataclasses.replace(r, stamp=mirror - r.stamp) for r in reversed(records)]
    return flipped, [TruthTrack(t.name, (mirror - t.stamps)[::-1], np.asarray(t.xy)[::-1]) for t in truths]


def mirrored_records(records, truths, laser_offset):
    """The recording mirrored left to right (y -> -y): every pose, truth and beam reflected in the
    odometry frame's x axis, the beams in reverse order, the laser mounting reflected alike.
    Returns ``(records, truths, laser_offset)``: the same scene in a mirrored room, which a
    tracker without a preferred side scores exactly as the original."""
    mirrored = []
    for r in records:
        last = r.angle_min + (len(r.ranges) - 1) * r.angle_increment
        mirrored.append(dataclasses.replace(
            r, ego_pose=(r.ego_pose[0], -r.ego_pose[1], -r.ego_pose[2]),
            ranges=np.asarray(r.ranges)[::-1].copy(), angle_min=-last, angle_max=-r.angle_min))
    flip = np.array([1.0, -1.0])
    return (mirrored, [TruthTrack(t.name, t.stamps, np.asarray(t.xy) * flip) for t in truths],
            (laser_offset[0], -laser_offset[1], -laser_offset[2]))


def dropped_records(records, share, seed):
    """The recording with another ``share`` of each scan's returns lost at random (seeded by
    ``seed``): read as no return (+inf), as a lidar reports its dropouts. A laser of another make,
    or the same one on darker or shinier surfaces, returns fewer of its beams; the datmo RPLIDAR
    already loses 58-66 % of them."""
    rng = np.random.default_rng(seed)
    dropped = []
    for r in records:
        ranges = np.array(r.ranges, dtype=float)
        ranges[rng.random(ranges.size) < share] = math.inf
        dropped.append(dataclasses.replace(r, ranges=ranges))
    return dropped


def _records_with_truth(bag, truth_topics, scan_topic, pose_topic, reverse):
    """``bag``'s scan records and the :class:`TruthTrack` of each of ``truth_topics`` (in the pose
    topic's frame); with ``reverse``, played backwards (:func:`reversed_records`)."""
    records, _, frame = read_scan_bag(bag, scan_topic, pose_topic)
    truths = [TruthTrack(topic, rows[:, 0], rows[:, 1:3])
              for topic, rows in read_truth_topics(bag, truth_topics, frame)]
    return reversed_records(records, truths) if reverse else (records, truths)


def coarser_records(records, beam_step=1, scan_step=1, phase=0):
    """The recording as a coarser laser would have taken it: every ``beam_step``-th beam of each
    scan and every ``scan_step``-th scan, starting at ``phase`` (a 2-degree laser instead of a
    1-degree one, a 6 Hz scan instead of 12 Hz). Fewer returns per object and larger steps between
    scans: another make of laser on the same robot."""
    chosen = records[phase % scan_step::scan_step]
    if beam_step <= 1:
        return chosen
    first = phase % beam_step
    coarser = []
    for r in chosen:
        ranges = np.asarray(r.ranges)[first::beam_step].copy()
        angle_min = r.angle_min + first * r.angle_increment
        increment = beam_step * r.angle_increment
        coarser.append(dataclasses.replace(r, ranges=ranges, angle_min=angle_min, angle_increment=increment,
                                           angle_max=angle_min + increment * (ranges.size - 1)))
    return coarser


def coarser_runs(bag, laser_offset, truth_topics, variants, config=None, scan_topic='/scan',
                 pose_topic='/odom', reverse=False):
    """The tracker over ``bag`` scored against ``truth_topics`` as a coarser laser would have seen it
    (:func:`coarser_records`), per ``(beam_step, scan_step, phase)`` of ``variants``; with
    ``reverse``, played backwards. Returns a list of ``(variant, None, TruthScore, longest static
    run [s])``, as :func:`dropout_runs`."""
    config = config or load_leader_follower_config()
    records, truths = _records_with_truth(bag, truth_topics, scan_topic, pose_topic, reverse)
    return [(variant, None) + _scored_replay(coarser_records(records, *variant), truths, laser_offset, config)
            for variant in variants]


def dropout_runs(bag, laser_offset, truth_topics, shares, seeds, config=None, scan_topic='/scan',
                 pose_topic='/odom', reverse=False):
    """The tracker over ``bag`` scored against ``truth_topics`` with another share of the returns
    lost (:func:`dropped_records`), per ``(share, seed)`` of ``shares`` x ``seeds``; with
    ``reverse``, played backwards (:func:`reversed_records`). Returns a list of ``(share, seed,
    TruthScore, longest static run [s])``, as :func:`perturbed_runs`."""
    config = config or load_leader_follower_config()
    records, truths = _records_with_truth(bag, truth_topics, scan_topic, pose_topic, reverse)
    runs = []
    for share in shares:
        for seed in seeds:
            runs.append((share, seed) + _scored_replay(dropped_records(records, share, seed),
                                                       truths, laser_offset, config))
    return runs


def _scored_replay(records, truths, laser_offset, config):
    """A fresh tracker over ``records`` with the laser at ``laser_offset``, scored against
    ``truths``: ``(TruthScore, longest static run [s])``."""
    tracker = LeaderTracker(config, laser_mount=laser_offset)
    estimates = [tracker.update(*record.tracker_args()) for record in records]
    score = score_records(records, estimates, laser_offset, truths, config)
    return score, longest_static_run(score, [r.stamp for r in records])


def perturbed_runs(bag, laser_offset, truth_topics, latencies, yaw_offsets, config=None,
                   scan_topic='/scan', pose_topic='/odom', reverse=False):
    """The tracker over ``bag`` scored against ``truth_topics`` with the scan's timing and the laser's
    heading off by what a recording of another robot may carry: per ``(latency [s], yaw offset [rad])``
    of ``latencies`` x ``yaw_offsets``, the robot pose taken ``latency`` before each scan stamp (the
    truth shifted alike) and the laser mounting's yaw changed by the offset; with ``reverse``, the
    recording played backwards (:func:`reversed_records`). Returns a list of
    ``(latency, yaw offset, TruthScore, longest static run [s])`` (:func:`longest_static_run`): how
    much the figures depend on what no recording gets exactly right (a driver's stamp, a mounting
    estimated by registration)."""
    config = config or load_leader_follower_config()
    runs = []
    truth_rows = None
    for latency in latencies:
        records, _, frame = read_scan_bag(bag, scan_topic, pose_topic, latency)
        if truth_rows is None:
            truth_rows = read_truth_topics(bag, truth_topics, frame)
        truths = [TruthTrack(topic, rows[:, 0] + latency, rows[:, 1:3]) for topic, rows in truth_rows]
        if reverse:
            records, truths = reversed_records(records, truths)
        for dyaw in yaw_offsets:
            mount = (laser_offset[0], laser_offset[1], laser_offset[2] + dyaw)
            runs.append((latency, dyaw) + _scored_replay(records, truths, mount, config))
    return runs


def longest_static_run(score, stamps):
    """The longest time [s] from a scan locked on static structure (``score.rows``) to the last of
    the static locks that follow it with no lock on anything else in between (scans without a lock
    do not break it): how long the tracker sat on a wall or a box at a stretch."""
    longest, first, last = 0.0, None, None
    for stamp, (target, _, static, _) in zip(stamps, score.rows):
        if static:
            first = stamp if first is None else first
            last = stamp
            longest = max(longest, last - first)
        elif target is not None:
            first = None
    return longest


def replay(bag, scan_topic, pose_topic, output, laser_offset=None, config_file=None, profile=None,
           scan_latency=0.0, truth_topics=()):
    """Replay ``bag`` into ``output`` (a path); returns a summary dict (scans, locked, tracks, frame,
    laser offset; with ``truth_topics`` also ``truth``: the :class:`.evaluate.leader_truth.TruthScore`)."""
    config = load_leader_follower_config(config_file, profile=profile)
    auto = scan_latency == AUTO
    records, mount, frame = read_scan_bag(bag, scan_topic, pose_topic, 0.0 if auto else scan_latency)
    if laser_offset is None:
        if mount is None:
            raise DetectionInputError('%s: /tf_static has no transform from the pose frame to the scan frame; '
                                      'pass --laser-offset X,Y,YAW' % (bag,))
        laser_offset = mount
    latency_estimate = None
    if auto:
        latency_estimate = estimate_scan_latency(records, laser_offset, config.scan_timing)
        scan_latency = 0.0 if latency_estimate is None else latency_estimate.chosen
        if scan_latency:
            records, _, _ = read_scan_bag(bag, scan_topic, pose_topic, scan_latency)
    truths = [TruthTrack(topic, rows[:, 0] + scan_latency, rows[:, 1:3])
              for topic, rows in read_truth_topics(bag, truth_topics, frame)] if truth_topics else []
    tracker = LeaderTracker(config, laser_mount=laser_offset)
    estimates = [tracker.update(*record.tracker_args()) for record in records]
    score = score_records(records, estimates, laser_offset, truths, config) if truths else None
    locked, tracks = 0, set()
    with open(output, 'w', newline='', encoding='utf-8') as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_HEADER + (TRUTH_HEADER if score else ()))
        for i, estimate in enumerate(estimates):
            row = estimate_row(estimate)
            if score:
                target, distance, static, _ = score.rows[i]
                row += ['' if target is None else ('other' if target == OTHER else target), _fmt(distance),
                        '' if static is None else str(int(static))]
            writer.writerow(row)
            if estimate.state == LeaderState.TRACKING and estimate.detected:
                locked += 1
            if estimate.track_id:
                tracks.add(estimate.track_id)
    return {'scans': len(records), 'locked': locked, 'tracks': len(tracks), 'frame': frame,
            'laser_offset': tuple(laser_offset), 'truth': score, 'scan_latency': scan_latency,
            'latency_estimate': latency_estimate}


def parse_latency(text):
    """``--scan-latency``: a finite number of seconds, or ``auto`` (:data:`AUTO`)."""
    if text.strip().lower() == AUTO:
        return AUTO
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise DetectionInputError("--scan-latency must be a finite number of seconds or 'auto', got %r" % text)
    return value


def latency_line(estimate):
    """One line saying what ``--scan-latency auto`` found (:class:`.perception.scan_timing.ScanLatencyEstimate`)."""
    if estimate is None:
        return 'scan latency: the robot never moved or turned between two scans, stamps kept (0 s)'
    verdict = ('used' if estimate.significant else 'not significant (needs z >= min_z over >= min_blocks '
               'blocks), stamps kept (0 s)')
    return ('scan latency: %.3f s estimated from the static scene (z %.1f over %d blocks of %d scan pairs%s), %s'
            % (estimate.latency, estimate.z, estimate.blocks, estimate.pairs,
               '; at the edge of the candidates' if estimate.at_edge else '', verdict))


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog='python -m robust_tracker.bags.leader_replay',
        description='Replay a bag\'s laser scans through the leader tracker and write one CSV row per scan '
                    '(stamp,state,track_id,x,y,vx,vy,width,length in the pose topic\'s frame).')
    parser.add_argument('--bag', required=True, help='rosbag2 folder, .mcap, .db3 or ROS 1 .bag')
    parser.add_argument('--scan-topic', default='/scan', help='sensor_msgs/LaserScan topic (default /scan)')
    parser.add_argument('--pose-topic', default='/odom',
                        help='nav_msgs/Odometry or geometry_msgs/PoseStamped topic (default /odom)')
    parser.add_argument('--laser-offset', metavar='X,Y,YAW',
                        help='laser pose in the robot base frame [m, m, rad]; default: from /tf_static')
    parser.add_argument('--config', help='leader_follower YAML (default: the packaged config/leader_follower.yaml)')
    parser.add_argument('--profile', help="a profile of the config's profiles: section (e.g. 'person')")
    parser.add_argument('--scan-latency', default='0',
                        help="s the scan stamps lag the measurement (pose looked up at stamp - latency), or "
                             "'auto': estimated from the recording's static scene (scan_timing: section of the "
                             "config), the value for the leader_follower node's scan_latency parameter")
    parser.add_argument('--output', required=True, help='CSV file to write')
    parser.add_argument('--truth-topic', action='append', default=[], metavar='TOPIC',
                        help='ground-truth pose topic of a vehicle that may be the leader (PoseStamped or Odometry '
                             "in the pose topic's frame); repeat for each; scores the replay against them")
    parser.add_argument('--json', action='store_true',
                        help='print the ground-truth figures as one JSON object (needs --truth-topic)')
    args = parser.parse_args(argv)
    try:
        if args.json and not args.truth_topic:
            raise DetectionInputError('--json prints the ground-truth figures: give at least one --truth-topic')
        latency = parse_latency(args.scan_latency)
        offset = None if args.laser_offset is None else parse_offset(args.laser_offset)
        summary = replay(args.bag, args.scan_topic, args.pose_topic, args.output, offset, args.config,
                         args.profile, latency, tuple(args.truth_topic))
    except (DetectionInputError, ConfigError, OSError) as error:
        print('leader_replay: error: %s' % (str(error).splitlines()[0] if str(error) else error), file=sys.stderr)
        return 2
    if latency == AUTO:
        print('leader_replay: %s' % latency_line(summary['latency_estimate']), file=sys.stderr)
    score = summary['truth']
    if score is not None:
        if args.json:
            print(json.dumps(dict(score.summary(), bag=args.bag, truth_topics=args.truth_topic,
                                  scan_latency_s=summary['scan_latency'])))
        else:
            print('leader_replay: %s' % score.line())
    print('leader_replay: %d scans, %d locked (%.3f), %d track(s), frame %r, laser offset (%.3f, %.3f, %.3f) -> %s'
          % (summary['scans'], summary['locked'], summary['locked'] / max(summary['scans'], 1), summary['tracks'],
             summary['frame'], *summary['laser_offset'], args.output), file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
