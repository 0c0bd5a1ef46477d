"""The leader tracker's scenario suite with ground truth (robust_tracker.perception.scenarios):
the simulator's ray-caster draws walls, boxes, pillars, the leader (Pioneer, 0.4 x 0.2 m robot,
walking person) and other movers; each scenario is scored against the ground truth and the
numbers are asserted here (bench/bench_detection.py prints the same table).

Targets of issue 11 asserted as they are, for every scenario with a leader and whatever its
size (Pioneer, 0.4 x 0.2 m robot, walking person): 0 scans locked on static structure, mean locked
error <= 50 mm and p95 <= 100 mm, lock held >= 95 % of the time the leader is in the gate and
visible, 0 wrong-target scans when a person crosses between the robots (also for other noise
seeds and a laser mounting off by 3 cm / 1 deg).
"""
import math

import pytest

from robust_tracker.perception import scenarios as S
from robust_tracker.perception.config import load_leader_follower_config
from robust_tracker.perception.leader_tracker import LeaderState
from robust_tracker.sim.laser import laser_config_from, load_laser_config, simulate_scan

NO_LEADER = {'corridor_no_leader', 'corridor_turn_no_leader', 'walls_box_no_leader'}
FORCED_CAPTURE = 'leader_vanishes_at_box'


def neato_laser():
    return laser_config_from(S.NEATO_LASER, 'NEATO_LASER')


@pytest.fixture(scope='module')
def results():
    config = load_leader_follower_config()
    lasers = {'sick': load_laser_config(), 'neato': neato_laser()}
    out = {}
    for scenario in S.default_suite():
        out[scenario.name] = S.run_scenario(scenario, config, lasers[scenario.laser], simulate_scan, seed=0)
    print('\n' + S.format_table([r for r, _ in out.values()]))
    return out, config


def test_the_suite_covers_the_issue(results):
    out, _ = results
    names = set(out)
    assert NO_LEADER <= names
    assert {'box_and_pillar', 'stop_and_go', 'crossing_person', 'short_occlusions', 'leaves_view',
            'neato_person_dropouts', FORCED_CAPTURE} <= names
    assert {'figure_eight_pioneer', 'figure_eight_small_robot', 'figure_eight_person'} <= names


def test_never_acquires_without_a_leader(results):
    out, _ = results
    for name in NO_LEADER:
        result, history = out[name]
        assert result.wrong_target == 0 and result.static_locks == 0, name
        assert all(e.state == LeaderState.SEARCHING for _, _, e, _ in history), name


def test_no_scan_locked_on_static_structure(results):
    out, _ = results
    for name, (result, _) in out.items():
        if name != FORCED_CAPTURE:
            assert result.static_locks == 0, (name, result)


def test_a_track_forced_onto_a_box_is_demoted(results):
    out, config = results
    result, history = out[FORCED_CAPTURE]
    period = history[1][0] - history[0][0]
    # the box holds the track for static_demote_time at most, then LOST (reason given) and never again
    assert 0 < result.static_locks <= int(round(config.tracker.static_demote_time / period)) + 1
    lost = [(t, e.event) for t, _, e, _ in history if e.event and e.event.current == LeaderState.LOST]
    assert len(lost) == 1 and 'static structure' in lost[0][1].reason
    assert all(e.state == LeaderState.LOST for t, _, e, _ in history if t >= lost[0][0])


def test_accuracy_and_lock_with_the_defaults(results):
    out, _ = results
    for name, (result, _) in out.items():
        if name in NO_LEADER or name == FORCED_CAPTURE:
            continue
        assert result.mean_error <= 0.05, (name, result)
        assert result.p95_error <= 0.10, (name, result)
        assert result.wrong_target == 0, (name, result)
        assert result.lock_rate >= 0.95, (name, result)
        assert result.time_to_acquire is not None and result.time_to_acquire <= 1.0, (name, result)


