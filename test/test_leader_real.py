"""The leader tracker on real lidar recordings with motion-capture ground truth (issue 20):
../shared/data/leader_real (SOURCE.md: what each holds, the laser mounts, the licences), replayed
through ``leader_replay --truth-topic`` with the shipped defaults. Skipped when the data is absent.

The filing-time tracker (before free-space evidence) locked walls and boxes on these recordings:
on datmo_two_robots 131 of its 242 locks on something else sat on static structure, from scan 106
(9.83 s: robot_1 nearly invisible beside the central box) for 68 scans, and at scan 371 (31.45 s)
it acquired the right-hand box as a mover. The regression tests below pin those scans.
"""
import csv
import json
import os

import numpy as np
import pytest

from robust_tracker.bags.leader_replay import main

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                    'shared', 'data', 'leader_real')
# the laser mountings SOURCE.md gives (estimated by registering the static scene; not in the bags)
BAGS = {
    'datmo_two_robots': ('-0.104,0.047,-0.100', ['/ground_truth/robot_1', '/ground_truth/robot_2']),
    'datmo_intersection': ('-0.157,0.038,0.003', ['/ground_truth/red_car']),
    'leg_tracker_people_demo': ('0,0,0', []),
}
_RUNS = {}


def laser_mount(name):
    """The laser mounting (x, y, yaw) of recording ``name`` (BAGS)."""
    return tuple(float(v) for v in BAGS[name][0].split(','))


def replay(name, tmp_path_factory):
    """(figures printed by --json or None without truth, CSV rows) of one recording, once per session."""
    path = os.path.join(DATA, name)
    if not os.path.isdir(path):
        pytest.skip('real recording %s not present' % path)
    if name not in _RUNS:
        offset, truths = BAGS[name]
        out = tmp_path_factory.mktemp(name) / 'estimates.csv'
        args = ['--bag', path, '--laser-offset=' + offset, '--output', str(out)]
        for topic in truths:
            args += ['--truth-topic', topic]
        import contextlib
        import io
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            assert main(args + (['--json'] if truths else [])) == 0
        figures = json.loads(printed.getvalue()) if truths else None
        with open(out, newline='', encoding='utf-8') as handle:
            rows = list(csv.DictReader(handle))
        _RUNS[name] = (figures, rows)
    return _RUNS[name]


@pytest.mark.parametrize('name', ['datmo_two_robots', 'datmo_intersection'])
def test_never_a_wall_never_a_box(name, tmp_path_factory):
    figures, _ = replay(name, tmp_path_factory)
    assert figures['locked_on_static'] == 0, figures


@pytest.mark.parametrize('name', ['datmo_two_robots', 'datmo_intersection'])
def test_a_vehicle_moving_in_the_gate_is_acquired_within_a_second_and_held(name, tmp_path_factory):
    figures, _ = replay(name, tmp_path_factory)
    assert figures['time_to_acquire_s'] is not None and figures['time_to_acquire_s'] <= 1.0, figures
    assert figures['held'] >= 0.90, figures


def test_the_locked_error_on_two_robots(tmp_path_factory):
    figures, _ = replay('datmo_two_robots', tmp_path_factory)
    # measured 64 mm: the 1:10 cars return 2-7 points at 1-3 m on a 1-degree RPLIDAR, most of its
    # beams dropouts. It was 66 mm with the rectangle's heading stuck where robot_1 turned 90 deg at
    # acquisition (test_the_leaders_heading_follows_robot_1_through_its_turns)
    assert figures['mean_error_m'] <= 0.066, figures


@pytest.mark.xfail(strict=True, reason='mean locked error 64 mm against the 60 mm target: at the laser\'s height '
                   'robot_1\'s back face lies 0.09-0.10 m behind its mocap origin and its learnt length is 0.25-0.27 m, '
                   'so a view from behind places it 3-5 cm ahead; views of 2-4 returns between dropouts leave its '
                   'centre across to the filter (docs/leader_following.md)')
def test_the_mean_locked_error_target_on_two_robots(tmp_path_factory):
    figures, _ = replay('datmo_two_robots', tmp_path_factory)
    assert figures['mean_error_m'] <= 0.06, figures


