"""Plant variation through the evaluator's Python API (robust_tracker.evaluate.variation,
run_closed_loop, evaluate), divergence of a run, the benchmark's family of plants, and the
machinery of bench/bench_robustness.py on a tiny family."""
import dataclasses
import importlib.util
import math
import os
import sys

import numpy as np
import pytest

from robust_tracker.control.interface import TrackingController
from robust_tracker.evaluate import closed_loop
from robust_tracker.evaluate.closed_loop import evaluate, run_closed_loop, run_metrics
from robust_tracker.evaluate.variation import (FAMILY_AXES, NOMINAL, PlantVariation,
                                               PlantVariationError, family_draws, latin_hypercube,
                                               load_robustness_config, offset_pose, sweep_corners)
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.sim.simulator import PioneerSimulator

LIMITS = load_robot_limits()
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# 0.2 m/s along +x for 30 s, then the trajectory ends
LINE = Trajectory('line', [0.0, 30.0], [0.0, 6.0], [0.0, 0.0])


class Scripted(TrackingController):
    """Open loop: V, W = script(k) at the k-th sample; records what it was reset with."""

    name = 'scripted'

    def __init__(self, script, limits=LIMITS, sample_time=0.1):
        super().__init__(limits, sample_time)
        self.script = script
        self.k = 0
        self.reset_pose = None

    def reset(self, trajectory, pose, time=0.0):
        self.trajectory = trajectory
        self.reset_pose = pose
        self.k = 0

    def step(self, time, pose):
        command = self.script(self.k)
        self.k += 1
        return command


def _script(k):
    return 0.3 + 0.2 * math.sin(0.7 * k), 0.9 * math.cos(0.45 * k)


def _run(script, variation=None, trajectory=LINE, settle_time=0.0, **kwargs):
    return run_closed_loop(Scripted(script), trajectory, LIMITS, settle_time=settle_time,
                           variation=variation, **kwargs)


# -- the PlantVariation type ------------------------------------------------------------------
@pytest.mark.parametrize('fields, message', [
    (dict(lag=-0.1), 'lag must be >= 0'), (dict(delay=-1e-3), 'delay must be >= 0'),
    (dict(lag=math.nan), 'lag must be finite'), (dict(delay=math.inf), 'delay must be finite'),
    (dict(v_scale=0.0), 'v-scale must be > 0'), (dict(w_scale=-1.0), 'w-scale must be > 0'),
    (dict(v_scale=math.inf), 'v-scale must be finite'), (dict(slip=-0.01), 'slip must be >= 0'),
    (dict(slip=math.nan), 'slip must be finite'), (dict(start_offset=(0.1, 0.2)), 'start offset'),
    (dict(start_offset=(0.1, math.nan, 0.0)), 'start offset DY must be finite'),
    (dict(start_offset='1,2,x'), 'start offset DTHETA must be a number'),
    (dict(lag='fast'), 'lag must be a number'), (dict(slip=True), 'slip must be a number')])
def test_bad_variation_rejected(fields, message):
    with pytest.raises(PlantVariationError, match=message):
        PlantVariation(**fields)


def test_offset_is_in_the_start_pose_frame():
    pose = (1.0, 2.0, math.pi / 2)       # facing +y: forward is +y, left is -x
    x, y, theta = offset_pose(pose, (0.3, 0.1, 0.2))
    assert (x, y, theta) == pytest.approx((1.0 - 0.1, 2.0 + 0.3, math.pi / 2 + 0.2), abs=1e-12)
    assert NOMINAL.start_pose(pose) is pose
    assert PlantVariation(start_offset='0.3,0.1,0.2').start_offset == (0.3, 0.1, 0.2)