def test_the_configured_pioneer_seen_from_behind_is_placed_on_its_centre(results):
    """A Pioneer followed from behind never shows a side: its centre is placed from its back face
    and the configured leader's length (section ``leader:``), within a centimetre or so. As a
    square of its width it was 32-39 mm short in each of these scenarios."""
    out, _ = results
    for name in ('box_and_pillar', 'stop_and_go', 'crossing_person', 'short_occlusions'):
        result, _ = out[name]
        assert result.mean_error <= 0.015, (name, result)


def test_a_stopped_leader_keeps_its_track(results):
    out, config = results
    result, history = out['stop_and_go']
    stop = [(t, e) for t, _, e, _ in history if 9.0 <= t < 14.0]
    assert 14.0 - 9.0 > config.tracker.static_demote_time           # longer than the demotion time
    assert all(e.state == LeaderState.TRACKING and e.detected and e.track_id == 1 for _, e in stop)
    assert {e.track_id for _, _, e, _ in history if e.valid} == {1}


def test_the_leader_leaving_the_view_is_lost_after_lost_timeout(results):
    out, config = results
    result, history = out['leaves_view']
    period = history[1][0] - history[0][0]
    assert result.time_to_lost is not None
    assert config.tracker.lost_timeout - 1e-9 <= result.time_to_lost <= config.tracker.lost_timeout + 2 * period


def test_short_occlusions_keep_one_track(results):
    out, _ = results
    _, history = out['short_occlusions']
    assert {e.track_id for _, _, e, _ in history if e.valid} == {1}
    assert any(e.state == LeaderState.OCCLUDED for _, _, e, _ in history)
    assert not any(e.state == LeaderState.LOST for _, _, e, _ in history)


@pytest.mark.parametrize('offset', [(0.03, 0.03, 1.0), (-0.03, -0.03, -1.0)])
def test_a_mounting_error_of_3_cm_and_1_degree_keeps_the_lock(offset):
    """The issue measured a lock rate swinging between 0.00 and 0.73 for +-3 cm / +-1 deg of
    laser mounting; here the tracker is told a mounting that is off by that much (the scans are
    cast from the true one): still no static lock, no acquisition without a leader, the lock held,
    and no wrong-target scan when a person crosses."""
    from robust_tracker.perception.leader_tracker import LeaderTracker
    config = load_leader_follower_config()
    lasers = {'sick': load_laser_config(), 'neato': neato_laser()}
    dx, dy, dyaw = offset
    for scenario in S.default_suite():
        laser = lasers[scenario.laser]
        mx, my, myaw = laser.mount
        tracker = LeaderTracker(config, laser_mount=(mx + dx, my + dy, myaw + math.radians(dyaw)))
        result, history = S.run_scenario(scenario, config, laser, simulate_scan, seed=0, tracker=tracker)
        if scenario.name in NO_LEADER:
            assert all(e.state == LeaderState.SEARCHING for _, _, e, _ in history), scenario.name
            continue
        if scenario.name != FORCED_CAPTURE:
            assert result.static_locks == 0, (scenario.name, result)
            assert result.lock_rate >= 0.95, (scenario.name, result)
        if scenario.name != FORCED_CAPTURE:
            assert result.wrong_target == 0, (scenario.name, result)


def test_the_crossing_is_handled_whatever_the_noise(results):
    config = load_leader_follower_config()
    laser = load_laser_config()
    scenario = next(s for s in S.default_suite() if s.name == 'crossing_person')
    for seed in range(1, 5):
        result, _ = S.run_scenario(scenario, config, laser, simulate_scan, seed=seed)
        assert result.wrong_target == 0, (seed, result)
        assert result.lock_rate >= 0.95, (seed, result)


@pytest.mark.parametrize('name, size', [('figure_eight_pioneer', S.PIONEER),
                                        ('figure_eight_small_robot', S.SMALL_ROBOT)])
