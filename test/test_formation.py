"""The formation core (robust_tracker.reference.formation) and its slot-error metrics
(robust_tracker.evaluate.formation): rigid-body slots, inner/outer speeds on a circle,
infeasible slot paths reported, bad input refused."""
import math

import numpy as np
import pytest
import yaml

from robust_tracker.config import config_path
from robust_tracker.evaluate.formation import (default_settling_time, draw_formation_figure,
                                               formation_summary, slot_error, slot_error_metrics)
from robust_tracker.evaluate.metrics import MetricsError
from robust_tracker.reference.formation import (Formation, FormationError, SlotLimits,
                                                check_feasibility, formation_from_offsets,
                                                load_formation, load_slot_limits, plan_formation,
                                                slot_positions, slot_trajectories)
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory
from robust_tracker.sim.robot import load_robot_limits

FORMATION_PATHS = config_path('formation_trajectories.yaml')
WIDE = SlotLimits(100.0, 100.0, 1000.0, 1000.0)     # nothing but the forward speed can fail


def circle(radius=1.0, speed=0.3, duration=10.0, period=0.05, t0=0.0):
    """Counter-clockwise circle about (0, radius), starting at the origin heading +x."""
    t = np.arange(0.0, duration + 1e-9, period)
    angle = speed * t / radius
    return Trajectory('circle', t0 + t, radius * np.sin(angle), radius - radius * np.cos(angle),
                      angle)


def segment_speeds(trajectory):
    t = trajectory.t
    _, _, _, v, w = trajectory.sample(0.5 * (t[:-1] + t[1:]))
    return np.asarray(v), np.asarray(w)


@pytest.fixture(scope='module')
def diamond():
    return load_formation('diamond_1m')


@pytest.fixture(scope='module')
def pioneer():
    return load_slot_limits(load_robot_limits())


# ---------------------------------------------------------------------------------------------
# the formation file
# ---------------------------------------------------------------------------------------------
def test_diamond_1m_is_a_square_of_1_m_sides_centred_on_the_path(diamond):
    assert diamond.names == ('robot_0', 'robot_1', 'robot_2', 'robot_3')
    offsets = np.array([(s.along, s.left) for s in diamond.slots])
    assert np.allclose(offsets.mean(axis=0), 0.0)
    sides = [math.dist(offsets[k], offsets[(k + 1) % 4]) for k in range(4)]
    assert sides == pytest.approx([1.0] * 4, abs=1e-4)
    assert math.dist(offsets[0], offsets[2]) == pytest.approx(math.sqrt(2.0), abs=1e-4)
    assert diamond.min_separation()[0] == pytest.approx(1.0, abs=1e-4)


def test_slot_limits_come_from_the_robot_file_times_the_fraction():
    robot = load_robot_limits()
    with open(config_path('formations.yaml'), encoding='utf-8') as handle:
        section = yaml.safe_load(handle)['feasibility']
    limits = load_slot_limits(robot)
    fraction = section['limit_fraction']
    assert limits.max_linear_velocity == pytest.approx(fraction * robot.max_linear_velocity)
    assert limits.max_angular_acceleration == pytest.approx(fraction * robot.max_angular_acceleration)
    assert limits.min_forward_speed == section['min_forward_speed']
    assert limits.footprint_radius == robot.footprint_radius


# ---------------------------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize('name, config_file', [('circle', None), ('figure_eight', None),
                                               ('sinusoid', FORMATION_PATHS)])
def test_slots_keep_a_rigid_shape_on_curves(diamond, name, config_file):
    reference = builtin_trajectory(name, config_file)
    offsets = np.array([(s.along, s.left) for s in diamond.slots])
    slots = slot_trajectories(reference, diamond)
    queries = np.linspace(reference.t[0], reference.t[-1], 997)   # between the nodes too
    for t in (None, queries):
        xs, ys = slot_positions(reference, diamond, t)
        for j in range(4):
            for k in range(j):
                d = np.hypot(xs[j] - xs[k], ys[j] - ys[k])
                assert np.max(np.abs(d - math.dist(offsets[j], offsets[k]))) < 1e-9
    # the slot trajectories hold those points at the nodes; between them their chords stay
    # within a millimetre of the rigid shape
    sampled = [slots[n].sample(queries)[:2] for n in diamond.names]
    for j in range(4):
        assert np.array_equal(slots[diamond.names[j]].t, reference.t)
        for k in range(j):
            d = np.hypot(sampled[j][0] - sampled[k][0], sampled[j][1] - sampled[k][1])
            assert np.max(np.abs(d - math.dist(offsets[j], offsets[k]))) < 1e-3
    # the centroid of the diamond is the path point
    assert np.allclose(xs.mean(axis=0), reference.sample(queries)[0], atol=1e-12)