@pytest.mark.xfail(strict=True, reason='p95 121 mm against the 120 mm target: the largest errors (0.10-0.15 m, '
                   'across the car) are views of 2-4 returns between dropouts while the car is not judged rigid, its '
                   'widths spread by partial views (IQR up to 0.13 m against shape.rigid_spread 0.05 m)')
def test_the_p95_locked_error_target_on_two_robots(tmp_path_factory):
    figures, _ = replay('datmo_two_robots', tmp_path_factory)
    assert figures['p95_error_m'] <= 0.12, figures


@pytest.mark.xfail(strict=True, reason='the red car\'s mocap origin lies near its rear: 62 mm along its heading '
                   'on average, and 0.28 m while only its front is seen at acquisition (mean 94 mm, p95 274 mm)')
def test_the_locked_error_target_on_intersection(tmp_path_factory):
    figures, _ = replay('datmo_intersection', tmp_path_factory)
    assert figures['mean_error_m'] <= 0.06 and figures['p95_error_m'] <= 0.12, figures


def test_the_leaders_heading_follows_robot_1_through_its_turns():
    """The rectangle's heading is steered by faces within shape.max_turn of it. robot_1 turned 90 deg
    while it was being acquired, so every face was then more than max_turn off and rejected: the
    heading stayed at -18 deg while the car drove round (median 26 deg off its direction of motion
    over scans 50-130, within 30 deg on 53 % of them). Restarted from the face nearest the direction
    of motion once that lies more than max_turn away, it follows the car: median 4 deg, 78 %."""
    import math
    from robust_tracker.bags.scan_replay import read_scan_bag, read_truth_topics
    from robust_tracker.perception.config import load_leader_follower_config
    from robust_tracker.perception.leader_tracker import LeaderState, LeaderTracker
    bag = os.path.join(DATA, 'datmo_two_robots')
    if not os.path.isdir(bag):
        pytest.skip('real recording %s not present' % bag)
    records, _, frame = read_scan_bag(bag, '/scan', '/odom', 0.0)
    (_, truth), = read_truth_topics(bag, ['/ground_truth/robot_1'], frame)
    tracker = LeaderTracker(load_leader_follower_config(), laser_mount=laser_mount('datmo_two_robots'))
    off = []
    for i, record in enumerate(records):
        estimate = tracker.update(*record.tracker_args())
        if 50 <= i < 130 and estimate.state == LeaderState.TRACKING and estimate.detected:
            t = record.stamp
            dx = np.interp(t + 0.1, truth[:, 0], truth[:, 1]) - np.interp(t - 0.1, truth[:, 0], truth[:, 1])
            dy = np.interp(t + 0.1, truth[:, 0], truth[:, 2]) - np.interp(t - 0.1, truth[:, 0], truth[:, 2])
            off.append(abs(math.remainder(tracker._shape.heading - math.atan2(dy, dx), math.pi)))
    off = np.degrees(off)
    assert len(off) >= 60
    assert np.median(off) <= 10.0, np.median(off)
    assert np.mean(off <= 30.0) >= 0.7, np.mean(off <= 30.0)


def test_the_crossing_car_is_never_lost_to_something_else(tmp_path_factory):
    figures, _ = replay('datmo_intersection', tmp_path_factory)
    assert figures['locked_elsewhere'] == 0 and figures['tracks'] == 1, figures


def test_robot_1_vanishing_beside_the_central_box_keeps_its_track(tmp_path_factory):
    """Scan 104 (9.67 s): robot_1, seen moving at 0.6 m/s, returns nothing (its dark body) beside the
    central box; at scan 106 a return 0.72 m sideways of its path, no object's yet, takes the gate.
    The filing-time tracker sat on the box for 68 scans; the track then moved onto it and was lost
    only after tracker.switch_demote_time (13 scans elsewhere, 11 of them on static structure with
    the scan timing 40 ms off). Now a return that a stopped single-body leader cannot reach is no
    candidate until it is seen moving: the track stays OCCLUDED and re-finds robot_1 at scan 108."""
    _, rows = replay('datmo_two_robots', tmp_path_factory)
    assert not [i for i, r in enumerate(rows) if r['truth'] == 'other']
    assert {rows[i]['track_id'] for i in range(100, 130)} == {rows[100]['track_id']} != {'0'}
    assert all(rows[i]['state'] == 'OCCLUDED' for i in range(104, 108)), [rows[i]['state'] for i in range(104, 108)]
    assert all(rows[i]['truth'] == '/ground_truth/robot_1' for i in range(108, 126))