def test_the_leader_size_is_learnt_from_its_outline(results, name, size):
    """A rigid leader seen from behind and, in the turns, from the side: its rectangle (width
    across, length along its heading) is learnt within 3 cm whatever its size, which is what puts
    the centre of a 0.4 x 0.2 m robot seen from behind 0.2 m (not 0.1 m) behind its back face."""
    out, _ = results
    _, history = out[name]
    last = [e for _, _, e, _ in history if e.valid][-1]
    length, width = size
    assert last.width == pytest.approx(width, abs=0.03)
    assert last.length == pytest.approx(length, abs=0.03)


def test_a_person_crossing_never_feeds_the_leader(results):
    """While the person crosses between the robots (hiding the leader for a few scans), the leader
    track never moves towards the person: no detected scan is more than half the wrong-target
    distance (0.15 m) from the leader (measured: 0.12 m, a partial view of the Pioneer)."""
    out, _ = results
    _, history = out['crossing_person']
    errors = [math.hypot(e.position[0] - pose[0], e.position[1] - pose[1])
              for t, pose, e, _ in history if e.detected and (6.0 <= t <= 8.0 or 12.0 <= t <= 14.0)]
    assert errors and max(errors) <= 0.5 * S.WRONG_TARGET


# -- issue 25: a person crossing in front of, through and behind a walking leader -------------------
CROSSING_SEEDS = range(4)
CROSSING_LEADER_SPEEDS = (0.3, 0.5, 0.8)    # m/s, as in bench/bench_detection.py's crossing table


@pytest.fixture(scope='module')
def crossings():
    config = load_leader_follower_config()
    laser = load_laser_config()
    return {(scenario.name, seed): S.run_scenario(scenario, config, laser, simulate_scan, seed=seed)
            for scenario in S.crossing_suite(leader_speeds=CROSSING_LEADER_SPEEDS) for seed in CROSSING_SEEDS}


def test_the_crossing_suite_covers_places_and_speeds():
    names = {s.name for s in S.crossing_suite()}
    assert len(names) == 9
    assert {'crossing_in_front_0.8_0.5', 'crossing_through_0.8_0.5', 'crossing_behind_0.8_0.5'} <= names


def test_a_crossing_at_an_angle_drives_along_its_heading():
    """bench_detection.py --crossing-angles: the crosser meets the leader's path where the place
    says, at meet_time, and drives along ``angle``; a Pioneer crosser is a box."""
    square = S.crossing_scenario('through', 0.8)
    assert square.name == 'crossing_through_0.8_0.5' and square.shape == 'person'
    scenario = S.crossing_scenario('in_front', 1.0, leader_speed=0.5, angle=45.0, crosser='pioneer', shape='pioneer')
    assert scenario.name == 'crossing_in_front_1.0_0.5_pioneer_pioneer_45' and scenario.shape == 'pioneer'
    (meet,), legs = scenario.movers(9.0)
    (later,), _ = scenario.movers(10.0)
    assert not legs
    assert meet[0] == pytest.approx(scenario.leader(9.0)[0] + S.CROSSING_PLACES['in_front']) and meet[1] == 0.0
    assert (later[0] - meet[0], later[1] - meet[1]) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    assert later[2] == pytest.approx(math.pi / 4)


def test_a_person_crossing_the_leader_never_takes_its_track(crossings):
    """Every wrong-target scan counted: 108 runs (in front of, through and behind a leader walking
    0.3, 0.5 and 0.8 m/s; crossers at 0.5, 0.8, 1.2 m/s; 4 noise seeds). Before the merge handling
    (LeaderTracker._merged) the 0.8 m/s crosser through a leader walking 0.5 m/s took the track in 4
    of 4 seeds; before the merge partner was remembered, 4 runs had 56 wrong-target scans (0.8 m/s
    through a leader walking 0.3 m/s: 26 scans in 2 seeds, and a second track)."""
    wrong = {key: result.wrong_target for key, (result, _) in crossings.items()}
    assert not any(wrong.values()), {k: v for k, v in wrong.items() if v}
    for key, (_, history) in crossings.items():
        t, pose, estimate, _ = history[-1]
        assert estimate.valid and math.hypot(estimate.position[0] - pose[0], estimate.position[1] - pose[1]) < 0.3, key
        assert len({e.track_id for _, _, e, _ in history if e.track_id}) == 1, key