@pytest.mark.parametrize('d', [0.3, 0.7071])
def test_inner_slot_slows_down_and_outer_speeds_up_on_a_circle(d):
    radius, speed = 1.0, 0.3
    reference = circle(radius, speed)
    formation = formation_from_offsets('three', ['inner', 'centre', 'outer', 'ahead'],
                                       [(0.0, d), (0.0, 0.0), (0.0, -d), (d, 0.0)])
    slots = slot_trajectories(reference, formation)
    kappa = 1.0 / radius
    expected = {'inner': speed * (1.0 - d * kappa), 'centre': speed,
                'outer': speed * (1.0 + d * kappa), 'ahead': speed * math.hypot(1.0, d * kappa)}
    for name, value in expected.items():
        v, w = segment_speeds(slots[name])
        # chords of a 0.05 s tabulation: relative error (omega dt)^2 / 24 ~ 1e-5
        assert np.allclose(v, value, rtol=1e-4), (name, v.min(), v.max(), value)
        assert np.allclose(w, speed * kappa, rtol=1e-4), name     # one rigid body: one turn rate
    # headings along each slot's own motion, so a unicycle can drive it: the slot ahead leans
    # into the turn by atan(d kappa)
    assert slots['inner'].initial_pose() == pytest.approx((0.0, d, 0.0), abs=1e-9)
    # (from the tabulated chords: within (omega dt)^2 of the exact angle)
    assert slots['ahead'].initial_pose() == pytest.approx((d, 0.0, math.atan(d * kappa)), abs=1e-5)
    # within the Pioneer's limits; only 0.3 m apart the robots (radius 0.25 m) would collide
    found = check_feasibility(reference, formation, load_slot_limits(load_robot_limits()))
    assert {v.quantity for v in found} == ({'separation'} if d < 0.5 else set())


def test_slot_paths_keep_absolute_stamps():
    reference = circle(t0=1.7e9)
    formation = formation_from_offsets('pair', ['a', 'b'], [(0.0, 0.5), (0.0, -0.5)])
    slots = slot_trajectories(reference, formation)
    for trajectory in slots.values():
        assert np.array_equal(trajectory.t, reference.t) and trajectory.timed
        assert trajectory.start_pose is None
    v, _ = segment_speeds(slots['a'])
    assert np.allclose(v, 0.15, rtol=1e-3)


# ---------------------------------------------------------------------------------------------
# feasibility
# ---------------------------------------------------------------------------------------------
def test_formation_scale_paths_are_feasible_for_the_pioneer(diamond, pioneer):
    for name in ('sinusoid', 'circle'):
        plan = plan_formation(builtin_trajectory(name, FORMATION_PATHS), diamond, pioneer)
        assert plan.feasible, [str(v) for v in plan.violations]


def test_builtin_sinusoid_is_reported_infeasible_for_the_side_slots(diamond, pioneer):
    """The package's sinusoid turns on 0.456 m at its crests: the side robots, 0.7071 m off the
    path, would have to reverse there; the front and back ones can follow."""
    reference = builtin_trajectory('sinusoid')
    plan = plan_formation(reference, diamond, pioneer)
    assert plan.infeasible_slots() == ('robot_1', 'robot_3')
    forward = {v.slot: v for v in plan.violations if v.quantity == 'forward_speed'}
    assert set(forward) == {'robot_1', 'robot_3'}
    amplitude, wavelength = 0.5, 3.0
    crest_radius = 1.0 / (amplitude * (2.0 * math.pi / wavelength) ** 2)
    for name, violation in forward.items():
        assert violation.value < 0.0 and violation.limit == 0.0
        # the worst sample is at a crest on the slot's side, where it drives v (1 - d kappa)
        ref_x, ref_y, _, v, _ = reference.sample(reference.t[0] + violation.time)
        assert abs(ref_y - 1.0) == pytest.approx(amplitude, abs=0.01)
        assert (ref_y - 1.0 > 0) == (name == 'robot_3')       # a crest turns right: left is outside
        assert violation.value == pytest.approx(v * (1.0 - 0.7071 / crest_radius), abs=0.01)
        text = str(violation)
        assert name in text and 'forward speed' in text and 'inner side' in text
        assert 'radius 0.46 m' in text and 't = ' in text
        assert 0.0 <= violation.first_time <= violation.time <= violation.last_time <= reference.duration
    # never altered: the infeasible slot paths are still the rigid-body points
    xs, ys = slot_positions(reference, diamond)
    assert np.array_equal(plan.slots['robot_1'].x, xs[1])