def test_plant_limits_change_only_lag_and_delay():
    varied = PlantVariation(lag=0.8, delay=0.13, v_scale=0.9).plant_limits(LIMITS)
    assert varied == dataclasses.replace(LIMITS, velocity_time_constant=0.8, command_delay=0.13)
    assert NOMINAL.plant_limits(LIMITS) is LIMITS
    assert NOMINAL.as_dict(LIMITS) == {
        'lag_s': LIMITS.velocity_time_constant, 'delay_s': LIMITS.command_delay, 'v_scale': 1.0,
        'w_scale': 1.0, 'slip': 0.0, 'start_offset': [0.0, 0.0, 0.0]}


# -- each variation changes the simulated plant as specified ----------------------------------
def test_nominal_variation_is_exactly_the_unvaried_evaluator():
    trajectory = builtin_trajectory('circle')
    _, plain = evaluate('kanayama', trajectory, LIMITS)
    explicit = PlantVariation(lag=LIMITS.velocity_time_constant, delay=LIMITS.command_delay,
                              v_scale=1.0, w_scale=1.0, slip=0.0, start_offset=(0.0, 0.0, 0.0))
    for variation in (NOMINAL, explicit):
        _, varied = evaluate('kanayama', trajectory, LIMITS, variation=variation)
        for key in plain:
            if key != 'controller_step_us':
                assert varied[key] == plain[key], key


def test_the_controller_keeps_its_nominal_limits(monkeypatch):
    seen = []
    real = closed_loop.make_controller

    def spy(name, limits, **overrides):
        seen.append(limits)
        return real(name, limits, **overrides)
    monkeypatch.setattr(closed_loop, 'make_controller', spy)
    variation = PlantVariation(lag=0.8, delay=0.2, v_scale=0.9, w_scale=1.15)
    _, varied = evaluate('kanayama', builtin_trajectory('circle'), LIMITS, variation=variation)
    _, plain = evaluate('kanayama', builtin_trajectory('circle'), LIMITS)
    assert seen == [LIMITS, LIMITS]
    assert varied['rms_position_error_m'] != plain['rms_position_error_m']


def test_v_scale_covers_that_fraction_of_the_distance():
    nominal = _run(lambda k: (0.3, 0.0))
    slow = _run(lambda k: (0.3, 0.0), PlantVariation(v_scale=0.9))
    start = LINE.initial_pose()
    travelled = nominal.poses[-1, 0] - start[0]
    assert travelled > 5.0
    assert slow.poses[-1, 0] - start[0] == pytest.approx(0.9 * travelled, rel=1e-12)
    assert np.array_equal(slow.commands, nominal.commands)    # same commands: only the plant differs
    turn = _run(lambda k: (0.0, 0.2), PlantVariation(w_scale=1.15), trajectory=LINE)
    plain_turn = _run(lambda k: (0.0, 0.2))
    unwrapped = np.unwrap(turn.poses[:, 2]), np.unwrap(plain_turn.poses[:, 2])
    assert unwrapped[0][-1] == pytest.approx(1.15 * unwrapped[1][-1], rel=1e-12)


def test_lag_is_the_plant_time_constant():
    """x(t) of a first-order lag from rest: u (t - tau (1 - exp(-t / tau))) (0.2 m/s / 0.8 s is
    below the acceleration limit, so the lag alone shapes it)."""
    run = _run(lambda k: (0.2, 0.0), PlantVariation(lag=0.8))
    t = run.times - run.times[0]
    expected = 0.2 * (t + 0.8 * np.expm1(-t / 0.8))
    assert np.max(np.abs(run.poses[:, 0] - expected)) < 1e-9