@pytest.mark.parametrize('leader_speed', [0.3, 0.6])
def test_a_robot_driving_beside_a_person_never_takes_its_track(leader_speed):
    """A Pioneer crossing at 45 deg and 0.5 m/s drives beside a walking person leader for seconds
    (0.57-0.69 m away, its velocity within velocity_gate of the person's) and hides it from the
    follower, crossing 0.7 m in front of it. Before a cluster wider than a leg beyond group_radius
    of a person counted as another body, the Pioneer took the track (32-65 wrong-target scans)."""
    config = load_leader_follower_config()
    for seed in range(2):
        scenario = S.crossing_scenario('in_front', 0.5, leader_speed=leader_speed, angle=45.0, crosser='pioneer')
        result, history = S.run_scenario(scenario, config, load_laser_config(), simulate_scan, seed=seed)
        assert result.wrong_target == 0, (seed, result.row())
        assert len({e.track_id for _, _, e, _ in history if e.track_id}) == 1, seed

@pytest.mark.parametrize('leader_speed', [0.2, 0.3, 0.4])
def test_a_slow_leader_keeps_its_track_while_a_crosser_walks_through_it(leader_speed):
    """A crosser at 0.5 or 0.8 m/s through a person leader walking 0.2-0.4 m/s: their returns stay
    merged longer than object_timeout, and in 7 of these 24 runs the track ended up following the
    crosser for 26-31 scans (the crosser's object forgotten in the merge and its returns taken by new
    objects without a velocity; the crosser's leg grouped with the leader's; the crosser's object
    handed the leader's own return by the nearest-neighbour association). Now no wrong-target scan,
    one track."""
    config = load_leader_follower_config()
    laser = load_laser_config()
    for crosser_speed in (0.5, 0.8):
        scenario = S.crossing_scenario('through', crosser_speed, leader_speed=leader_speed)
        for seed in CROSSING_SEEDS:
            result, history = S.run_scenario(scenario, config, laser, simulate_scan, seed=seed)
            assert result.wrong_target == 0, (scenario.name, seed, result.row())
            assert len({e.track_id for _, _, e, _ in history if e.track_id}) == 1, (scenario.name, seed)


def test_a_change_of_the_object_under_the_track_is_reported(results):
    """The forced capture: the leader vanishes at a box, the track moves onto it (reported as a
    possible identity switch) and is lost switch_demote_time later."""
    out, config = results
    _, history = out[FORCED_CAPTURE]
    reported = [(t, e) for t, _, e, _ in history if e.identity]
    assert reported and 'never seen moving' in reported[0][1].identity
    t_switch = reported[0][0]
    lost = next(t for t, _, e, _ in history if e.event is not None and e.event.current == LeaderState.LOST)
    assert lost - t_switch == pytest.approx(config.tracker.switch_demote_time, abs=0.11)