def test_no_static_structure_is_acquired(tmp_path_factory):
    """Every acquisition is of a vehicle: at scan 371 (31.45 s) the filing-time tracker acquired the
    right-hand box, whose visible centre moved as the robot drove past it."""
    _, rows = replay('datmo_two_robots', tmp_path_factory)
    starts = [i for i in range(1, len(rows)) if rows[i]['track_id'] not in ('0', rows[i - 1]['track_id'])]
    assert starts
    for i in starts:
        assert rows[i]['truth'].startswith('/ground_truth/'), (i, rows[i])


# the scan timing (s) and laser yaw (rad) errors of bench/bench_detection.py's perturbed replays
PERTURBED_LATENCIES = (-0.08, -0.04, 0.0, 0.04, 0.08)
PERTURBED_YAWS = (-0.03, 0.0, 0.03)


def perturbed(name, latencies=PERTURBED_LATENCIES, yaws=PERTURBED_YAWS, reverse=False):
    from robust_tracker.bags.leader_replay import perturbed_runs
    path = os.path.join(DATA, name)
    if not os.path.isdir(path):
        pytest.skip('real recording %s not present' % path)
    return perturbed_runs(path, laser_mount(name), BAGS[name][1], latencies, yaws, reverse=reverse)


def test_a_track_that_slid_onto_static_structure_while_occluded_is_not_held_there():
    """two_robots with the pose taken 40 ms before each scan stamp and the laser yaw 0.03 rad off:
    robot_1 is hidden at scan 104 (9.67 s); its object, seen moving for 5 s, is associated with the
    central box's newly seen face at scan 107. Before: the leader took that measurement without the
    static-structure test (its object had once moved) and sat on the box for 48 scans, holding 0.255.
    Now a measurement is exempt only while its object was the leader's in the last scan."""
    [(_, _, score, _)] = perturbed('datmo_two_robots', (-0.04,), (0.03,))
    assert score.static_locks == 0 and score.held >= 0.9, score.summary()


def test_the_recording_at_its_measured_scan_latency_never_locks_the_box():
    """two_robots with the pose taken 40 ms before each scan stamp (what leader_replay --scan-latency
    auto measures, -0.039 s): robot_1 vanishes at scan 104 and the track jumped onto the central box
    at scan 106, 11 scans of static structure (108-118) before the switch demotion. Now it waits for
    robot_1 (see test_robot_1_vanishing_beside_the_central_box_keeps_its_track)."""
    [(_, _, score, _)] = perturbed('datmo_two_robots', (-0.04,), (0.0,))
    assert score.static_locks == 0 and score.locked_elsewhere == 0 and score.held >= 0.95, score.summary()


@pytest.mark.parametrize('name', ['datmo_two_robots', 'datmo_intersection'])
def test_perturbed_timing_and_mounting_never_hold_static_structure_past_the_switch_demotion(name):
    """Over +-80 ms of scan timing and +-0.03 rad of laser yaw (15 runs): no stretch of locks on
    static structure outlasts tracker.switch_demote_time, and two_robots holds its targets in every
    run (measured: static locks in 1 run, 3 scans, 0.09 s; held >= 0.903)."""
    from robust_tracker.perception.config import load_leader_follower_config
    bound = load_leader_follower_config().tracker.switch_demote_time
    runs = perturbed(name)
    assert max(run[3] for run in runs) <= bound, [(lat, yaw, run) for lat, yaw, _, run in runs if run]
    if name == 'datmo_two_robots':
        assert min(score.held for _, _, score, _ in runs) >= 0.9, [(lat, yaw, s.held) for lat, yaw, s, _ in runs]