def test_delay_shifts_the_closed_loop_response_by_exactly_that_time():
    """The plant delayed 0.13 s, seen at the 10 Hz samples, is the undelayed plant 0.13 s
    earlier: an undelayed simulator stepped through the same instants shifted back by the
    delay (its 0.02 s substeps and the 10 Hz commands) gives the same poses."""
    delay = 0.13
    substep = 0.02
    run = _run(_script, PlantVariation(delay=delay), settle_time=0.0)
    commands = [(run.times[k], _script(k)) for k in range(len(run.times))]

    def undelayed(shift):
        sim = PioneerSimulator(LIMITS, pose=LINE.initial_pose())
        steps = np.arange(len(run.times) * 5) * substep
        events = sorted([(t, 0, c) for t, c in commands] +
                        [(t - shift, 1, None) for t in steps if t - shift > 0.0] +
                        [(t - shift, 2, None) for t in run.times if t - shift > 0.0])
        poses = []
        for t, kind, command in events:
            if t > sim.time + 1e-12:
                sim.step(now=t)
            if kind == 0:
                sim.command(command[0], command[1], t)
            elif kind == 2:
                poses.append(sim.pose)
        return np.array(poses)

    late = run.times - delay > 0.0
    assert np.all(run.poses[~late] == np.array(LINE.initial_pose()))   # nothing moves before 0.13 s
    shifted = undelayed(delay)
    assert len(shifted) == np.sum(late) > 250
    assert np.max(np.abs(run.poses[late] - shifted)) < 1e-9
    for wrong in (0.1, 0.2):                 # rounded to a control sample: visibly different
        other = undelayed(wrong)
        n = min(len(other), int(np.sum(late)))
        assert np.max(np.abs(run.poses[late][-n:, :2] - other[-n:, :2])) > 1e-3


def test_start_offset_puts_the_robot_there_and_the_controller_sees_it():
    trajectory = builtin_trajectory('abrupt')     # starts at the origin facing +x
    controller = Scripted(lambda k: (0.0, 0.0))
    run = run_closed_loop(controller, trajectory, LIMITS, settle_time=0.0,
                          variation=PlantVariation(start_offset=(0.2, -0.1, 0.5)))
    x0, y0, th0 = trajectory.initial_pose()
    expected = (x0 + 0.2 * math.cos(th0) + 0.1 * math.sin(th0),
                y0 + 0.2 * math.sin(th0) - 0.1 * math.cos(th0), th0 + 0.5)
    assert tuple(run.poses[0]) == pytest.approx(expected, abs=1e-12)
    assert controller.reset_pose == pytest.approx(expected, abs=1e-12)
    # in a rotated start frame too (the sinusoid's robot starts elsewhere than its reference)
    rotated = Trajectory('diag', [0.0, 10.0], [1.0, 3.0], [1.0, 3.0])   # heading 45 deg
    run = run_closed_loop(Scripted(lambda k: (0.0, 0.0)), rotated, LIMITS, settle_time=0.0,
                          variation=PlantVariation(start_offset=(0.0, 0.3, 0.0)))
    c = math.sqrt(0.5)
    assert tuple(run.poses[0]) == pytest.approx((1.0 - 0.3 * c, 1.0 + 0.3 * c, math.pi / 4), abs=1e-12)


def test_slip_is_reproducible_with_its_seed_and_zero_slip_is_nominal():
    trajectory = builtin_trajectory('circle')
    first = evaluate('kanayama', trajectory, LIMITS, seed=3, variation=PlantVariation(slip=0.05))[1]
    again = evaluate('kanayama', trajectory, LIMITS, seed=3, variation=PlantVariation(slip=0.05))[1]
    other = evaluate('kanayama', trajectory, LIMITS, seed=4, variation=PlantVariation(slip=0.05))[1]
    plain = evaluate('kanayama', trajectory, LIMITS, seed=3)[1]
    zero = evaluate('kanayama', trajectory, LIMITS, seed=3, variation=PlantVariation(slip=0.0))[1]
    assert first['rms_position_error_m'] == again['rms_position_error_m']
    assert first['rms_position_error_m'] != other['rms_position_error_m']
    assert first['rms_position_error_m'] != plain['rms_position_error_m']
    assert zero['rms_position_error_m'] == plain['rms_position_error_m']