def test_speed_turn_rate_and_acceleration_limits_are_reported():
    reference = circle(radius=1.0, speed=0.3)
    formation = formation_from_offsets('wide', ['far_out', 'centre'], [(0.0, -3.0), (0.0, 0.0)])
    limits = SlotLimits(0.9, 0.25, 0.3, 1.0)
    violations = {(v.slot, v.quantity): v for v in check_feasibility(reference, formation, limits)}
    # far_out drives 0.3 (1 + 3) = 1.2 m/s > 0.9; both turn at 0.3 rad/s > 0.25
    assert violations[('far_out', 'linear_velocity')].value == pytest.approx(1.2, rel=1e-3)
    assert violations[('far_out', 'angular_velocity')].value == pytest.approx(0.3, rel=1e-3)
    assert violations[('centre', 'angular_velocity')].limit == 0.25
    assert ('centre', 'linear_velocity') not in violations
    # a speed step inside the path: v jumps 0.3 -> 0.6 m/s between two 0.05 s segments
    t = np.arange(0.0, 4.0001, 0.05)
    x = np.where(t <= 2.0, 0.3 * t, 0.6 + 0.6 * (t - 2.0))
    step = Trajectory('step', t, x, np.zeros_like(t), np.zeros_like(t))
    single = formation_from_offsets('one', ['robot'], [(0.0, 0.0)])
    [violation] = check_feasibility(step, single, SlotLimits(1.0, 1.0, 0.3, 1.0))
    assert violation.quantity == 'linear_acceleration' and violation.count == 1
    assert violation.value == pytest.approx(0.3 / 0.05, rel=1e-6)
    assert violation.time == pytest.approx(2.0)


def test_overlapping_slots_are_reported():
    formation = formation_from_offsets('tight', ['a', 'b'], [(0.0, 0.2), (0.0, -0.2)])
    violations = check_feasibility(circle(), formation, load_slot_limits(load_robot_limits()))
    [separation] = [v for v in violations if v.quantity == 'separation']
    assert separation.value == pytest.approx(0.4) and separation.limit == pytest.approx(0.5)
    assert 'overlap' in str(separation)


def test_turning_in_place_is_infeasible_for_side_slots_not_a_crash():
    """A degenerate formation path: half a turn on a circle of 1 mm (about 3 mm of travel)."""
    t = np.linspace(0.0, 10.0, 201)
    angle = np.linspace(0.0, math.pi, 201)
    reference = Trajectory('spin', t, 1e-3 * np.sin(angle), 1e-3 * (1.0 - np.cos(angle)), angle)
    formation = formation_from_offsets('pair', ['left', 'right'], [(0.0, 0.5), (0.0, -0.5)])
    violations = check_feasibility(reference, formation, WIDE)
    assert {(v.slot, v.quantity) for v in violations} == {('left', 'forward_speed')}


def test_a_reversing_formation_drives_its_slots_backwards_in_formation():
    t = np.arange(0.0, 5.0001, 0.05)
    reference = Trajectory('back', t, -0.2 * t, np.zeros_like(t), np.zeros_like(t))
    formation = formation_from_offsets('pair', ['a', 'b'], [(0.5, 0.0), (0.0, 0.5)])
    slots = slot_trajectories(reference, formation)
    for trajectory in slots.values():
        v, _ = segment_speeds(trajectory)
        assert np.allclose(v, -0.2) and np.allclose(trajectory.headings, 0.0)
    assert not check_feasibility(reference, formation, WIDE, slots)


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize('names, offsets, words', [
    ([], [], 'no slots'),
    (['a'], [(float('nan'), 0.0)], 'finite'),
    (['a'], [(0.0, float('inf'))], 'finite'),
    (['a', 'a'], [(0.0, 1.0), (0.0, -1.0)], 'duplicate slot name'),
    (['a', 'b'], [(0.5, 0.5), (0.5, 0.5)], 'same offset'),
    (['1robot'], [(0.0, 0.0)], 'ROS name'),
    (['a'], [(0.0,)], '(along, left)'),
    (['a', 'b'], [(0.0, 0.0)], '2 names but 1 offsets'),
])
def test_bad_formations_are_refused_with_the_reason(names, offsets, words):
    with pytest.raises(FormationError) as error:
        formation_from_offsets('bad', names, offsets)
    assert words in str(error.value)


