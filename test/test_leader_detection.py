"""Leader detection, tracking and breadcrumb reference (robust_tracker.perception).

Synthetic scenes come from robust_tracker.sim.laser (the packaged SICK-like laser with its range noise);
the real-data test replays the Neato person-following bag.
"""
import math

import numpy as np
import pytest

from robust_tracker.config import ConfigError
from robust_tracker.sim.laser import load_laser_config, simulate_scan
from robust_tracker.bags.scan_replay import person_lock_share, replay_bag
from robust_tracker.perception.config import DetectionInputError, load_leader_follower_config
from robust_tracker.perception.follow_reference import BreadcrumbReference
from robust_tracker.perception.leader_tracker import LeaderState, LeaderTracker, _Object
from robust_tracker.perception.segmentation import segment_scan

DT = 0.1   # s, scan period of the packaged laser (10 Hz)


@pytest.fixture(scope='module')
def config():
    return load_leader_follower_config()


@pytest.fixture(scope='module')
def laser():
    return load_laser_config()


def circle_leader(t, centre=(2.5, 0.0), radius=1.0, speed=0.4):
    """Leader pose on a circle in front of a follower at the origin (counter-clockwise)."""
    a = speed / radius * t
    return centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), a + math.pi / 2


def run(config, laser, duration, leader, ego=lambda t: (0.0, 0.0, 0.0), visible=lambda t: True,
        segments=(), extra_boxes=lambda t: (), circles=lambda t: (), seed=1):
    """Scan a scene every DT and feed the tracker; returns [(t, true leader pose, estimate)]."""
    rng = np.random.default_rng(seed)
    tracker = LeaderTracker(config, laser_mount=laser.mount)
    out = []
    for k in range(int(round(duration / DT))):
        t = k * DT
        pose = leader(t)
        boxes = list(extra_boxes(t))
        if visible(t):
            boxes.append((pose[0], pose[1], pose[2], config.leader_length, config.leader_width))
        robot = ego(t)
        ranges = simulate_scan(laser.sensor_pose(robot), laser, boxes=boxes, segments=segments,
                               circles=list(circles(t)), rng=rng)
        out.append((t, pose, tracker.update(t, robot, ranges, laser.angle_min, laser.angle_increment,
                                            laser.range_min, laser.range_max, laser.angle_max)))
    return out


def errors(history):
    return np.array([math.hypot(e.position[0] - p[0], e.position[1] - p[1])
                     for _, p, e in history if e.state == LeaderState.TRACKING])


# ---------------------------------------------------------------------------------------------
# Segmentation
# ---------------------------------------------------------------------------------------------

def test_segmentation_splits_objects_and_ignores_invalid_readings():
    inc = math.radians(1.0)
    ranges = np.full(181, np.inf)
    ranges[80:91] = 2.0                         # object A: 11 beams at 2 m around -10..0 deg
    ranges[85] = np.nan                         # a dropout inside A (NaN)
    ranges[100:106] = 3.0                       # object B, 10 deg further
    ranges[120] = 1.0                           # a single return: below min_points
    ranges[130:135] = 9.0                       # beyond range_max
    ranges[140:143] = 0.01                      # below range_min
    clusters = segment_scan(ranges, -math.pi / 2, inc, 0.05, 8.0, jump_distance=0.25,
                            max_gap_beams=2, min_points=2)
    assert len(clusters) == 2
    a, b = clusters
    assert (a.first_index, a.last_index, a.n_points) == (80, 90, 10)
    angles = -math.pi / 2 + np.r_[80:85, 86:91] * inc
    assert a.x == pytest.approx(np.mean(2 * np.cos(angles)))
    assert a.y == pytest.approx(np.mean(2 * np.sin(angles)))
    assert a.width == pytest.approx(2 * 2.0 * math.sin(5 * inc))   # chord between the end beams
    assert a.min_range == pytest.approx(2.0)
    assert b.n_points == 6 and b.range == pytest.approx(3.0, abs=0.01)


def test_segmentation_breaks_on_range_jumps_and_gaps():
    inc = math.radians(1.0)
    ranges = np.full(100, np.inf)
    ranges[10:20] = 2.0
    ranges[20:30] = 2.5                          # adjacent beams, 0.5 m jump: a new cluster
    ranges[40:45] = 2.0
    ranges[49:54] = 2.0                          # 4 missing beams (> max_gap_beams = 3): a new cluster
    clusters = segment_scan(ranges, 0.0, inc, 0.05, 8.0, jump_distance=0.25, max_gap_beams=3, min_points=2)
    assert [(c.first_index, c.last_index) for c in clusters] == [(10, 19), (20, 29), (40, 44), (49, 53)]


def test_segmentation_closes_a_360_degree_scan():
    inc = math.radians(1.0)                      # Neato layout: 361 beams from -pi to pi
    ranges = np.full(361, np.inf)
    ranges[355:361] = 1.0
    ranges[0:5] = 1.0
    ranges[180:185] = 2.0
    clusters = segment_scan(ranges, -math.pi, inc, 0.02, 5.0, jump_distance=0.25, max_gap_beams=3, min_points=2)
    assert len(clusters) == 2
    seam = [c for c in clusters if c.last_index < c.first_index]
    assert len(seam) == 1 and seam[0].n_points == 5 + 5   # beam 360 repeats beam 0 and is dropped
    assert seam[0].x == pytest.approx(-1.0, abs=0.01) and abs(seam[0].y) < 0.01   # straight behind (angle pi)


def test_segmentation_defaults_come_from_the_yaml(config):
    ranges = np.full(181, np.inf)
    ranges[90:95] = 2.0
    ranges[95:100] = 2.0 + 0.9 * config.segmentation.jump_distance   # within the jump distance
    assert len(segment_scan(ranges, -math.pi / 2, math.radians(1.0), 0.1, 8.0)) == 1


def test_segmentation_rejects_malformed_scans():
    good = np.full(181, 2.0)
    with pytest.raises(DetectionInputError):
        segment_scan(good, -math.pi / 2, -0.01, 0.1, 8.0)
    with pytest.raises(DetectionInputError):
        segment_scan(good, -math.pi / 2, 0.0, 0.1, 8.0)
    with pytest.raises(DetectionInputError, match='181 beams'):
        segment_scan(good, -math.pi / 2, math.radians(1.0), 0.1, 8.0, angle_max=math.radians(45.0))
    with pytest.raises(DetectionInputError):
        segment_scan(np.ones((2, 90)), -math.pi / 2, math.radians(1.0), 0.1, 8.0)
    with pytest.raises(DetectionInputError):
        segment_scan([], -math.pi / 2, math.radians(1.0), 0.1, 8.0)
    with pytest.raises(DetectionInputError):
        segment_scan(good, float('nan'), math.radians(1.0), 0.1, 8.0)
    with pytest.raises(DetectionInputError):
        segment_scan(good, -math.pi / 2, math.radians(1.0), 8.0, 0.1)
    assert segment_scan(np.full(181, np.nan), -math.pi / 2, math.radians(1.0), 0.1, 8.0) == []


# ---------------------------------------------------------------------------------------------
# Tracking
# ---------------------------------------------------------------------------------------------