# -- divergence of a run ----------------------------------------------------------------------
def test_a_constant_turn_diverges_and_a_tracking_controller_does_not():
    turning = _run(lambda k: (0.3, 0.5), settle_time=5.0)         # circles of 0.6 m radius
    metrics = run_metrics(turning, LINE)
    assert metrics['max_cross_track_error_m'] > 1.0 and metrics['diverged'] is True
    # the same far excursion only in the first 15 s is no divergence
    early = _run(lambda k: (0.3, 0.5) if k < 100 else (0.0, 0.0), settle_time=5.0)
    early_metrics = run_metrics(early, LINE)
    assert early_metrics['max_cross_track_error_m'] > 1.0 and early_metrics['diverged'] is False
    _, tracked = evaluate('kanayama', builtin_trajectory('line_offset'), LIMITS)
    assert tracked['diverged'] is False


# -- the benchmark's family -------------------------------------------------------------------
def test_latin_hypercube_stratifies_every_axis():
    points = latin_hypercube(20, 4, seed=1)
    assert points.shape == (20, 4) and np.all((points >= 0.0) & (points < 1.0))
    for axis in range(4):
        assert sorted(np.floor(points[:, axis] * 20).astype(int)) == list(range(20))
    assert np.array_equal(points, latin_hypercube(20, 4, seed=1))
    assert not np.array_equal(points, latin_hypercube(20, 4, seed=2))


def test_family_draws_cover_the_configured_ranges():
    config = load_robustness_config()
    draws = family_draws(config, 30)
    assert draws == family_draws(config, 30)              # fixed seed
    values = {'lag_s': [d.variation.lag for d in draws], 'delay_s': [d.variation.delay for d in draws],
              'v_scale': [d.variation.v_scale for d in draws],
              'w_scale': [d.variation.w_scale for d in draws],
              'start_offset_m': [math.hypot(*d.variation.start_offset[:2]) for d in draws],
              'start_turn_rad': [d.variation.start_offset[2] for d in draws]}
    for axis, drawn in values.items():
        low, high = config.ranges[axis]
        assert low <= min(drawn) and max(drawn) <= high, axis
        assert max(drawn) - min(drawn) > 0.8 * (high - low), axis      # spread over the range
    every = config.noise_free_every
    assert every >= 1
    for i, draw in enumerate(draws):
        noise_free = (i + 1) % every == 0
        assert draw.noise_free == noise_free and draw.noise == (not noise_free)
        if noise_free:
            assert draw.variation.slip == 0.0
        else:
            low, high = config.ranges['slip']
            assert low <= draw.variation.slip <= high
    assert len({d.seed for d in draws}) == len(draws)
    assert set(FAMILY_AXES) == set(config.ranges)


def test_sweep_corners_vary_one_factor_each():
    config = load_robustness_config()
    corners = sweep_corners(config)
    assert corners[0][0] == 'nominal' and corners[0][2].variation == NOMINAL
    fields = ('lag', 'delay', 'v_scale', 'w_scale', 'slip', 'start_offset')
    for factor, value, draw in corners[1:]:
        changed = [f for f in fields if getattr(draw.variation, f) != getattr(NOMINAL, f)]
        assert len(changed) + int(draw.noise) == 1, (factor, value)
    assert sum(len(values) for values in config.sweeps.values()) == len(corners) - 1
    quick = load_robustness_config(quick=True)
    assert quick.draws < config.draws and quick.ranges == config.ranges


@pytest.mark.parametrize('edit, message', [
    (lambda d: d['family'].update(lag_s=[0.8, 0.2]), 'family.lag_s must be \\[low, high\\]'),
    (lambda d: d['family'].update(delay_s=[-0.1, 0.2]), 'family.delay_s must be >= 0'),
    (lambda d: d['family'].pop('w_scale'), "missing key 'w_scale'"),
    (lambda d: d['sweeps'].update(delay_s=[-0.1]), 'delay must be >= 0'),
    (lambda d: d['sweeps'].update(start_offset=[[0.1, 0.2]]), 'start offset'),
    (lambda d: d['sweeps'].update(gravity=[1.0]), 'not a sweep factor'),
    (lambda d: d.pop('seed'), "missing key 'seed'")])
