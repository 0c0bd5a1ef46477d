"""The ground-truth scorer (robust_tracker.evaluate.leader_truth, ``leader_replay --truth-topic``):
its figures on a scene whose answer is known, and its bad-input handling. Bags written here; the
real recordings are scored in test/test_leader_real.py."""
import json
import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from robust_tracker.bags.leader_replay import main
from robust_tracker.evaluate.leader_truth import OTHER, TruthTrack, scan_points, score_leader
from robust_tracker.perception.config import load_leader_follower_config
from robust_tracker.perception.leader_tracker import LeaderState
from robust_tracker.sim.laser import load_laser_config
from test_leader_replay import PERIOD, START_NS, _header, _msg, _pose, leader_at, read_csv, scene_messages, \
    write_ros2

GATE = load_leader_follower_config().gate
_LASER = load_laser_config()
MOUNT = '--laser-offset=%r,%r,%r' % (_LASER.mount_x, _LASER.mount_y, _LASER.mount_yaw)   # PoseStamped: no child frame


def estimate(state, position=None, detected=True, track_id=1):
    return SimpleNamespace(state=state, position=position, detected=detected, track_id=track_id)


def circle(centre, radius=0.2, n=12):
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


def test_the_scorer_counts_locks_on_the_truth_elsewhere_and_on_static_structure():
    """A target walks away from a standing robot (0.2 m/s, within the gate); the tracker locks it, slides onto a box beside its
    path for 4 s, then another track takes the target again."""
    stamps = np.arange(0.0, 12.0, 0.1)
    n = stamps.shape[0]
    target = TruthTrack("/ground_truth/a", stamps, np.column_stack([1.0 + 0.2 * stamps, np.zeros(n)]))
    box = (2.5, 1.0)
    estimates, points = [], []
    for i, t in enumerate(stamps):
        x = 1.0 + 0.2 * t
        pts = [circle((x, 0.0)), circle(box, 0.15)]
        points.append(np.vstack(pts))
        if t < 1.0:
            estimates.append(estimate(LeaderState.SEARCHING, detected=False, track_id=0))
        elif t < 4.0:
            estimates.append(estimate(LeaderState.TRACKING, (x + 0.02, 0.01)))           # 2.2 cm off
        elif t < 8.0:
            estimates.append(estimate(LeaderState.TRACKING, box))                         # on the box
        elif t < 8.5:
            estimates.append(estimate(LeaderState.OCCLUDED, (x, 0.0), detected=False))
        else:
            estimates.append(estimate(LeaderState.TRACKING, (x - 0.05, 0.0), track_id=2))  # 5 cm off
    score = score_leader(stamps, np.zeros((n, 3)), estimates, points, [target], GATE, 2)
    assert score.locked_on_truth == 30 + 35
    assert score.locked_elsewhere == 40
    assert score.static_locks == 40              # the box stays put for the whole 12 s
    assert score.id_switches == 1                # track 1: the target, then the box
    assert score.tracks == 2
    assert score.time_to_acquire == pytest.approx(1.0)   # the target moves in the gate from t = 0
    assert score.mean_error == pytest.approx((30 * math.hypot(0.02, 0.01) + 35 * 0.05) / 65)
    assert score.max_error == pytest.approx(0.05)
    # eligible: every scan from the first lock on (the target is always visible in the gate)
    assert score.eligible == n - 10 and score.held == pytest.approx(65 / (n - 10))
    rows = score.rows
    assert rows[50][0] == OTHER and rows[50][2] is True and rows[20][0] == '/ground_truth/a'
    assert rows[0][0] is None and rows[0][3] is True
    summary = score.summary()
    assert summary['locked_on_static'] == 40 and summary['per_target']['/ground_truth/a']['locked'] == 65
    json.dumps(summary)


def test_a_mover_that_stops_is_not_static_structure_when_the_place_was_seen_through():
    """A person walks in and stands 5 s where the beams saw through before: not structure."""
    stamps = np.arange(0.0, 8.0, 0.1)
    n = stamps.shape[0]
    stand = (3.0, 0.0)
    estimates, points, scans = [], [], []
    for t in stamps:
        person = (min(1.0 + 0.5 * t, stand[0]), 0.0) if t >= 0.5 else None
        pts = [circle(person, 0.1)] if person else []
        points.append(np.vstack(pts) if pts else np.zeros((0, 2)))
        # the sensor at the origin, a wall 5 m ahead; the beams towards the person end on it
        ranges = np.full(181, 5.0)
        if person:
            ranges[85:96] = person[0] - 0.1
        scans.append(((0.0, 0.0, 0.0), ranges, -math.pi / 2, math.pi / 180, 0.1, 8.0))
        estimates.append(estimate(LeaderState.TRACKING, person) if person else
                         estimate(LeaderState.SEARCHING, detected=False, track_id=0))
    score = score_leader(stamps, np.zeros((n, 3)), estimates, points, [], GATE, 2, scans)
    assert score.locked_elsewhere == n - 5 and score.static_locks == 0
    # without the scans (nothing to tell it by) a return that stays put 3 s is static structure
    assert score_leader(stamps, np.zeros((n, 3)), estimates, points, [], GATE, 2).static_locks > 0