def test_a_surface_coming_into_view_is_told_from_a_mover_by_its_ends():
    """LeaderTracker._an_end_stays_put: a face revealed at 0.6 m/s at one end while its other end
    (a box's corner) stays put has its centroid drift at 0.3 m/s: no mover. A rigid mover at 0.3 m/s
    moves both ends so; one extending at its front while it drives (a longer view of it coming in)
    still has its rear end moving, and is a mover."""
    stamps = np.arange(10) * 0.1

    def ends_of(first, last):
        obj = _Object(0.0, 0.0, 0.0)
        obj.ends = [(t, complex(first(t), 2.0), complex(last(t), 2.0)) for t in stamps]
        return obj

    revealed = ends_of(lambda t: 1.0 - 0.6 * t, lambda t: 1.5)
    assert LeaderTracker._an_end_stays_put(revealed, (-0.3, 0.0))
    rigid = ends_of(lambda t: 1.0 + 0.3 * t, lambda t: 1.4 + 0.3 * t)
    assert not LeaderTracker._an_end_stays_put(rigid, (0.3, 0.0))
    growing = ends_of(lambda t: 1.0 + 0.2 * t, lambda t: 1.4 + 0.5 * t)
    assert not LeaderTracker._an_end_stays_put(growing, (0.35, 0.0))
    assert not LeaderTracker._an_end_stays_put(_Object(0.0, 0.0, 0.0), (0.3, 0.0))   # no ends yet


def test_motion_a_late_stamp_shows_while_the_robot_turns_is_no_mover(config):
    """LeaderTracker._stamp_error_explains: the laser starts to turn on the spot (rate 0.6 sin(pi t / 4)
    rad/s over 2 s, 10 Hz scans) with each scan's pose 0.1 s late (a sweep). A wall point 4 m away
    then seems to slide by 0.24 m, which the motion fit takes for a mover: explained by the stamp. So
    is a point beside a laser that speeds up (1 m/s^2) as it turns. A mover crossing at 0.3 m/s seen
    so is not, nor is the slide a stamp 0.3 s late shows (more than STAMP_ERROR_SWEEPS, 0.2 s at
    10 Hz, though a stamp error fits it better than a velocity), nor anything while the laser keeps
    its motion. (Nor can it be told while the laser only speeds up at a constant rate: the slide is
    then a constant velocity, which fits as well.)"""
    stamps = np.arange(21) * 0.1

    def heading(t):
        return 2.4 / math.pi * (1.0 - math.cos(0.25 * math.pi * t))

    def at_rest(t):
        return 0j

    def seen(truth, late, turn=heading, where=at_rest):
        """Positions of ``truth(t)`` measured from the laser's pose at ``t - late`` (at ``where(t)``,
        heading ``turn(t)``) and placed with its pose at ``t``."""
        tracker = LeaderTracker(config)
        hist = []
        for t in stamps:
            s = where(t)
            tracker._tf = (math.cos(turn(t)), math.sin(turn(t)), s.real, s.imag)
            tracker._record_laser_pose(t)
            z = s + (truth(t) - where(t - late)) * np.exp(1j * (turn(t) - turn(t - late)))
            hist.append((t, z.real, z.imag))
        return tracker, hist

    tracker, hist = seen(lambda t: 4.0 + 0j, 0.1)
    slide = abs(complex(*hist[-1][1:]) - complex(*hist[0][1:]))
    assert 0.2 < slide < 0.3 and tracker._significant_motion(hist) is not None
    assert tracker._stamp_error_explains(hist)
    speeding_up = dict(where=lambda t: complex(0.5 * t * t, 0.0))
    tracker, hist = seen(lambda t: complex(4.0, -1.5), 0.1, **speeding_up)
    assert tracker._significant_motion(hist) is not None and tracker._stamp_error_explains(hist)
    tracker, hist = seen(lambda t: complex(4.0, -1.5 + 0.3 * t), 0.1, **speeding_up)
    assert tracker._significant_motion(hist) is not None and not tracker._stamp_error_explains(hist)
    tracker, hist = seen(lambda t: complex(4.0, -0.3 + 0.3 * t), 0.1)
    assert tracker._significant_motion(hist) is not None and not tracker._stamp_error_explains(hist)
    tracker, hist = seen(lambda t: 4.0 + 0j, 0.3)
    assert tracker._significant_motion(hist) is not None and not tracker._stamp_error_explains(hist)
    tracker, hist = seen(lambda t: complex(4.0, 0.3 * t), 0.1, turn=lambda t: 0.5 * t)
    assert not tracker._stamp_error_explains(hist)


def test_tracks_a_leader_on_a_circle_within_a_few_centimetres(config, laser):
    history = run(config, laser, 30.0, circle_leader)
    acquired = [t for t, _, e in history if e.event and e.event.current == LeaderState.TRACKING]
    # the leader must move acquire_min_displacement (0.2 m at 0.4 m/s: 0.5 s) before it is taken
    assert len(acquired) == 1 and acquired[0] <= 1.0
    assert {e.track_id for t, _, e in history if t > acquired[0]} == {1}
    err = errors(history)
    assert err.size >= 0.9 * len(history)
    # Bounds: the centre is placed from the outline (a side seen on the circle gives the length;
    # before that the configured leader's length stands in for the 0.44 x 0.38 m box); the 1 cm
    # range noise averages over ~20 returns, and the constant-velocity filter lags the 0.16 m/s^2
    # centripetal acceleration by a few cm. So an RMS error of 6 cm and a worst case of 12 cm (the
    # paper's worst tracking error is ~10 cm, section 6) leave margin for noise while a wrong
    # association (>= 0.3 m) would fail.
    assert np.sqrt(np.mean(err ** 2)) < 0.06
    assert err.max() < 0.12
    last = history[-1][2]
    speed = math.hypot(*last.velocity)
    assert speed == pytest.approx(0.4, abs=0.1)


def test_tracks_in_the_odometry_frame_while_the_follower_drives_and_turns(config, laser):
    def ego(t):          # follower drives forward at 0.2 m/s while yawing +-0.3 rad
        return 0.2 * t, 0.0, 0.3 * math.sin(0.5 * t)

    def leader(t):       # leader 2 m ahead, weaving
        return 2.5 + 0.3 * t, 0.6 * math.sin(0.3 * t), math.atan2(0.18 * math.cos(0.3 * t), 0.3)

    history = run(config, laser, 20.0, leader, ego=ego)
    err = errors(history)
    assert err.size >= 0.85 * len(history)
    assert np.sqrt(np.mean(err ** 2)) < 0.06 and err.max() < 0.12
    e = history[-1][2]
    t, (lx, ly, _), _ = history[-1]
    ex, ey, eth = ego(t)
    assert e.range == pytest.approx(math.hypot(lx - ex, ly - ey), abs=0.12)
    assert e.bearing == pytest.approx(math.atan2(ly - ey, lx - ex) - eth, abs=0.06)


def test_brief_occlusion_is_bridged_and_the_same_track_reacquired(config, laser):
    occluded = (10.0, 10.0 + 0.6)               # six scans without the leader, < occlusion_timeout
    assert occluded[1] - occluded[0] < config.tracker.occlusion_timeout
    history = run(config, laser, 16.0, circle_leader, visible=lambda t: not occluded[0] <= t < occluded[1])
    states = [(t, e) for t, _, e in history if occluded[0] - DT < t < occluded[1] + 2 * DT]
    during = [e for t, e in states if occluded[0] <= t < occluded[1]]
    assert all(e.state == LeaderState.OCCLUDED and not e.detected for e in during)
    # the prediction keeps following the circle while unseen
    for t, p, e in history:
        if occluded[0] <= t < occluded[1]:
            assert math.hypot(e.position[0] - p[0], e.position[1] - p[1]) < 0.15
    after = [e for t, e in states if t >= occluded[1]][0]
    assert after.state == LeaderState.TRACKING and after.detected
    assert after.event is not None and after.event.previous == LeaderState.OCCLUDED
    assert 're-acquired' in str(after.event)
    assert {e.track_id for t, _, e in history if t > 2.0} == {1}
    assert errors([h for h in history if h[0] > occluded[1]]).max() < 0.12