def dropouts(name, shares, seeds, reverse=False):
    from robust_tracker.bags.leader_replay import dropout_runs
    path = os.path.join(DATA, name)
    if not os.path.isdir(path):
        pytest.skip('real recording %s not present' % path)
    return dropout_runs(path, laser_mount(name), BAGS[name][1], shares, seeds, reverse=reverse)


def test_robot_1_lost_in_more_dropouts_hands_its_object_to_no_box_face():
    """two_robots with another 30 % of the returns lost (seed 1): robot_1 returns nothing from scan
    103 to 105. At scan 106 the object association handed its object, seen moving, to the central
    box's face coming into view 0.68 m away, and the track sat on the box until scan 142 (34 scans on
    static structure): the stopped-leader reach test exempted the object under the track, and any
    object once seen moving, even across the scans it was not seen in. Now those exemptions hold
    only for an object seen in the last scan; the track waits and re-finds robot_1 at scan 108."""
    [(_, _, score, _)] = dropouts('datmo_two_robots', (0.3,), (1,))
    rows = score.rows[100:150]
    assert not any(row[2] for row in rows), [k + 100 for k, row in enumerate(rows) if row[2]]
    assert score.rows[108][0] == '/ground_truth/robot_1', score.rows[108]


def test_robot_1_broken_up_by_dropouts_is_still_kept_off_box_faces():
    """two_robots with another 30 % lost (seed 1), and 45 % played backwards (seed 0): robot_1,
    split by dropouts into two clusters in more than shape.rigid_multi of its scans, no longer
    counted as a single body, so the stopped-leader reach test was off and the track slid onto a box
    face (scans 284-296; 251-263 backwards, held 0.59). A group that only beams without a return
    separate no longer counts against a single body (LeaderView.seen_apart)."""
    for reverse, share, seed, scans in ((False, 0.3, 1, range(280, 300)), (True, 0.45, 0, range(245, 270))):
        [(_, _, score, _)] = dropouts('datmo_two_robots', (share,), (seed,), reverse)
        assert not any(score.rows[k][2] for k in scans), [k for k in scans if score.rows[k][2]]
        assert score.held >= 0.85, (reverse, score.held)


def test_the_object_under_an_occluded_track_is_not_handed_to_a_box_face():
    """two_robots with another 45 % lost (seed 1): robot_1 returns nothing from scan 102; at scan
    106 the reach test refused the central box's face 0.7 m off its path, but the association of
    the other objects gave it the object under the track, which was then "seen in the last scan",
    and the track took the face at scan 107 (35 scans on it, held 0.815). The object under the track
    is exempt from the reach test only when the track itself was measured in the last scan."""
    [(_, _, score, _)] = dropouts('datmo_two_robots', (0.45,), (1,))
    rows = score.rows[100:160]
    assert not any(row[2] for row in rows), [k + 100 for k, row in enumerate(rows) if row[2]]
    assert score.held >= 0.85, score.held


def test_a_box_face_coming_into_view_is_no_mover():
    """two_robots with another 45 % lost. Seed 2: robot_1 hidden beside the central box at scan 104,
    the track moved onto the box's face coming into view; the face's centroid drifted at 0.32 m/s
    along it (one end the box's corner, fixed; the other extending as more came into view), free
    space could not tell with so few returns, and the face was judged a mover: on static
    structure from scan 106 to 154, held 0.760. Seed 3: the same box acquired at the recording's
    start (scans 7-29). Now a fragment one of whose ends stays put is no mover
    (LeaderTracker._an_end_stays_put); what remains in seed 2 is the switch demotion's stretch
    (scans 106-117), in seed 3 scans 114-116."""
    runs = dropouts('datmo_two_robots', (0.45,), (2, 3))
    for _, seed, score, _ in runs:
        static = [k for k, row in enumerate(score.rows) if row[2]]
        assert not [k for k in static if k < 100 or k > 117], (seed, static)
        assert score.held >= 0.88, (seed, score.held)