def truth_messages(frame='map', kind='pose', empty=False):
    """PoseStamped (or Odometry) ground truth of the leader of test_leader_replay's scene."""
    msgs = []
    for k in range(0 if empty else 2 * 80 + 2):
        t = (k - 1) * PERIOD / 2
        ns = START_NS + int(round(t * 1e9))
        x, y, yaw = leader_at(t)
        if kind == 'pose':
            msgs.append((ns, _msg('geometry_msgs/msg/PoseStamped')(header=_header(ns, frame), pose=_pose(x, y, yaw))))
        else:
            from test_leader_replay import odometry
            msg = odometry(ns, x, y, yaw)
            msg.header.frame_id = frame
            msgs.append((ns, msg))
    return msgs


def scored_bag(tmp_path, truth):
    topics, _ = scene_messages('pose')          # PoseStamped poses in 'map'
    topics = topics + [(name, msgtype, msgs) for name, msgtype, msgs in truth]
    bag = tmp_path / 'scene'
    write_ros2(bag, topics)
    return str(bag)


def test_leader_replay_scores_against_a_truth_topic(tmp_path, capsys):
    bag = scored_bag(tmp_path, [('/ground_truth/leader', 'geometry_msgs/msg/PoseStamped', truth_messages())])
    out = tmp_path / 'est.csv'
    assert main(['--bag', bag, '--pose-topic', '/robot_pose', MOUNT, '--output', str(out),
                 '--truth-topic', '/ground_truth/leader']) == 0
    printed = capsys.readouterr().out
    assert 'locked on the truth' in printed and '0 on static structure' in printed
    header, rows = read_csv(out)
    assert header[-3:] == ['truth', 'truth_distance', 'static']
    locked = [r for r in rows if r[1] == 'TRACKING' and r[-3]]
    assert locked and all(r[-3] == '/ground_truth/leader' and float(r[-2]) < 0.1 for r in locked)
    assert main(['--bag', bag, '--pose-topic', '/robot_pose', MOUNT, '--output', str(out),
                 '--truth-topic', '/ground_truth/leader', '--json']) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures['locked_on_truth'] == len(locked) and figures['locked_on_static'] == 0
    assert figures['locked_elsewhere'] == 0 and figures['mean_error_m'] < 0.05
    assert figures['time_to_acquire_s'] <= 1.0 and figures['held'] >= 0.9
    assert figures['truth_topics'] == ['/ground_truth/leader']


@pytest.mark.parametrize('truth, args, reason', [
    ([], ['--truth-topic', '/ground_truth/none'], 'no truth topic /ground_truth/none'),
    ([('/ground_truth/leader', 'geometry_msgs/msg/PoseStamped', truth_messages(empty=True))],
     ['--truth-topic', '/ground_truth/leader'], 'no messages on truth topic /ground_truth/leader'),
    ([], ['--truth-topic', '/scan'], 'a truth topic must be'),
    ([('/ground_truth/leader', 'geometry_msgs/msg/PoseStamped', truth_messages(frame='odom'))],
     ['--truth-topic', '/ground_truth/leader'], "in frame 'odom'"),
    ([], ['--json'], 'give at least one --truth-topic'),
])
def test_bad_truth_input_is_a_one_line_error(tmp_path, truth, args, reason):
    bag = scored_bag(tmp_path, truth)
    result = subprocess.run([sys.executable, '-m', 'robust_tracker.bags.leader_replay', '--bag', bag,
                             '--pose-topic', '/robot_pose', MOUNT, '--output', str(tmp_path / 'x.csv'), *args],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('leader_replay: error: ') and reason in lines[0], lines


def test_an_odometry_truth_topic_is_read_too(tmp_path, capsys):
    bag = scored_bag(tmp_path, [('/ground_truth/leader', 'nav_msgs/msg/Odometry', truth_messages(kind='odom'))])
    assert main(['--bag', bag, '--pose-topic', '/robot_pose', MOUNT, '--output', str(tmp_path / 'e.csv'),
                 '--truth-topic', '/ground_truth/leader', '--json']) == 0
    assert json.loads(capsys.readouterr().out)['locked_on_truth'] > 0


def test_scan_points_are_the_valid_returns_in_the_pose_frame():
    r = np.array([1.0, np.inf, 2.0, np.nan, 0.01])
    pts = scan_points(r, 0.0, math.pi / 2, 0.1, 8.0, (1.0, 2.0, math.pi / 2))
    assert pts == pytest.approx(np.array([[1.0, 3.0], [1.0, 0.0]]))