def test_leader_removed_is_lost_after_lost_timeout(config, laser):
    gone = 8.0
    history = run(config, laser, gone + config.tracker.lost_timeout + 1.5, circle_leader,
                  visible=lambda t: t < gone)
    events = [(t, e.event) for t, _, e in history if e.event]
    kinds = [(ev.previous, ev.current) for _, ev in events]
    assert kinds == [(LeaderState.SEARCHING, LeaderState.TRACKING),
                     (LeaderState.TRACKING, LeaderState.OCCLUDED),
                     (LeaderState.OCCLUDED, LeaderState.LOST)]
    t_occluded, t_lost = events[1][0], events[2][0]
    assert t_occluded == pytest.approx(gone, abs=1e-9)
    last_seen = gone - DT
    assert config.tracker.lost_timeout < t_lost - last_seen <= config.tracker.lost_timeout + DT + 1e-9
    assert 'LOST' in str(events[2][1]) and 'lost_timeout' in str(events[2][1])
    for t, _, e in history:
        if t >= t_lost:
            assert e.state == LeaderState.LOST and e.position is None and e.track_id == 0
        elif last_seen + config.tracker.occlusion_timeout < t < t_lost:
            assert e.state == LeaderState.OCCLUDED and e.coasting


def test_a_new_leader_is_acquired_after_lost(config, laser):
    gap = (6.0, 6.0 + config.tracker.lost_timeout + 1.0)
    history = run(config, laser, gap[1] + 4.0, circle_leader, visible=lambda t: not gap[0] <= t < gap[1])
    ids = [e.track_id for t, _, e in history if t > gap[1] + 2.0]
    assert set(ids) == {2}
    assert any(e.state == LeaderState.LOST for _, _, e in history)


def test_distractors_do_not_steal_the_lock(config, laser):
    walls = [(-1.0, 2.6, 6.0, 2.6), (6.0, 2.6, 6.0, -2.6), (6.0, -2.6, -1.0, -2.6)]   # a corridor end

    def distractors(t):
        # a static box outside the gate (60 deg left) and a box moving outside the gate
        # (75 deg right), both of the leader's size
        return [(1.0, 1.8, 0.0, 0.44, 0.38),
                (0.6, -2.0 + 0.2 * math.sin(0.5 * t), 0.0, 0.44, 0.38)]

    def leader(t):      # passes close (0.35 m) to the right wall on its circle
        return circle_leader(t, centre=(2.5, -0.9), radius=1.2)

    history = run(config, laser, 30.0, leader, segments=walls, extra_boxes=distractors)
    assert {e.track_id for t, _, e in history if e.valid} == {1}
    err = errors(history)
    assert err.size >= 0.85 * len(history)
    assert err.max() < 0.15


def test_clutter_beside_the_path_does_not_capture_an_occluded_track(config, laser):
    # two rows of chair legs (3 cm radius, 0.5 m apart) 0.3 m either side of the leader's straight
    # path, and the leader hidden for 0.8 s after the legs have been in view for 5 s
    legs = [(x, 0.5, 0.03) for x in np.arange(1.0, 5.01, 0.5)] + \
           [(x, -0.55, 0.03) for x in np.arange(1.25, 5.01, 0.5)]
    hidden = (5.0, 5.8)

    def leader(t):
        return 1.0 + 0.35 * t, 0.0, 0.0

    def scenario(cfg):
        return run(cfg, laser, 9.0, leader, visible=lambda t: not hidden[0] <= t < hidden[1],
                   circles=lambda t: legs)

    history = scenario(config)
    assert {e.track_id for t, _, e in history if e.valid} == {1}
    reacquired = [t for t, _, e in history if e.event and 're-acquired' in e.event.reason]
    assert reacquired == [pytest.approx(hidden[1])]          # not before: no leg was taken for it
    assert errors(history).max() < 0.1


def test_static_returns_are_removed_before_clustering(config, laser):
    # chair legs in view: after background.min_time (plus margin) they are learnt, their returns
    # are dropped before clustering and no object is tracked there any more; a box that appears
    # later is an object until it has been seen for min_time too
    legs = [(x, 0.5, 0.06) for x in np.arange(1.0, 3.01, 0.5)]
    tracker = LeaderTracker(config, laser_mount=laser.mount)
    rng = np.random.default_rng(4)
    scan = (laser.angle_min, laser.angle_increment, laser.range_min, laser.range_max, laser.angle_max)

    def objects_near(points):
        objs = tracker.objects
        return sum(1 for px, py in points if objs.shape[0] and np.min(np.hypot(objs[:, 0] - px, objs[:, 1] - py)) < 0.15)

    box = (2.5, -0.8, 0.0, 0.3, 0.3)
    for k in range(int(4.0 / DT)):
        t = k * DT
        boxes = [box] if t >= 2.5 else []
        ranges = simulate_scan(laser.sensor_pose((0.0, 0.0, 0.0)), laser, circles=legs, boxes=boxes, rng=rng)
        tracker.update(t, (0.0, 0.0, 0.0), ranges, *scan)
        if k == 3:
            assert objects_near([(x, y) for x, y, _ in legs]) == len(legs)     # seen, not learnt yet
    assert objects_near([(x, y) for x, y, _ in legs]) == 0
    assert objects_near([box[:2]]) == 1
    assert tracker.state == LeaderState.SEARCHING


def test_a_moving_distractor_outside_the_gate_is_never_acquired(config, laser):
    def leader(t):      # no leader in the gate: the only mover walks beside the robot (80-100 deg left)
        return 0.2 * math.sin(0.4 * t), 1.8, 0.0

    history = run(config, laser, 10.0, leader)
    assert all(e.state == LeaderState.SEARCHING for _, _, e in history)


def test_static_clutter_is_never_acquired(config, laser):
    clutter = [(2.0, 0.5, 0.3, 0.44, 0.38), (3.0, -0.8, 1.0, 0.3, 0.3)]
    history = run(config, laser, 8.0, lambda t: (50.0, 50.0, 0.0), extra_boxes=lambda t: clutter,
                  circles=lambda t: [(1.5, -0.3, 0.06), (1.5, -0.6, 0.06)])   # a pair of table legs
    assert all(e.state == LeaderState.SEARCHING for _, _, e in history)


def test_tracker_rejects_bad_input_and_never_outputs_nan(config, laser):
    tracker = LeaderTracker(config, laser_mount=laser.mount)
    ranges = simulate_scan(laser.sensor_pose((0, 0, 0)), laser, boxes=[(2.0, 0.0, 0.0, 0.44, 0.38)])
    scan = (laser.angle_min, laser.angle_increment, laser.range_min, laser.range_max, laser.angle_max)
    with pytest.raises(DetectionInputError):
        tracker.update(0.0, (0.0, float('nan'), 0.0), ranges, *scan)
    with pytest.raises(DetectionInputError):
        tracker.update(float('inf'), (0.0, 0.0, 0.0), ranges, *scan)
    with pytest.raises(DetectionInputError, match='beams'):
        tracker.update(0.0, (0.0, 0.0, 0.0), ranges[:-5], *scan)
    with pytest.raises(DetectionInputError):
        tracker.update(0.0, (0.0, 0.0, 0.0), ranges, laser.angle_min, -laser.angle_increment,
                       laser.range_min, laser.range_max)
    assert tracker.update(1.0, (0.0, 0.0, 0.0), ranges, *scan).state == LeaderState.SEARCHING
    with pytest.raises(DetectionInputError, match='earlier'):
        tracker.update(0.5, (0.0, 0.0, 0.0), ranges, *scan)
    with pytest.raises(DetectionInputError, match='previous scans'):
        tracker.update(2.0, (0.0, 0.0, 0.0), ranges[:-5], laser.angle_min, laser.angle_increment,
                       laser.range_min, laser.range_max)
    estimate = tracker.update(3.0, (0.0, 0.0, 0.0), np.full(laser.n_beams, np.nan), *scan)
    assert estimate.position is None
    history = run(config, laser, 5.0, circle_leader)
    for _, _, e in history:
        if e.valid:
            assert np.all(np.isfinite(e.position)) and np.all(np.isfinite(e.velocity))
            assert np.all(np.isfinite(e.covariance)) and math.isfinite(e.range) and math.isfinite(e.bearing)
    assert issubclass(DetectionInputError, ValueError)