@pytest.mark.parametrize('gap', [0.38, 0.40, 0.44])
@pytest.mark.parametrize('speed', [0.2, 0.3, 0.5, 0.8])
def test_a_leader_vanishing_close_in_front_of_a_box_hands_it_no_track(speed, gap):
    """The forced capture with the leader vanishing nearer the box it hid (centre to centre
    ``gap``; 0.37 m is touching), at several speeds. Two defects kept the track on the box:
    - the box's face lay within the object association's reach of the leader's last returns and
      continued the leader's object, seen moving, so the track sat on it as on a leader that
      stopped and was never lost (0.38-0.40 m at 0.2-0.5 m/s; the DDS test of leader_follower_node
      failed so when its scans came late). The box is what the leader hid
      (LeaderTracker._uncovered): another object;
    - after the switch demotion, the leader's own object, fed the box's returns since the switch
      on top of the leader's positions before it, was re-acquired as a mover at once (0.44 m at
      0.2 m/s, the suite's own speed 0.4 m/s at 0.39 m). It now goes with the track.
    The switch is reported, the track lost switch_demote_time later, and nothing acquired again."""
    box_x = 3.95
    vanish = 1.0 + (box_x - gap - 1.5) / speed
    scenario = S.Scenario('leader_vanishes_close_to_box', 'vanishes %.2f m before the box' % gap, vanish + 4.0,
                          ego=lambda t: (0.0, 0.0, 0.0),
                          leader=lambda t: (1.5 + speed * min(max(t - 1.0, 0.0), vanish - 1.0), 0.0, 0.0),
                          walls=S._room(-2.0, -3.0, 12.0, 3.0), boxes=((box_x, 0.0, 0.0, 0.3, 0.3),),
                          hidden=lambda t: t >= vanish)
    config = load_leader_follower_config()
    _, history = S.run_scenario(scenario, config, load_laser_config(), simulate_scan, seed=0)
    reported = [(t, e) for t, _, e, _ in history if e.identity]
    assert reported and 'never seen moving' in reported[0][1].identity
    lost = [t for t, _, e, _ in history if e.event is not None and e.event.current == LeaderState.LOST]
    assert len(lost) == 1 and lost[0] - vanish <= config.tracker.switch_demote_time + 0.35
    assert all(e.state == LeaderState.LOST for t, _, e, _ in history if t >= lost[0])


@pytest.mark.parametrize('shape', ['person', 'pioneer'])
def test_the_follower_stops_behind_a_leader_stopped_at_the_path_end(shape):
    """A leader at 1.0 m/s reaches the crossing scenario's path end, 2 m from the wall, and
    stands there for 2.5 s. The simulated follower stops gap behind it; before, it drove on into
    the standing leader (the scenario's ego followed the clamped path to its end), its legs fell
    behind the laser and the track was re-found on the wall: 89 of 96 such runs ended off the
    leader, read at first as a tracker defect."""
    scenario = S.crossing_scenario('behind', 0.5, leader_speed=1.0, shape=shape)
    t_end = scenario.duration - 0.1
    gap = math.hypot(*(a - b for a, b in zip(scenario.leader(t_end)[:2], scenario.ego(t_end)[:2])))
    assert gap == pytest.approx(1.5, abs=1e-6)
    result, history = S.run_scenario(scenario, load_leader_follower_config(), load_laser_config(),
                                     simulate_scan, seed=0)
    assert result.wrong_target == 0, result.row()
    t, pose, estimate, _ = history[-1]
    assert estimate.state == LeaderState.TRACKING and estimate.detected
    assert math.hypot(estimate.position[0] - pose[0], estimate.position[1] - pose[1]) < 0.1

HIDDEN_AT = 4.0        # s, the crossing robot below is hidden from here for 0.4 s


def crossing_robot(shape, stop_after=None, pillar_aside=None):
    """A robot leader crossing 2 m in front of a standing ego at 0.6 m/s, hidden for 0.4 s at
    HIDDEN_AT (its dark body: no return). ``stop_after``: it stops that long after it was hidden;
    ``pillar_aside``: when it is hidden, a pillar no scan saw before appears this far behind its
    path (seen from the ego), 0.1 m back along it: a surface it hid coming into view, as on the
    real datmo_two_robots at scan 106."""
    path = S._Path([(2.0, -2.0), (2.0, 2.5)])
    speed = S._ramp(0.6, start=1.0, stop=None if stop_after is None else HIDDEN_AT + stop_after)
    lead = lambda t: path(speed(t))             # noqa: E731

    def movers(t):
        if pillar_aside is None or t < HIDDEN_AT:
            return (), ()
        x, y, _ = lead(HIDDEN_AT)
        return (), [(x + pillar_aside, y - 0.1, 0.08)]
    return S.Scenario('crossing_robot', 'a %s crossing, hidden 0.4 s' % shape, 9.0, ego=lambda t: (0.0, 0.0, 0.0),
                      leader=lead, shape=shape, walls=S._room(-2.0, -3.0, 6.0, 3.0), movers=movers,
                      hidden=lambda t: HIDDEN_AT <= t < HIDDEN_AT + 0.4)