def test_bad_robustness_config_rejected(tmp_path, edit, message):
    import yaml
    from robust_tracker.config import ConfigError, config_path, load_yaml
    data = load_yaml(config_path('robustness.yaml'))
    edit(data)
    path = tmp_path / 'robustness.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=message):
        load_robustness_config(str(path))


# -- bench/bench_robustness.py on a tiny family -----------------------------------------------
def _bench_module():
    spec = importlib.util.spec_from_file_location(
        'bench_robustness', os.path.join(REPO, 'bench', 'bench_robustness.py'))
    module = importlib.util.module_from_spec(spec)
    sys.modules['bench_robustness'] = module     # so that the Pool can pickle its functions
    spec.loader.exec_module(module)
    return module


def test_benchmark_machinery_on_two_draws_and_one_trajectory():
    bench = _bench_module()
    config = dataclasses.replace(load_robustness_config(quick=True),
                                 sweeps={'delay_s': [0.1], 'v_scale': [0.9]})
    controllers = ('hinf', 'kanayama', 'pure_pursuit')
    result = bench.run_benchmark(config, controllers=controllers, trajectories=('circle',),
                                 draws=2, processes=1)
    assert len(result['runs']) == (2 + 3) * 3
    family = result['family']
    for controller in controllers:
        s = family[controller]
        runs = [r['rms_position_error_m'] for r in result['runs']
                if r['part'] == 'family' and r['controller'] == controller]
        assert s['runs'] == 2
        assert s['mean_rms_m'] == pytest.approx(np.mean(runs))
        assert s['median_rms_m'] == pytest.approx(np.median(runs))
        assert s['worst_rms_m'] == max(runs)
        assert min(runs) <= s['p90_rms_m'] <= max(runs)
        assert set(s['win_rate']) == set(controllers) - {controller}
        assert s['noise_free_runs'] == 1 and 0 <= s['goals_missed'] <= 1
        assert 0 <= s['diverged'] <= 2
    for a in controllers:
        for b in controllers:
            if a != b:
                assert family[a]['win_rate'][b] + family[b]['win_rate'][a] == pytest.approx(1.0)
    peers = [family[c]['mean_rms_m'] for c in controllers if c != 'hinf']
    assert family['hinf']['mean_over_best_peer'] == pytest.approx(family['hinf']['mean_rms_m'] / min(peers))
    assert [row['corner'] for row in result['sweeps']] == ['nominal', 'delay_s 0.1', 'v_scale 0.9']
    nominal = result['sweeps'][0]
    _, direct = evaluate('kanayama', builtin_trajectory('circle'), LIMITS)
    assert nominal['controllers']['kanayama']['mean_rms_m'] == direct['rms_position_error_m']
    for row in result['sweeps']:
        means = row['controllers']
        assert row['hinf_over_best_peer'] == pytest.approx(
            means['hinf']['mean_rms_m'] / min(means['kanayama']['mean_rms_m'],
                                              means['pure_pursuit']['mean_rms_m']))
    table = bench.format_tables(result)
    for text in ('mean', 'median', 'p90', 'worst', 'win rate', 'diverged', 'goals missed', 'near',
                 'hinf / best peer: mean', 'v_scale 0.9', 'hinf/best peer'):
        assert text in table


def test_benchmark_pool_gives_the_same_runs_as_one_process():
    bench = _bench_module()
    config = load_robustness_config(quick=True)
    tasks = bench.make_tasks(family_draws(config, 2), [], ('kanayama',), ('line_offset',))
    assert bench.run_tasks(tasks, processes=2) == bench.run_tasks(tasks, processes=1)