# ---------------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------------

def test_config_loads_with_units_converted_and_profiles(config, tmp_path):
    assert config.gate.bearing_half_width == pytest.approx(math.radians(50.0))
    assert config.tracker.occlusion_timeout <= config.tracker.lost_timeout
    assert (config.leader_length, config.leader_width) == (0.44, 0.38)
    assert not hasattr(config.tracker, 'center_offset')      # the centre comes from the outline
    # one default serves every leader: the 'person' profile overrides nothing today
    assert load_leader_follower_config(profile='person') == config
    with pytest.raises(ConfigError, match='profile'):
        load_leader_follower_config(profile='unicorn')
    from robust_tracker.config import config_path
    with open(config_path('leader_follower.yaml'), encoding='utf-8') as handle:
        text = handle.read()
    custom = tmp_path / 'p.yaml'
    custom.write_text(text.replace('  person: {}', '  person:\n    tracker:\n      static_demote_time: 5.0'))
    assert load_leader_follower_config(str(custom), profile='person').tracker.static_demote_time == 5.0
    custom.write_text(text.replace('  person: {}', '  person:\n    tracker:\n      center_offset: 0.05'))
    with pytest.raises(ConfigError, match='center_offset'):
        load_leader_follower_config(str(custom), profile='person')


def test_config_errors_name_the_problem(tmp_path):
    from robust_tracker.config import config_path
    with open(config_path('leader_follower.yaml'), encoding='utf-8') as handle:
        text = handle.read()
    broken = tmp_path / 'a.yaml'
    broken.write_text(text.replace('  lost_timeout: 2.5', '  lost_timeout: 0.5'))
    with pytest.raises(ConfigError, match='occlusion_timeout'):
        load_leader_follower_config(str(broken))
    broken.write_text(text.replace('  follow_distance: 1.0', '  follow_distance: -1.0'))
    with pytest.raises(ConfigError, match='follow_distance'):
        load_leader_follower_config(str(broken))
    broken.write_text(text.replace('  max_gap_beams: 3', '  max_gap_beams: 2.5'))
    with pytest.raises(ConfigError, match='max_gap_beams'):
        load_leader_follower_config(str(broken))


# ---------------------------------------------------------------------------------------------
# Breadcrumb reference
# ---------------------------------------------------------------------------------------------

def drive_towards(pose, target, v_max, dt):
    """Ideal holonomic follower: move towards ``target`` at most ``v_max * dt``."""
    dx, dy = target[0] - pose[0], target[1] - pose[1]
    d = math.hypot(dx, dy)
    step = min(d, v_max * dt)
    if d < 1e-12:
        return pose
    return (pose[0] + step * dx / d, pose[1] + step * dy / d, math.atan2(dy, dx))


def test_reference_stays_follow_distance_behind_along_a_curved_path(config):
    ref_cfg = config.reference
    D = ref_cfg.follow_distance
    R, speed = 1.5, 0.5
    reference = BreadcrumbReference(config)
    follower = (-2.0, -R, 0.0)                    # starts 2 m behind the start of the leader's path
    gaps, offsets, chords = [], [], []
    for k in range(400):                          # 40 s: about two laps of the leader's circle
        t = k * DT
        a = speed / R * t
        leader = (R * math.sin(a), -R * math.cos(a))       # circle around the origin, from (0, -R)
        ref = reference.update(leader, follower)
        assert ref.distance == pytest.approx(math.hypot(leader[0] - follower[0], leader[1] - follower[1]))
        follower = drive_towards(follower, (ref.x, ref.y), 1.0, DT)
        if t > 10.0:                              # after the approach
            gaps.append(ref.arc_gap)
            offsets.append(abs(math.hypot(ref.x, ref.y) - R))  # the reference lies on the leader's path
            chords.append(math.hypot(ref.x - leader[0], ref.y - leader[1]))
            assert not ref.holding
    gaps, offsets, chords = map(np.array, (gaps, offsets, chords))
    # the reference is follow_distance behind the leader along the track
    np.testing.assert_allclose(gaps, D, atol=1e-9)
    # on the path, up to the sagitta of the crumb chords (crumb_spacing plus one scan's travel)
    chord_len = ref_cfg.crumb_spacing + speed * DT
    assert offsets.max() < chord_len ** 2 / (8 * R) + 1e-4
    # so the Euclidean distance is the chord 2 R sin(D / 2R), shorter than D on the curve
    chord = 2 * R * math.sin(D / (2 * R))
    np.testing.assert_allclose(chords, chord, atol=chord_len ** 2 / (8 * R) + 1e-3)
    assert len(reference.crumbs) < 3 * D / ref_cfg.crumb_spacing      # passed crumbs are dropped


def test_reference_approaches_on_the_straight_line_first(config):
    reference = BreadcrumbReference(config)
    ref = reference.update((3.0, 0.0), (0.0, 0.0, 0.0))
    assert (ref.x, ref.y) == pytest.approx((3.0 - config.reference.follow_distance, 0.0))
    assert not ref.holding and ref.distance == pytest.approx(3.0)


def test_reference_does_not_overshoot_into_a_stopped_leader(config):
    D = config.reference.follow_distance
    reference = BreadcrumbReference(config)
    rng = np.random.default_rng(5)
    follower = (-1.5, 0.0, 0.0)
    closest = np.inf

    def leader_x(t):      # drives 8 s along x, stops 12 s at x = 4, then drives on to x = 5
        return min(0.5 * t, 4.0) if t < 20.0 else min(4.0 + 0.5 * (t - 20.0), 5.0)

    for k in range(400):
        t = k * DT
        x = leader_x(t)
        noisy = (x + rng.normal(0, 0.02), rng.normal(0, 0.02))   # tracker jitter of 2 cm
        ref = reference.update(noisy, follower)
        follower = drive_towards(follower, (ref.x, ref.y), 0.8, DT)
        # the reference never moves into the leader (tolerance: 3 sigma of the 2 cm jitter of the
        # leader's head position, plus the ~1 % zig-zag of noisy crumbs)
        assert x - ref.x >= D - 0.08
        closest = min(closest, math.hypot(x - follower[0], follower[1]))
        if t == pytest.approx(19.9):
            # stopped behind the stopped leader, at follow_distance: the jitter made it creep by
            # less than the 1 % zig-zag of the noisy crumbs plus the resume hysteresis
            assert ref.holding
            assert follower[0] == pytest.approx(4.0 - D, abs=0.05)
            # a follower already too close (pushed to 0.5 m) holds where it is: no reversing,
            # no advance
            probe = BreadcrumbReference(config)
            probe.update((0.0, 0.0), (-1.5, 0.0))
            probe.update((4.0, 0.0), (-1.5, 0.0))
            held = probe.reference((3.5, 0.0, 0.0))
            assert held.holding and held.distance == pytest.approx(0.5)
            assert (held.x, held.y) == pytest.approx((3.5, 0.0), abs=1e-9)
    assert closest >= D - 0.08
    assert not ref.holding or follower[0] == pytest.approx(5.0 - D, abs=0.05)
    assert follower[0] == pytest.approx(5.0 - D, abs=0.05)    # it followed again when the leader resumed