@pytest.mark.parametrize('name', ['datmo_two_robots', 'datmo_intersection'])
def test_a_coarser_laser_locks_no_static_structure(name):
    """Each recording as a coarser laser would have seen it, forwards and played backwards: every
    second beam (2 degrees) or every second scan (6 Hz), both phases
    (leader_replay.coarser_runs): no scan on static structure, and the targets held in at least
    0.9 of the scans they are visible in (two_robots: 0.908-0.966)."""
    from robust_tracker.bags.leader_replay import coarser_runs
    path = os.path.join(DATA, name)
    if not os.path.isdir(path):
        pytest.skip('real recording %s not present' % path)
    variants = ((2, 1, 0), (2, 1, 1), (1, 2, 0), (1, 2, 1))
    for reverse in (False, True):
        runs = coarser_runs(path, laser_mount(name), BAGS[name][1], variants, reverse=reverse)
        for variant, _, score, _ in runs:
            assert score.static_locks == 0, (variant, reverse, score.static_locks)
            assert score.held >= 0.9, (variant, reverse, score.held)


def test_more_dropouts_lose_no_target_to_static_structure_at_15_percent():
    """Another 15 % of the returns lost (4 seeds; the RPLIDAR already loses 58-66 %): no scan on
    static structure forwards, at most 2 played backwards, and two_robots holds its targets in at
    least 0.9 of the scans they are visible in (bench/bench_detection.py prints the 30 and 45 %
    rows, where static locks remain: docs/leader_following.md)."""
    for reverse, most in ((False, 0), (True, 2)):
        runs = dropouts('datmo_two_robots', (0.15,), (0, 1, 2, 3), reverse)
        assert sum(score.static_locks for _, _, score, _ in runs) <= most, reverse
        assert min(score.held for _, _, score, _ in runs) >= 0.9, reverse
    runs = dropouts('datmo_intersection', (0.15,), (0, 1, 2, 3))
    assert all(score.static_locks == 0 for _, _, score, _ in runs)


@pytest.mark.parametrize('name', ['datmo_two_robots', 'datmo_intersection'])
def test_played_backwards_no_static_structure_is_held(name):
    """Each recording played backwards (every vehicle drives its path backwards through the same
    room: another recording of the scene), over the same 15 timing and yaw perturbations. Before:
    two_robots held static structure in 6 of them (88 scans, up to 1.3 s), intersection in 5."""
    runs = perturbed(name, reverse=True)
    assert all(score.static_locks == 0 for _, _, score, _ in runs), \
        [(lat, yaw, score.static_locks) for lat, yaw, score, _ in runs if score.static_locks]