def test_bad_paths_and_files_are_refused(diamond, tmp_path):
    untimed = Trajectory.from_path('geometric', [0.0, 1.0, 2.0], [0.0, 0.0, 0.0])
    with pytest.raises(FormationError, match='untimed'):
        slot_trajectories(untimed, diamond)
    with pytest.raises(FormationError, match='Trajectory'):
        slot_trajectories('circle', diamond)
    with pytest.raises(FormationError, match='Formation'):
        slot_trajectories(circle(), [(0.0, 1.0)])
    with pytest.raises(FormationError, match='unknown formation'):
        load_formation('pentagon')
    bad = tmp_path / 'formations.yaml'
    bad.write_text('formations:\n  f:\n    slots:\n      - {name: a, along: 0.0, left: .nan}\n')
    with pytest.raises(ValueError, match='finite'):
        load_formation('f', str(bad))
    bad.write_text('formations:\n  f:\n    slots: []\n')
    with pytest.raises(FormationError, match='no slots'):
        load_formation('f', str(bad))
    with pytest.raises(FormationError, match=r'must be in \(0, 1\]'):
        SlotLimits.from_robot_limits(load_robot_limits(), fraction=1.5)
    with pytest.raises(FormationError, match='>= 0'):
        SlotLimits(-1.0, 1.0, 1.0, 1.0)
    with pytest.raises(FormationError, match='not a Slot'):
        Formation('f', ((0.0, 1.0),))


# ---------------------------------------------------------------------------------------------
# slot-error metrics
# ---------------------------------------------------------------------------------------------
def test_settling_time_is_the_configured_one():
    with open(config_path('formations.yaml'), encoding='utf-8') as handle:
        assert default_settling_time() == yaml.safe_load(handle)['metrics']['settling_time']


def test_slot_error_is_the_distance_to_the_slot_at_the_same_time():
    slot = circle()
    t = np.arange(0.0, 10.0, 0.1)
    x, y, theta, _, _ = slot.sample(t)
    assert np.max(slot_error(t, x, y, slot)) < 1e-12
    # 40 mm to the left of the slot all the time; 0.3 m off during the first 2 s
    offset = np.where(t < 2.0, 0.3, 0.04)
    px, py = x - offset * np.sin(theta), y + offset * np.cos(theta)
    assert slot_error(t, px, py, slot) == pytest.approx(offset, abs=1e-12)
    metrics = slot_error_metrics(t, px, py, slot, settling_time=2.0)
    assert metrics['slot_error_rms_m'] == pytest.approx(0.04, abs=1e-12)
    assert metrics['slot_error_max_m'] == pytest.approx(0.04, abs=1e-12)
    assert metrics['samples'] == int(np.sum((t >= 2.0) & (t <= 10.0)))
    everything = slot_error_metrics(t, px, py, slot, settling_time=0.0)
    assert everything['slot_error_max_m'] == pytest.approx(0.3)
    # being late on the slot's own path counts: 1 s behind at 0.3 m/s on a 1 m circle
    late = slot.sample(np.maximum(t - 1.0, 0.0))
    lag = slot_error_metrics(t, late[0], late[1], slot, settling_time=2.0)
    assert lag['slot_error_rms_m'] == pytest.approx(2.0 * math.sin(0.15), rel=1e-3)
    summary = formation_summary([('robot_0', metrics), ('robot_1', lag)])
    assert summary == {'robots': [
        {'name': 'robot_0', 'slot_error_rms_m': metrics['slot_error_rms_m'],
         'slot_error_max_m': metrics['slot_error_max_m']},
        {'name': 'robot_1', 'slot_error_rms_m': lag['slot_error_rms_m'],
         'slot_error_max_m': lag['slot_error_max_m']}]}


def test_slot_error_metrics_refuse_bad_samples():
    slot = circle()
    t = np.arange(0.0, 10.0, 0.1)
    x, y, _, _, _ = slot.sample(t)
    with pytest.raises(MetricsError, match='no sample'):
        slot_error_metrics(t[:10], x[:10], y[:10], slot, settling_time=5.0)
    bad = x.copy()
    bad[3] = float('nan')
    with pytest.raises(MetricsError, match='NaN'):
        slot_error_metrics(t, bad, y, slot)
    with pytest.raises(MetricsError, match='same length'):
        slot_error(t, x[:-1], y, slot)
    with pytest.raises(MetricsError, match='settling_time'):
        slot_error_metrics(t, x, y, slot, settling_time=-1.0)
    with pytest.raises(MetricsError, match='untimed'):
        slot_error(t, x, y, Trajectory.from_path('p', [0.0, 1.0], [0.0, 0.0]))


def test_formation_figure_is_written(tmp_path, diamond):
    pytest.importorskip('matplotlib')
    reference = builtin_trajectory('circle', FORMATION_PATHS)
    slots = slot_trajectories(reference, diamond)
    t = np.arange(0.0, reference.duration, 0.1)
    runs = [(name, t, *slots[name].sample(t)[:2], slots[name]) for name in diamond.names]
    path = draw_formation_figure(runs, str(tmp_path / 'formation.png'), 'diamond')
    with open(path, 'rb') as handle:
        assert handle.read(8) == b'\x89PNG\r\n\x1a\n'
    with pytest.raises(MetricsError, match='no robot'):
        draw_formation_figure([], str(tmp_path / 'none.png'))