@pytest.mark.parametrize('shape', ['pioneer', 'small_robot'])
def test_a_return_a_stopped_leader_cannot_reach_does_not_take_the_track(shape):
    """A pillar appears 0.6 m beside the hidden robot's path: the filter's gate, grown while it is
    unseen, reaches it, and before the stopped-leader reach test (LeaderTracker._out_of_reach_when_still)
    the track moved onto it after 0.2 s and sat there for 10 scans until the switch demotion. Now
    it waits and re-finds the robot when it reappears."""
    result, history = S.run_scenario(crossing_robot(shape, pillar_aside=0.6), load_leader_follower_config(),
                                     load_laser_config(), simulate_scan, seed=0)
    assert result.wrong_target == 0 and result.lock_rate == 1.0, result.row()
    assert len({e.track_id for _, _, e, _ in history if e.track_id}) == 1
    assert not [e.identity for _, _, e, _ in history if e.identity]


@pytest.mark.parametrize('stop_after', [0.0, 0.2])
@pytest.mark.parametrize('shape', ['pioneer', 'small_robot'])
def test_a_leader_that_stops_while_hidden_keeps_its_track(shape, stop_after):
    """The same robot stopping while it is hidden, and waiting: where it reappears is on its path
    within what its speed carried it, so it is re-found and held standing still."""
    result, history = S.run_scenario(crossing_robot(shape, stop_after=stop_after), load_leader_follower_config(),
                                     load_laser_config(), simulate_scan, seed=0)
    assert result.wrong_target == 0 and result.lock_rate == 1.0, result.row()
    assert len({e.track_id for _, _, e, _ in history if e.track_id}) == 1
    t, pose, estimate, _ = history[-1]
    assert estimate.state == LeaderState.TRACKING and estimate.detected
    assert math.hypot(estimate.position[0] - pose[0], estimate.position[1] - pose[1]) < 0.1


def rplidar_laser():
    return laser_config_from(S.RPLIDAR_LASER, 'RPLIDAR_LASER')


def vehicle_run(scene, shape, dropout, seed):
    scenario = next(s for s in S.vehicle_suite(shape, dropout) if s.name == scene)
    return S.run_scenario(scenario, load_leader_follower_config(), rplidar_laser(), simulate_scan, seed=seed)


def losses(history):
    return [e.event.reason for _, _, e, _ in history if e.event is not None and e.event.current == LeaderState.LOST]


# (scene, leader, dropout, seed, static-lock scans before): a leader changing lane and driving out of
# the tracking range ahead of a slower ego. Before the range rule (LeaderTracker._gone_out_of_range)
# the unseen track's gate, growing from where the filter stopped extrapolating, swept up the
# furniture beside the lane and sat there; the first four also fail with the rule alone disabled
PULLED_AWAY = [('pulls_away_0.5_1.0', 'pioneer', 0.5, 2, 35), ('pulls_away_0.5_1.0', 'pioneer', 0.4, 1, 8),
               ('pulls_away_0.4_1.2', 'small_robot', 0.5, 3, 52), ('pulls_away_0.4_1.2', 'small_robot', 0.5, 4, 64),
               ('pulls_away_0.4_1.2', 'small_robot', 0.5, 0, 11), ('pulls_away_0.4_1.2', 'pioneer', 0.5, 0, 6)]