@pytest.mark.parametrize('name', ['datmo_two_robots', 'datmo_intersection'])
def test_a_recording_mirrored_left_to_right_scores_the_same(name):
    """The recording reflected in the x axis (leader_replay.mirrored_records: poses, truths,
    beams and the laser mounting): the tracker has no preferred side (a beam-order or sign
    slip in segmentation, association or the outline would show), so every figure is the
    original's: two_robots 327 on the truth, 0 elsewhere, error 66 mm both ways (the counts
    exactly, errors and times within 1 mm and 1 ms; measured 0.07 mm on the mean error)."""
    from robust_tracker.bags.leader_replay import mirrored_records, score_records
    from robust_tracker.bags.scan_replay import read_scan_bag, read_truth_topics
    from robust_tracker.evaluate.leader_truth import TruthTrack
    from robust_tracker.perception.config import load_leader_follower_config
    from robust_tracker.perception.leader_tracker import LeaderTracker
    path = os.path.join(DATA, name)
    if not os.path.isdir(path):
        pytest.skip('real recording %s not present' % path)
    topics = BAGS[name][1]
    mount = laser_mount(name)
    config = load_leader_follower_config()
    records, _, frame = read_scan_bag(path, '/scan', '/odom')
    truths = [TruthTrack(topic, rows[:, 0], rows[:, 1:3])
              for topic, rows in read_truth_topics(path, topics, frame)]

    def figures(records, truths, mount):
        tracker = LeaderTracker(config, laser_mount=mount)
        estimates = [tracker.update(*record.tracker_args()) for record in records]
        return score_records(records, estimates, mount, truths, config).summary()
    original = figures(records, truths, mount)
    flipped = mirrored_records(records, truths, mount)
    # the scene is mirrored: every return and the robot reflected in the x axis
    from robust_tracker.evaluate.leader_truth import scan_points
    from robust_tracker.reference.frames import compose
    for k in (0, len(records) // 2):
        there, here = records[k], flipped[0][k]
        assert here.ego_pose[1] == -there.ego_pose[1] and here.ego_pose[2] == -there.ego_pose[2]
        seen = [scan_points(r.ranges, r.angle_min, r.angle_increment, r.range_min, r.range_max,
                            compose(r.ego_pose, m)) for r, m in ((there, mount), (here, flipped[2]))]
        assert len(seen[0]) > 100
        np.testing.assert_allclose(seen[1], seen[0][::-1] * [1.0, -1.0], atol=1e-9)
    mirrored = figures(*flipped)
    assert original['locked_on_truth'] > 0
    # every count the same; errors and times within 1 mm and 1 ms (reflected beams sum in the
    # other order: the floating point differs, measured 0.07 mm on the mean error)
    def same(a, b):
        if isinstance(a, dict):
            return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
        return a is b is None or (a is not None and b is not None and abs(a - b) <= 1e-3)
    assert same(original, mirrored), (original, mirrored)


def test_a_box_whose_visible_face_drifts_as_the_car_circles_it_is_not_acquired():
    """two_robots played backwards with the laser yaw 0.03 rad off: the central box's centroid
    drifts at 0.13 m/s as the ego car drives round it, too slowly for free space to confirm within
    the 2 s of scans remembered, and the fit alone passed it. Before: the box was acquired at 1.72 s
    and held for 15 s (held 0.623, robot_1 acquired after 14.4 s). Now such a slow drift is no motion."""
    [(_, _, score, _)] = perturbed('datmo_two_robots', (0.0,), (-0.03,), reverse=True)
    assert score.time_to_acquire <= 1.0 and score.held >= 0.9, score.summary()


@pytest.mark.parametrize('latency', [0.04, 0.08])
def test_a_track_held_on_a_drifting_box_face_is_demoted(latency):
    """two_robots played backwards, the pose 40 or 80 ms late and the laser yaw -0.03 rad. With 40 ms
    the face took the track for 15 s (176-184 scans on robot_1) before the acquisition's changes of
    the vehicle suite (docs/leader_following.md; taking out any one of them alone keeps it): 311.
    With 80 ms the central box's face, drifting at 0.16 m/s as the car circled it, was acquired as
    a mover and followed for 250 scans (35 on robot_1) until its drift was told for what the stamp
    error shows while the car turns (LeaderTracker._stamp_error_explains): 311."""
    [(_, _, score, _)] = perturbed('datmo_two_robots', (latency,), (-0.03,), reverse=True)
    assert score.locked_on_truth >= 250 and score.held >= 0.95, score.summary()


def test_people_walking_past_a_standing_lidar_keep_one_track(tmp_path_factory):
    _, rows = replay('leg_tracker_people_demo', tmp_path_factory)
    tracks = {r['track_id'] for r in rows} - {'0'}
    assert len(tracks) == 1
    locked = sum(1 for r in rows if r['state'] == 'TRACKING')
    assert locked >= 0.85 * len(rows), locked          # measured 1134 of 1265 (filing time: 1175)


def test_people_demo_never_locks_static_structure(tmp_path_factory):
    """Scored without truth (every lock is on 'something else'): none on returns that stay put and
    whose place no scan of the recording sees through."""
    from robust_tracker.bags.leader_replay import score_records
    from robust_tracker.bags.scan_replay import read_scan_bag
    from robust_tracker.perception.config import load_leader_follower_config
    from robust_tracker.perception.leader_tracker import LeaderTracker
    path = os.path.join(DATA, 'leg_tracker_people_demo')
    if not os.path.isdir(path):
        pytest.skip('real recording %s not present' % path)
    records, _, _ = read_scan_bag(path)
    config = load_leader_follower_config()
    tracker = LeaderTracker(config, laser_mount=(0.0, 0.0, 0.0))
    estimates = [tracker.update(*r.tracker_args()) for r in records]
    score = score_records(records, estimates, (0.0, 0.0, 0.0), [], config)
    assert score.locked_elsewhere > 1000 and score.static_locks == 0


def people_demo_backwards():
    """The people demo played backwards through the defaults: (records, estimates, score)."""
    from robust_tracker.bags.leader_replay import reversed_records, score_records
    from robust_tracker.bags.scan_replay import read_scan_bag
    from robust_tracker.perception.config import load_leader_follower_config
    from robust_tracker.perception.leader_tracker import LeaderTracker
    path = os.path.join(DATA, 'leg_tracker_people_demo')
    if not os.path.isdir(path):
        pytest.skip('real recording %s not present' % path)
    records, _ = reversed_records(read_scan_bag(path)[0], [])
    config = load_leader_follower_config()
    tracker = LeaderTracker(config, laser_mount=(0.0, 0.0, 0.0))
    estimates = [tracker.update(*r.tracker_args()) for r in records]
    return records, estimates, score_records(records, estimates, (0.0, 0.0, 0.0), [], config)


@pytest.mark.xfail(strict=True, reason='1 scan: played backwards, at 22.73 s a person walking near the wall is '
                   're-found for one scan between occlusions on a place the scorer counts as static; the 45 scans '
                   'on furniture from 121.4 s on are gone (test_people_demo_played_backwards_is_never_re_found_'
                   'on_furniture); docs/leader_following.md')
def test_people_demo_played_backwards_never_locks_static_structure():
    _, _, score = people_demo_backwards()
    assert score.locked_elsewhere > 900 and score.static_locks == 0, score.summary()


def test_people_demo_played_backwards_is_never_re_found_on_furniture():
    """Played backwards, at 121.3 s the person track, unseen for 2 s, was re-found 2 m away on a
    piece of furniture (an object that had been a person walking behind it, so "seen moving") and
    sat there for the 45 scans to the end. Its returns were static structure in four of the five
    scans before, and it slipped through in the fifth; an object seen on static structure within
    acquire_window is now not the leader's while it does not move."""
    records, estimates, score = people_demo_backwards()
    start = records[0].stamp
    late = [r.stamp - start for r, row in zip(records, score.rows) if row[2] and r.stamp - start >= 100.0]
    assert not late, late
    assert score.locked_elsewhere > 900 and score.static_locks <= 1, score.summary()


def drive_square_locks(path, scan_latency):
    """(times [s] of the scans locked within 0.3 m of a place that held returns in at least two
    scans of drive_square's first 3 s, locked scans) with the shipped defaults, the laser mount
    from the bag and the robot pose at ``stamp - scan_latency``."""
    import numpy as np
    from robust_tracker.reference.frames import compose
    from robust_tracker.bags.scan_replay import read_scan_bag
    from robust_tracker.evaluate.leader_truth import scan_points
    from robust_tracker.perception.config import load_leader_follower_config
    from robust_tracker.perception.leader_tracker import LeaderState, LeaderTracker

    records, mount, _ = read_scan_bag(path, scan_latency=scan_latency)
    tracker = LeaderTracker(load_leader_follower_config(), laser_mount=mount)
    estimates = [tracker.update(*record.tracker_args()) for record in records]
    start = records[0].stamp
    still = [r for r in records if r.stamp - start <= 3.0]
    assert np.ptp([r.ego_pose for r in still], axis=0).max() == 0.0     # it stood still then
    seen = {}
    for r in still:
        points = scan_points(r.ranges, r.angle_min, r.angle_increment, r.range_min, r.range_max,
                             compose(r.ego_pose, mount))
        for cell in set(map(tuple, np.floor(points / 0.1).astype(int))):
            seen[cell] = seen.get(cell, 0) + 1
    places = (np.array([cell for cell, scans in seen.items() if scans >= 2]) + 0.5) * 0.1
    locked = [(round(r.stamp - start, 1), e) for r, e in zip(records, estimates)
              if e.state == LeaderState.TRACKING and e.detected]
    on_them = [t for t, e in locked if np.hypot(*(places - np.asarray(e.position[:2])).T).min() <= 0.3]
    return on_them, len(locked)


@pytest.mark.xfail(strict=True, reason='with the pose at each scan stamp, 9 of its 185 scans are locked on '
                   'furniture (40 before a fragment one of whose ends stays put was no mover): the driver '
                   'stamps its scans ~0.29 s after they were taken (the static scene agrees best so), so while the Neato turns at 0.3 rad/s its surroundings appear to rotate, '
                   'and furniture 4 m away, half hidden by dropouts, passes the motion fit; '
                   'docs/leader_following.md')
def test_neato_drive_square_never_locks_what_stood_there_from_the_start(neato_bag):
    """drive_square (../shared/data/neato_comprobo24, no leader to follow): the Neato stands still
    for its first 3 s, then drives an open-loop square, turning on the spot. No lock (the shipped
    defaults, the laser mount from the bag, the pose at each scan stamp) may sit within 0.3 m of a
    place that held returns in at least two scans of those first 3 s: walls and furniture."""
    on_them, _ = drive_square_locks(neato_bag('drive_square'), 0.0)
    assert not on_them, '%d locked scans on them, at %s s' % (len(on_them), on_them)


def test_neato_drive_square_with_its_measured_scan_latency_barely_locks_furniture(neato_bag):
    """The same with the pose at ``stamp - L``, L measured from the recording's static scene
    (leader_replay --scan-latency auto): measured L = 0.29 s; 1 scan on those places and 11 locked
    in all, against 9 and 22 with the stamps as they are (40 and 58 before a fragment one of whose
    ends stays put was no mover: furniture half hidden by dropouts, its far end fixed)."""
    from robust_tracker.bags.scan_replay import read_scan_bag
    from robust_tracker.perception.config import load_leader_follower_config
    from robust_tracker.perception.scan_timing import estimate_scan_latency
    path = neato_bag('drive_square')
    records, mount, _ = read_scan_bag(path)
    estimate = estimate_scan_latency(records, mount, load_leader_follower_config().scan_timing)
    assert estimate.significant and 0.2 <= estimate.chosen <= 0.35, estimate
    on_them, locked = drive_square_locks(path, estimate.chosen)
    before, locked_before = drive_square_locks(path, 0.0)
    assert len(on_them) <= 5 and len(on_them) < len(before) / 5, (on_them, before)
    assert 2 * locked <= locked_before, (locked, locked_before)


@pytest.mark.parametrize('name, low, high', [('drive_square', 0.2, 0.35), ('person_follower', 0.15, 0.3),
                                             ('datmo_two_robots', -0.08, -0.01), ('datmo_intersection', None, None)])
def test_each_recordings_scan_latency_is_measured_or_left_alone(name, low, high, neato_bag):
    """The Neato driver stamps late (0.29 and 0.24 s measured on its two bags); the datmo motion
    capture leads the lidar by ~40 ms on two_robots; intersection (6 s, driving straight: no
    change of turn rate to tell by) is not significant, so its stamps are kept."""
    from robust_tracker.bags.scan_replay import read_scan_bag
    from robust_tracker.perception.config import load_leader_follower_config
    from robust_tracker.perception.scan_timing import estimate_scan_latency
    if name.startswith('datmo'):
        path = os.path.join(DATA, name)
        if not os.path.isdir(path):
            pytest.skip('real recording %s not present' % path)
        mount = tuple(float(v) for v in BAGS[name][0].split(','))
        records, _, _ = read_scan_bag(path)
    else:
        records, mount, _ = read_scan_bag(neato_bag(name))
    estimate = estimate_scan_latency(records, mount, load_leader_follower_config().scan_timing)
    if low is None:
        assert not estimate.significant and estimate.chosen == 0.0, estimate
    else:
        assert estimate.significant and low <= estimate.chosen <= high, estimate