def test_reference_rejects_bad_input(config):
    reference = BreadcrumbReference(config)
    with pytest.raises(DetectionInputError):
        reference.reference((0.0, 0.0, 0.0))           # no leader yet
    with pytest.raises(DetectionInputError):
        reference.update((float('nan'), 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(DetectionInputError):
        reference.update((1.0, 0.0), (0.0, float('inf')))
    ref = reference.update((1.0, 0.0), (0.0, 0.0))
    assert all(math.isfinite(v) for v in (ref.x, ref.y, ref.heading, ref.arc_gap, ref.distance))


# ---------------------------------------------------------------------------------------------
# Real data: a person walking in front of a Neato Botvac
# ---------------------------------------------------------------------------------------------

_REPLAYS = {}


@pytest.fixture
def person_replay(neato_bag):
    """The person_follower bag replayed once per session through the tracker (person profile)."""
    path = neato_bag('person_follower')
    if path not in _REPLAYS:
        _REPLAYS[path] = replay_bag(path)
    return path, _REPLAYS[path]


def test_person_lock_share_on_the_real_neato_bag(person_replay):
    path, replay = person_replay
    share, n_scans = person_lock_share(path)
    assert n_scans == 181
    # Measured: 0.818 (148 of 181 scans). The person stands with planted feet or is out of view
    # for the first ~4.5 s (23 scans, 13 %): a tracker that needs the leader to move before it
    # trusts it cannot lock there, so ~0.87 is the ceiling; the Neato's dark-surface dropouts and
    # blind sectors hide both legs in a few more scans. 0.7 means a measured lock in > 80 % of the
    # scans after the person starts walking; the checks below make sure the lock is the person.
    assert share >= 0.70
    locked = [e for e in replay.estimates if e.state == LeaderState.TRACKING and e.detected]
    assert len(locked) / n_scans == pytest.approx(share)


def test_the_real_lock_is_the_person(person_replay):
    _, replay = person_replay
    estimates = replay.estimates
    assert replay.laser_mount[2] == pytest.approx(math.pi, abs=1e-6)     # the Neato's laser is mounted backwards
    first = next(i for i, e in enumerate(estimates) if e.valid)
    assert replay.stamps[first] - replay.stamps[0] < 6.0                  # acquired once the person walks
    # one lock, held to the end of the bag: never LOST, never a second track
    assert {e.track_id for e in estimates[first:]} == {1}
    assert not any(e.state == LeaderState.LOST for e in estimates)
    locked = [e for e in estimates if e.detected]
    ranges = np.array([e.range for e in locked])
    bearings = np.abs(np.degrees([e.bearing for e in locked]))
    # the person walks 0.3-1.2 m from the robot's centre (measured 0.33-1.14 m): a lock on the
    # walls/furniture of the room (1.5-5 m away) would leave this band
    assert ranges.min() >= 0.3 and ranges.max() <= 4.0 and np.median(ranges) < 1.0
    # mostly in front: the follower turned after the person, but it lags (the person steps to the
    # side, and stands behind-left of the stopped robot for the last 3 s); measured median 45 deg,
    # 76 % of the locked scans in the front half-plane
    assert np.median(bearings) < 60.0
    assert np.mean(bearings <= 90.0) > 0.7
    # continuous: no teleports between consecutive scans (measured max 0.59 m in 0.2-0.4 s)
    positions = [e.position for e in estimates[first:]]
    steps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(positions[:-1], positions[1:])]
    assert max(steps) < 1.0
    # and it moves like a walking person: ~20 m walked in 32 s, never faster than a run
    assert 10.0 < sum(steps) < 40.0
    speeds = [math.hypot(*e.velocity) for e in estimates[first:]]
    assert max(speeds) <= 1.5 + 1e-9 and np.median(speeds) > 0.1


def test_point_at_straight_line_distance_on_the_track(config):
    from robust_tracker.perception.follow_reference import point_at_distance
    D = config.reference.follow_distance
    R = 1.5
    a = np.linspace(0.0, 3.0, 301)                    # a leader track on a circle, oldest first
    track = np.column_stack([R * np.cos(a), R * np.sin(a)])
    leader = track[-1]
    x, y, heading, arc_gap = point_at_distance(track, leader, D)
    assert math.hypot(x - leader[0], y - leader[1]) == pytest.approx(D, abs=1e-9)   # Euclidean D
    assert math.hypot(x, y) == pytest.approx(R, abs=R * (1 - math.cos(0.005)) + 1e-9)  # on the track
    # the arc behind the leader is the one subtending the chord D (2 R asin(D / 2R) > D)
    assert arc_gap == pytest.approx(2 * R * math.asin(D / (2 * R)), abs=1e-3)
    assert arc_gap > D
    assert math.cos(heading - (math.atan2(y, x) + math.pi / 2)) > 0.999    # counter-clockwise tangent
    # the newest crossing, not an older pass: a track that loops back near the leader
    loop = np.array([(0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (0.2, 2.0), (0.2, 0.6)])
    x, y, _, _ = point_at_distance(loop, (0.2, 0.6), 1.0)
    assert (x, y) == pytest.approx((0.2, 1.6))
    # all of the track within D: None (hold); bad input: DetectionInputError
    assert point_at_distance([(0.0, 0.0), (0.3, 0.0)], (0.5, 0.0), D) is None
    with pytest.raises(DetectionInputError):
        point_at_distance(track, (float('nan'), 0.0), D)
    with pytest.raises(DetectionInputError):
        point_at_distance(track, leader, -1.0)
    with pytest.raises(DetectionInputError):
        point_at_distance([(0.0, float('inf'))], leader, D)


# -- background map: the torus's seams ---------------------------------------------------------
def test_background_is_the_same_on_both_sides_of_the_torus_seam(config):
    """A wall seen across the grid's seam is static on both sides: a point in the first cell past
    the seam is static through its neighbour on the other side (the border that repeats the
    opposite edge), and the seam-free fast path bins like the wrapped one."""
    from robust_tracker.perception.background import BackgroundMap
    cfg = config.background
    bg = BackgroundMap(cfg)
    bg.centre_on(0.0, 0.0)
    seam = cfg.cell_size * (cfg.grid_cells // 2)           # half a grid from the centre
    before = np.array([[seam - 0.5 * cfg.cell_size, 1.05]])
    after = np.array([[seam + 0.5 * cfg.cell_size, 1.05], [-seam + 0.5 * cfg.cell_size, 1.05]])
    scans = int(2 * cfg.min_time / 0.1)                     # twice min_time of 0.1 s credits
    for k in range(scans):
        bg.add(before, 0.1 * k, 0.1)
    t = 0.1 * (scans - 1)
    assert bg.is_static(before, t).all()
    assert bg.is_static(after, t).all()                     # the next cell, across the seam (either way round)
    assert not bg.is_static(np.array([[seam + 2.5 * cfg.cell_size, 1.05]]), t).any()
    # the fast path (points within a disc clear of the seams) gives the same cells as the wrapped one
    x, y = np.random.default_rng(0).uniform(-3.0, 3.0, (2, 50))
    fast = bg.cells(x, y, (0.0, 0.0), 5.0)
    assert fast[0] is None
    np.testing.assert_array_equal(fast[2], bg.cells(x, y)[2])


def test_background_static_test_is_its_cell_or_a_neighbour(config):
    """static_cells (own cell first, then the 8 neighbours of the undecided points in one gather)
    says the same as checking the 3 x 3 block of every point one by one."""
    from robust_tracker.perception.background import BackgroundMap
    cfg = config.background
    bg = BackgroundMap(cfg)
    bg.centre_on(0.0, 0.0)
    rng = np.random.default_rng(3)
    walls, brief = rng.uniform(-4.0, 4.0, (150, 2)), rng.uniform(-4.0, 4.0, (150, 2))
    scans = int(3 * cfg.min_time / 0.1)
    for k in range(scans):                              # walls long enough, the others briefly
        bg.add(walls if k < scans - 3 else np.concatenate((walls, brief)), 0.1 * k, 0.1)
    t = 0.1 * (scans - 1)
    points = np.concatenate((walls + rng.normal(0.0, cfg.cell_size, walls.shape), brief,
                             rng.uniform(-4.0, 4.0, (100, 2))))
    cells = bg.cells(points[:, 0], points[:, 1], (0.0, 0.0), 5.0)
    static = bg.static_cells(cells, t)
    threshold = math.log(cfg.min_time) + t / cfg.time_constant
    stride = cfg.grid_cells + 2
    expected = [any(bg.key[f + di * stride + dj] >= threshold for di in (-1, 0, 1) for dj in (-1, 0, 1))
                for f in cells[2].tolist()]
    assert static.tolist() == expected
    assert 0 < sum(expected) < len(expected)


def test_nearest_range_is_the_smallest_3_return_mean():
    """LeaderTracker._near_range: per cluster (of those asked for) the minimum of the 3-return running mean (computed as
    (r[i] + r[i+1]) + r[i+2], times 1/3), the plain minimum for fewer than 3 returns; the same
    floats as the direct definition, for one cluster or many, short ones included."""
    from robust_tracker.perception.segmentation import Segments
    rng = np.random.default_rng(5)
    for trial in range(30):
        sizes = rng.integers(1, 40, rng.integers(1, 9)).tolist()
        rv = rng.uniform(0.2, 6.0, sum(sizes))
        ends = np.cumsum(sizes).tolist()
        starts = [0] + ends[:-1]
        seg = Segments([0.0] * len(sizes), sizes, starts, ends, np.zeros(rv.shape[0], complex), rv, starts, ends)
        expected = []
        for a, e in zip(starts, ends):
            r = rv[a:e]
            expected.append(float(np.min(r)) if e - a < 3 else float(np.min((r[:-2] + r[1:-1] + r[2:]) * (1.0 / 3.0))))
        assert LeaderTracker._near_range(seg, list(range(len(sizes)))) == expected


def test_cluster_in_the_sensor_frame():
    """Segments.cluster with a transform: the centroid p given as R^T (p - t), the rest unchanged."""
    from robust_tracker.perception.segmentation import segment_points
    ang = 0.1 * np.arange(6)
    z = (2.0 + 0.01 * np.arange(6)) * np.exp(1j * ang)
    seg = segment_points(np.arange(6), np.abs(z), z, 360, True, 0.5, 1, 1)
    plain = seg.cluster(0)
    c, s, tx, ty = math.cos(0.7), math.sin(0.7), 1.5, -0.5
    moved = seg.cluster(0, (c, s, tx, ty))
    assert moved.x == pytest.approx(c * (plain.x - tx) + s * (plain.y - ty), abs=1e-12)
    assert moved.y == pytest.approx(-s * (plain.x - tx) + c * (plain.y - ty), abs=1e-12)
    assert (moved.width, moved.n_points, moved.first_index, moved.last_index, moved.min_range) == (
        plain.width, plain.n_points, plain.first_index, plain.last_index, plain.min_range)


def test_a_repeated_scan_geometry_is_still_checked(config, laser):
    """update() checks the scan geometry once while it repeats; a scan that differs in any way is
    checked in full, and a rejected scan leaves nothing remembered."""
    tracker = LeaderTracker(config, laser_mount=laser.mount)
    ranges = simulate_scan(laser.sensor_pose((0, 0, 0)), laser, boxes=[(2.0, 0.0, 0.0, 0.44, 0.38)])
    scan = (laser.angle_min, laser.angle_increment, laser.range_min, laser.range_max, laser.angle_max)
    assert tracker.update(0.0, (0.0, 0.0, 0.0), ranges, *scan).state == LeaderState.SEARCHING
    with pytest.raises(DetectionInputError, match='numbers'):
        tracker.update(0.1, (0.0, 0.0, 0.0), ['x'] * len(ranges), *scan)
    with pytest.raises(DetectionInputError, match='1-D'):
        tracker.update(0.1, (0.0, 0.0, 0.0), np.stack((ranges, ranges), axis=1), *scan)
    with pytest.raises(DetectionInputError):
        tracker.update(0.1, (0.0, 0.0, 0.0), ranges, laser.angle_min, float('nan'), laser.range_min, laser.range_max)
    with pytest.raises(DetectionInputError):
        tracker.update(0.1, (0.0, 0.0, 0.0), ranges, laser.angle_min, laser.angle_increment, laser.range_max,
                       laser.range_min)
    # an angle_max that fits 5 beams fewer: that scan is refused (beam count), and the same angle_max
    # with the old beam count stays refused (it does not fit)
    short_max = laser.angle_max - 5 * laser.angle_increment
    with pytest.raises(DetectionInputError, match='previous scans'):
        tracker.update(0.1, (0.0, 0.0, 0.0), ranges[:-5], *scan[:4], short_max)
    with pytest.raises(DetectionInputError, match='imply'):
        tracker.update(0.1, (0.0, 0.0, 0.0), ranges, *scan[:4], short_max)
    with pytest.raises(DetectionInputError, match='beams'):
        tracker.update(0.1, (0.0, 0.0, 0.0), ranges[:-1], *scan)
    assert tracker.update(0.1, (0.0, 0.0, 0.0), list(ranges), *scan).state == LeaderState.SEARCHING


# -- the leader's outline ------------------------------------------------------------------------
def _rectangle_view(centre, heading, length, width, sensor, spacing=0.02, noise=0.0, rng=None):
    """A LeaderView of the faces of a rectangle that a sensor at ``sensor`` sees (uncut)."""
    from robust_tracker.perception.leader_shape import LeaderView
    c, s = math.cos(heading), math.sin(heading)
    corners = [(-0.5 * length, -0.5 * width), (0.5 * length, -0.5 * width), (0.5 * length, 0.5 * width),
               (-0.5 * length, 0.5 * width)]
    pts = []
    for (a, b), (e, f) in zip(corners, corners[1:] + corners[:1]):
        ax, ay = centre[0] + c * a - s * b, centre[1] + s * a + c * b
        bx, by = centre[0] + c * e - s * f, centre[1] + s * e + c * f
        nx, ny = by - ay, -(bx - ax)                           # outward normal (counter-clockwise corners)
        if nx * (sensor[0] - ax) + ny * (sensor[1] - ay) <= 0.0:
            continue                                           # a face turned away from the sensor
        n = max(2, int(math.hypot(bx - ax, by - ay) / spacing))
        pts += [(ax + (bx - ax) * (i + 0.5) / n, ay + (by - ay) * (i + 0.5) / n) for i in range(n)]
    pts.sort(key=lambda p: math.atan2(p[1] - sensor[1], p[0] - sensor[0]))   # beam order
    px, py = (np.array(v) for v in zip(*pts))
    if noise:
        px, py = px + rng.normal(0, noise, px.shape), py + rng.normal(0, noise, py.shape)
    ext = math.hypot(px[-1] - px[0], py[-1] - py[0])
    near = float(np.min(np.hypot(px - sensor[0], py - sensor[1])))
    return LeaderView(float(px.mean()), float(py.mean()), ((float(px.mean()), float(py.mean())),), (px, py),
                      True, True, ext, near, ext <= 0.25)


def test_a_rigid_leaders_centre_comes_from_its_learnt_rectangle(config):
    """A 0.4 x 0.2 m robot: views from behind and from behind-left teach it its width and length;
    then a view from straight behind (the back face only, 0.2 m) places the centre 0.2 m behind
    that face, not at the 0.1 m of a square, and the centroid of the returns is far off."""
    from robust_tracker.perception.leader_shape import LeaderShape
    shape = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
    rng = np.random.default_rng(1)
    centre, length, width = (2.0, 0.0), 0.40, 0.20
    for k in range(12):                     # from behind, then from behind and to the left
        sensor = (0.0, 0.0) if k % 2 else (0.6, 1.0)
        shape.measure(_rectangle_view(centre, 0.0, length, width, sensor, noise=0.005, rng=rng), sensor, centre,
                      (0.4, 0.0))
    assert shape.size() == pytest.approx((width, length), abs=0.02)
    assert shape.rigid
    view = _rectangle_view(centre, 0.0, length, width, (0.0, 0.0), noise=0.005, rng=rng)
    x, y, noise = shape.measure(view, (0.0, 0.0), (2.02, 0.01), (0.4, 0.0))
    assert math.hypot(x - centre[0], y - centre[1]) < 0.015
    assert abs(view.x - centre[0]) > 0.15                  # the returns' centroid: the back face
    assert noise[0] > 0 and noise[2] > 0 and noise[0] * noise[2] > noise[1] ** 2


def test_a_leader_seen_only_from_behind_takes_the_configured_leaders_length(config):
    """Seen only from behind, a rigid leader's length is never measured. A Pioneer (the configured
    leader, 0.44 x 0.38 m) is then placed from its back face + half the configured length, not
    +half its width (3 cm short, every convoy follower's spacing bias); a small robot whose width
    is not the configured leader's stays a square."""
    from robust_tracker.perception.leader_shape import LeaderShape
    expected = (config.leader_width, config.leader_length)
    rng = np.random.default_rng(3)
    for length, width, wanted in ((0.44, 0.38, 0.44), (0.22, 0.20, 0.20)):
        centre = (2.0, 0.0)
        with_prior = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0,
                                 expected=expected)
        square = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
        for _ in range(10):
            for shape in (with_prior, square):
                view = _rectangle_view(centre, 0.0, length, width, (0.0, 0.0), noise=0.005, rng=rng)
                shape.measure(view, (0.0, 0.0), centre, (0.4, 0.0))
        assert with_prior.rigid and square.rigid
        assert with_prior.size() == pytest.approx((width, wanted), abs=0.015)
        assert square.size()[1] == pytest.approx(width, abs=0.015)
        view = _rectangle_view(centre, 0.0, length, width, (0.0, 0.0), noise=0.005, rng=rng)
        x, _, _ = with_prior.measure(view, (0.0, 0.0), centre, (0.4, 0.0))
        x_square, _, _ = square.measure(view, (0.0, 0.0), centre, (0.4, 0.0))
        if wanted == length:
            assert abs(x - centre[0]) < 0.012
            assert centre[0] - x_square > 0.02           # the square: half the difference short
        else:
            assert x == pytest.approx(x_square, abs=0.003)


def test_a_rigid_leader_is_not_a_leg_in_front_of_it(config):
    """Once its rectangle is learnt, an uncut outline of a leg's size, or a group of clusters, is
    not the rigid leader; a cut outline (partly hidden) still may be."""
    from robust_tracker.perception.leader_shape import LeaderShape, LeaderView
    shape = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
    centre = (2.0, 0.0)
    for _ in range(8):
        shape.measure(_rectangle_view(centre, 0.0, 0.44, 0.38, (0.0, 0.0)), (0.0, 0.0), centre, (0.4, 0.0))
    assert shape.rigid
    a = np.linspace(-1.2, 1.2, 9)
    leg = (1.5 + 0.06 * np.cos(math.pi + a) * -1.0, 0.06 * np.sin(a))
    leg_view = LeaderView(1.5, 0.0, ((1.5, 0.0),), leg, True, True, 0.12, 1.44, True)
    assert not shape.compatible(leg_view, (0.0, 0.0), centre)
    cut = LeaderView(1.5, 0.0, ((1.5, 0.0),), leg, True, False, 0.12, 1.44, True)
    assert shape.compatible(cut, (0.0, 0.0), centre)
    group = LeaderView(1.5, 0.0, ((1.5, 0.1), (1.5, -0.1)), leg, True, True, 0.3, 1.44, True)
    assert not shape.compatible(group, (0.0, 0.0), centre)
    assert shape.compatible(_rectangle_view(centre, 0.0, 0.44, 0.38, (0.0, 0.0)), (0.0, 0.0), centre)


def test_a_narrow_view_between_dropouts_may_still_be_the_rigid_leader(config):
    """An uncut outline narrower than the learnt rectangle proves a passer-by only when farther
    returns bound both its edges; between beams that returned nothing (a real lidar's dropouts on
    a dark body: two_robots, scans 102-103) its extent is a lower bound, and it stays a candidate."""
    from robust_tracker.perception.leader_shape import LeaderShape, LeaderView
    shape = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
    centre = (2.0, 0.0)
    for _ in range(8):
        shape.measure(_rectangle_view(centre, 0.0, 0.44, 0.38, (0.0, 0.0)), (0.0, 0.0), centre, (0.4, 0.0))
    assert shape.rigid
    piece = (np.full(3, 1.78), np.array([-0.04, 0.0, 0.04]))
    bounded = LeaderView(1.78, 0.0, ((1.78, 0.0),), piece, True, True, 0.1, 1.78, True, bounded=True)
    assert not shape.compatible(bounded, (0.0, 0.0), centre)
    between_dropouts = LeaderView(1.78, 0.0, ((1.78, 0.0),), piece, True, True, 0.1, 1.78, True, bounded=False)
    assert shape.compatible(between_dropouts, (0.0, 0.0), centre)


def test_a_face_seen_at_grazing_incidence_does_not_place_the_centre(config):
    """Seen from 3.6 deg off a 0.2 m side at 1 m, that side subtends less than two 1-degree beams and
    returns none: the returns are the back face, whose middle gives the centre across (taking its
    end for the side face placed a real car 0.17 m sideways, two_robots scan 198)."""
    from robust_tracker.perception.leader_shape import LeaderShape
    spacing = math.radians(1.0)
    assert not LeaderShape._face_seen(-0.17, -0.94, 0.22, 0.20, spacing)
    assert LeaderShape._face_seen(-0.17, -0.94, 0.22, 0.20, None)     # no beam spacing known: beyond it is seen
    assert LeaderShape._face_seen(-0.60, -0.94, 0.22, 0.20, spacing)  # well off to the side
    assert not LeaderShape._face_seen(-0.05, -0.94, 0.22, 0.20, spacing)   # within its width: not beyond it
    shape = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
    centre = (2.0, 0.0)
    for _ in range(8):
        shape.measure(_rectangle_view(centre, 0.0, 0.20, 0.22, (0.0, 0.0)), (0.0, 0.0), centre, (0.7, 0.0))
    assert shape.rigid
    sensor = (centre[0] - 1.04, centre[1] - 0.17)      # behind, 0.17 m to the right: the side at grazing angle
    view = _rectangle_view(centre, 0.0, 0.20, 0.22, (0.0, 0.0))     # only the back face's returns
    view.spacing = spacing
    x, y, _ = shape.measure(view, sensor, centre, (0.7, 0.0))
    assert abs(y - centre[1]) < 0.003, y


def test_the_heading_follows_a_leader_that_turned_while_no_face_could_steer_it(config):
    """The heading, steered only by faces within max_turn of it, is restarted from the face nearest
    the direction of motion once the motion lies more than max_turn from it (two_robots: the car
    turned 90 deg at acquisition while its heading stayed at -18 deg; every face was then rejected
    and the rectangle judged across the wrong axes for 10 s)."""
    from robust_tracker.perception.leader_shape import LeaderShape
    shape = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=math.radians(-18.0))
    turned = math.radians(80.0)
    centre = (2.0, 0.0)
    velocity = (0.7 * math.cos(turned), 0.7 * math.sin(turned))
    for _ in range(3):
        shape.measure(_rectangle_view(centre, turned, 0.40, 0.22, (0.0, 0.0)), (0.0, 0.0), centre, velocity)
    assert abs(math.remainder(shape.heading - turned, math.pi)) < math.radians(5.0), math.degrees(shape.heading)
    # a motion within max_turn of the heading does not restart it: a face of something else merged
    # into the view (more than max_turn off) is still ignored
    shape = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
    for _ in range(3):
        shape.measure(_rectangle_view(centre, math.radians(40.0), 0.40, 0.22, (0.0, 0.0)), (0.0, 0.0), centre,
                      (0.7, 0.1))
    assert abs(shape.heading) < math.radians(1.0), math.degrees(shape.heading)


def test_a_person_with_one_leg_hidden_is_placed_behind_it(config):
    """A person (two-leg detections teach the leg size and separation): a scan that shows one leg,
    with the other where the prediction puts it in that leg's shadow, places the person half the
    separation behind the visible leg along the ray; one showing a leg off to the side of the
    prediction keeps that leg's centre with a cut measurement's noise."""
    from robust_tracker.perception.leader_shape import LeaderShape, LeaderView
    cfg = config.tracker
    shape = LeaderShape(cfg, config.shape, config.gate.max_width, heading=0.0)
    empty = (np.zeros(2), np.zeros(2))
    for _ in range(6):
        shape.measure(LeaderView(2.0, 0.0, ((2.0, 0.11), (2.0, -0.11)), empty, True, True, 0.0, 0.0, True),
                      (0.0, 0.0), (2.0, 0.0), (0.4, 0.0))
        shape.measure(LeaderView(2.0, 0.11, ((2.0, 0.11),), empty, True, True, 0.12, 1.94, True),
                      (0.0, 0.0), (2.0, 0.0), (0.4, 0.0))
    assert shape.is_person
    # seen from the side (sensor at (2, -1.5)): the near leg at (2, -0.11), the other behind it
    x, y, noise = shape.measure(LeaderView(2.0, -0.11, ((2.0, -0.11),), empty, True, True, 0.12, 1.33, True),
                                (2.0, -1.5), (2.0, 0.0), (0.0, 0.4))
    assert (x, y) == pytest.approx((2.0, 0.0), abs=1e-6)
    assert noise[0] == pytest.approx(cfg.measurement_std ** 2)
    # the prediction beside the leg: the other leg is not in its shadow, just unseen
    x, y, noise = shape.measure(LeaderView(2.0, 0.11, ((2.0, 0.11),), empty, True, True, 0.12, 1.94, True),
                                (0.0, 0.0), (2.0, 0.0), (0.4, 0.0))
    assert (x, y) == (2.0, 0.11)
    assert noise[0] == pytest.approx((cfg.cut_std_factor * cfg.measurement_std) ** 2)


def _face_split(config, between):
    """The leader's view of a 0.42 m face 2 m ahead whose 5 middle beams return nothing but
    ``between`` ({beam offset: range}); returns the tracker's measurements as views."""
    from robust_tracker.perception.leader_tracker import LeaderTracker
    n, inc, amin = 360, math.radians(1.0), -math.pi
    ang = amin + inc * np.arange(n)
    r = np.full(n, np.inf)
    face = np.abs(ang) <= math.radians(6.0)
    r[face] = 2.0 / np.cos(ang[face])
    gap = np.flatnonzero(np.abs(ang) <= math.radians(2.5))
    r[gap] = np.inf
    for k, rk in between.items():
        r[gap[k]] = rk
    tracker = LeaderTracker(config)
    tracker.update(0.0, (0.0, 0.0, 0.0), r, amin, inc, 0.15, 8.0)
    meas, _, _ = tracker._measurements(r, amin, inc, 0.15, 8.0, (0.0, 0.0, 0.0), 0.1)
    return [tracker._view(m) for m in meas]


def test_a_group_is_seen_apart_only_through_a_farther_return(config):
    """Two pieces of one face that dropouts separate are a group not seen apart (a real lidar's
    dropouts on one body); a return from beyond them in between parts them (a person's legs)."""
    [dropouts] = _face_split(config, {})
    assert len(dropouts.legs) == 2 and not dropouts.seen_apart
    [through] = _face_split(config, {2: 4.0})
    assert len(through.legs) == 2 and through.seen_apart
    [out_of_range] = _face_split(config, {2: 9.0})         # beyond range_max: no return either
    assert not out_of_range.seen_apart


def test_a_body_broken_up_by_dropouts_stays_a_single_body(config):
    """A rigid leader whose face the dropouts split in a quarter of its scans is no longer a
    single_body (groups in more than shape.rigid_multi of them) but is one through the dropouts;
    groups seen apart (legs) are not, and neither is a person whatever lies behind its legs."""
    from robust_tracker.perception.leader_shape import LeaderShape, LeaderView
    empty = (np.zeros(2), np.zeros(2))
    centre = (2.0, 0.0)
    for apart in (False, True):
        shape = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
        for k in range(12):
            if k % 4:
                view = _rectangle_view(centre, 0.0, 0.44, 0.38, (0.0, 0.0))
            else:
                view = LeaderView(2.0, 0.0, ((2.0, 0.1), (2.0, -0.1)), empty, True, True, 0.0, 0.0, True,
                                  seen_apart=apart)
            shape.measure(view, (0.0, 0.0), centre, (0.4, 0.0))
        assert not shape.single_body and not shape.is_person
        assert shape.single_body_through_dropouts is not apart
    person = LeaderShape(config.tracker, config.shape, config.gate.max_width, heading=0.0)
    for _ in range(6):
        person.measure(LeaderView(2.0, 0.0, ((2.0, 0.11), (2.0, -0.11)), empty, True, True, 0.0, 0.0, True,
                                  seen_apart=False), (0.0, 0.0), centre, (0.4, 0.0))
        person.measure(LeaderView(2.0, 0.11, ((2.0, 0.11),), empty, True, True, 0.12, 1.94, True),
                       (0.0, 0.0), centre, (0.4, 0.0))
    assert person.is_person and not person.single_body_through_dropouts