@pytest.mark.parametrize('scene, shape, dropout, seed, before', PULLED_AWAY)
def test_a_leader_driving_out_of_range_is_lost_not_swapped_for_furniture(scene, shape, dropout, seed, before):
    result, history = vehicle_run(scene, shape, dropout, seed)
    assert result.static_locks == 0 and result.wrong_target == 0, (before, result.row())
    assert any(reason.startswith('left the tracking range') for reason in losses(history)), losses(history)
    assert result.time_to_acquire is not None and result.time_to_acquire <= 1.0, result.row()


# (scene, leader, dropout, seed, static-lock scans with the acquisition's static test counting only
# scans that had a leader): once the leader is gone there are none, and a piece of furniture whose
# centroid drifted with the dropouts was acquired as the new leader. Every scan counts now
# (ScanMemory.static without with_leader)
REACQUIRED = [('pulls_away_0.4_1.2', 'pioneer', 0.5, 4, 4), ('pulls_away_0.4_1.2', 'pioneer', 0.5, 0, 2),
              ('pulls_away_0.4_1.2', 'pioneer', 0.4, 2, 3), ('pulls_away_0.4_1.2', 'small_robot', 0.5, 1, 5),
              # the wall beside the lane with furniture in front of it, acquired when the free-space
              # test ignored every beam that ended short of a point (not only those the mover can
              # have ended on: ScanMemory.entered)
              ('pulls_away_0.4_1.2', 'pioneer', 0.4, 5, 6)]


@pytest.mark.parametrize('scene, shape, dropout, seed, before', REACQUIRED)
def test_furniture_is_not_acquired_after_the_leader_is_gone(scene, shape, dropout, seed, before):
    result, history = vehicle_run(scene, shape, dropout, seed)
    assert result.static_locks == 0 and result.wrong_target == 0, (before, result.row())
    lost = [t for t, _, e, _ in history if e.event is not None and e.event.current == LeaderState.LOST]
    assert lost, 'the leader never left the range'
    assert not [t for t, _, e, _ in history if t > lost[-1] and e.state == LeaderState.TRACKING]


@pytest.mark.parametrize('shape', ['pioneer', 'small_robot'])
def test_the_vehicle_suite_never_locks_static_structure(shape):
    """Every scene of the vehicle suite, half the returns lost: no scan on static structure, locks
    off the leader only on the parallel drive's second vehicle (a vehicle ahead too), and the leader
    acquired within 1 s wherever it is the only vehicle."""
    for scenario in S.vehicle_suite(shape, 0.5):
        result, _ = S.run_scenario(scenario, load_leader_follower_config(), rplidar_laser(), simulate_scan, seed=0)
        assert result.static_locks == 0, result.row()
        if not scenario.name.startswith('parallel'):
            assert result.wrong_target == 0, result.row()
            assert result.time_to_acquire is not None and result.time_to_acquire <= 1.0, result.row()


# (scene, leader, dropout, seed, seconds to acquire before): a small robot driving away from the ego
# at twice its speed, half its returns lost. Free space judged it static (ScanMemory.entered counted
# the earlier beams that ended on its own body as having seen its places blocked), and after such a
# verdict the object stays unaccepted for tracker.acquire_window
RECEDING = [('pulls_away_0.5_1.0', 'small_robot', 0.5, 0, 1.83), ('pulls_away_0.3_0.6', 'small_robot', 0.5, 4, 4.17)]


@pytest.mark.parametrize('scene, shape, dropout, seed, before', RECEDING)
def test_a_leader_driving_away_is_judged_moving_through_dropouts(scene, shape, dropout, seed, before):
    result, _ = vehicle_run(scene, shape, dropout, seed)
    assert result.time_to_acquire is not None and result.time_to_acquire <= 0.5, (before, result.row())
    assert result.wrong_target == 0, result.row()
