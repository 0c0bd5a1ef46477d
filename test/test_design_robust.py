"""The robust design (config/design_robust*.yaml): the bandwidth-form performance weight, the Pade
command delay in G11, the plant-family stability check, and the speed schedule they make."""
import math

import control
import numpy as np
import pytest

from robust_tracker.config import ConfigError, config_path
from robust_tracker.control.controller_file import (ControllerFileError, ControllerSchedule,
                                                    load_controller, schedule_from_files)
from robust_tracker.control.hinf import HinfTracker, load_tracker_settings, make_hinf_tracker
from robust_tracker.design import synthesis as design
from robust_tracker.design.cli import main as design_main
from robust_tracker.design.model import UncertaintyFamily, frequency_response, pade_delay
from robust_tracker.evaluate.closed_loop import run_closed_loop, run_metrics
from robust_tracker.reference.trajectories import builtin_trajectory
from robust_tracker.sim.robot import load_robot_limits

from design_compare import assert_same_design

ROBUST = config_path('design_robust.yaml')
FAST = config_path('design_robust_fast.yaml')
LIMITS = load_robot_limits()


@pytest.fixture(scope='module')
def result():
    return design.run_design(design.load_design_config(ROBUST), log=lambda *_: None)


@pytest.mark.parametrize('design_file, controller_file', [
    ('design_robust.yaml', 'controller_robust.yaml'),
    ('design_robust_fast.yaml', 'controller_robust_fast.yaml')])
def test_committed_files_equal_a_fresh_run(tmp_path, design_file, controller_file):
    output = tmp_path / controller_file
    assert design_main(['--quiet', '--config', config_path(design_file),
                        '--output', str(output)]) == 0
    with open(config_path(controller_file)) as handle:
        assert_same_design(handle.read(), output.read_text(), what='%s is stale' % controller_file)


@pytest.mark.parametrize('order', [1, 2, 3])
def test_pade_delay_matches_python_control(order):
    omegas = np.logspace(-2, 1.5, 40)
    mine = frequency_response(*pade_delay(0.2, order), omegas)[:, 0, 0]
    numerator, denominator = control.pade(0.2, order)
    theirs = control.tf(numerator, denominator)(1j * omegas)
    np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-12)
    # an all-pass: unit gain, and the delay's phase at low frequency
    np.testing.assert_allclose(np.abs(mine), 1.0, rtol=1e-9)
    assert np.angle(mine[0]) == pytest.approx(-0.2 * omegas[0], rel=1e-3)


def test_bandwidth_weight_is_the_configured_transfer_function(result):
    config = result.config
    for channel in (0, 1):
        numerator, denominator = config.h_numerators[channel], config.h_denominators[channel]
        wb, peak, low = 0.2, 3.0, 0.2
        assert numerator == pytest.approx([1.0 / peak, wb])
        assert denominator == pytest.approx([1.0, wb * low])
        # |H(0)| = 1 / A: the loop must hold |S| below A at low frequency
        assert numerator[1] / denominator[1] == pytest.approx(1.0 / low)
    # the heading channel keeps eq. (45)'s form
    assert config.h_numerators[2] == pytest.approx([0.0, 0.17])
    assert config.h_denominators[2] == pytest.approx([0.06667, 1.0])


def test_bandwidth_weight_gives_integral_like_low_frequency_gain(result):
    """Against the lag-aware design (eq. (45)'s weight), the along- and cross-track DC gains of
    K_rd are several times larger: the near-integral action the weight asks for."""
    def dc(controller):
        a, b, c, d = controller.a, controller.b, controller.c, controller.d
        gain = c @ np.linalg.solve(np.eye(a.shape[0]) - a, b) + d
        theta = controller.operating_heading
        rotation = np.array([[math.cos(theta), -math.sin(theta), 0.0],
                             [math.sin(theta), math.cos(theta), 0.0], [0.0, 0.0, 1.0]])
        return gain @ rotation          # columns: along, cross, heading (reference frame)
    robust = dc(load_controller(config_path('controller_robust.yaml')))
    lagaware = dc(load_controller(config_path('controller_lagaware.yaml')))
    assert robust[0, 0] > 3.0 * lagaware[0, 0]           # V per m along
    assert robust[1, 1] > 2.0 * lagaware[1, 1]           # W per m across


def test_family_check_covers_every_member_and_holds(result):
    family = result.config.plant_family
    assert len(result.family_members) == family['points'] ** 5
    assert np.all(result.family_radii < 1.0)
    velocities = {member['velocity'] for member in result.family_members}
    assert min(velocities) == pytest.approx(0.1) and max(velocities) == pytest.approx(0.5)
    delays = {member['delay'] for member in result.family_members}
    assert max(delays) == pytest.approx(0.2)


def test_family_check_refuses_a_controller_outside_its_verified_speeds(tmp_path, capsys):
    """The slow design is not stable with 0.2 s of delay at 0.9 m/s: asked to verify up to
    0.9 m/s, the design refuses to write (exit 3, one line) and leaves no file."""
    text = open(ROBUST).read().replace('velocity: [0.1, 0.5]', 'velocity: [0.1, 0.9]')
    config = tmp_path / 'design.yaml'
    config.write_text(text)
    output = tmp_path / 'controller.yaml'
    assert design_main(['--quiet', '--config', str(config), '--output', str(output)]) == 3
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and 'plant family' in error[0] and 'velocity 0.9' in error[0]
    assert not output.exists()


def test_delay_in_g11_adds_pade_states_and_keeps_the_kinematics():
    config = design.load_design_config(FAST)
    family = UncertaintyFamily(config.linear_velocity, config.heading, config.velocity_spread,
                               config.b1, config.c1_diagonal * np.eye(3),
                               actuator_time_constant=config.actuator_time_constant,
                               command_delay=config.command_delay, pade_order=config.pade_order)
    a, b, c, d = family.member(0.0)
    assert a.shape == (3 + 2 + 2 * config.pade_order,) * 2
    # at DC the delay and the lag are unit gains: same steady response as the kinematics
    plain = UncertaintyFamily(config.linear_velocity, config.heading, config.velocity_spread,
                              config.b1, config.c1_diagonal * np.eye(3))
    w = np.array([1e-3])
    np.testing.assert_allclose(frequency_response(a, b, c, d, w),
                               frequency_response(*plain.member(0.0), w), rtol=2e-3)


@pytest.mark.parametrize('key, value, match', [
    ('command_delay: [0.0, 0.2]', 'command_delay: [0.3, 0.2]', 'plant_family.command_delay'),
    ('points: 3', 'points: 1', 'plant_family.points'),
    ('form: bandwidth', 'form: wide', 'performance.form'),
    ('peak: [3.0, 3.0, 0.0]', 'peak: [0.0, 3.0, 0.0]', 'peak and low_frequency')])
def test_bad_robust_design_settings_are_clear_errors(tmp_path, key, value, match):
    text = open(ROBUST).read()
    assert key in text
    path = tmp_path / 'design.yaml'
    path.write_text(text.replace(key, value))
    with pytest.raises(ConfigError, match=match):
        design.load_design_config(str(path))


def test_schedule_loads_ordered_and_refuses_gaps_and_unscheduled_files(tmp_path):
    files = [config_path('controller_robust_fast.yaml'), config_path('controller_robust.yaml')]
    schedule = load_controller(files)
    assert isinstance(schedule, ControllerSchedule)
    assert [c.speed_range for c in schedule.controllers] == [(0.1, 0.5), (0.5, 0.9)]
    assert schedule.speed_range == (0.1, 0.9) and schedule.sample_time == 0.1
    with pytest.raises(ControllerFileError, match='cannot be scheduled'):
        schedule_from_files([config_path('controller_robust.yaml'),
                             config_path('controller_lagaware.yaml')])
    gap = tmp_path / 'fast.yaml'
    gap.write_text(open(files[0]).read().replace('plant_family_velocity_range: [0.5, 0.9]',
                                                 'plant_family_velocity_range: [0.6, 0.9]'))
    with pytest.raises(ControllerFileError, match='gap in the speed schedule'):
        schedule_from_files([str(gap), files[1]])


def test_schedule_switches_by_base_speed_and_bumplessly():
    """Fed a fixed error while the predicted base speed sweeps 0.3 -> 0.7 -> 0.3 m/s, the
    tracker runs the slow K_rd, then the fast one above 0.5 m/s, then the slow one again; at
    each switch the new controller's output equals the feedback just applied."""
    tracker = make_hinf_tracker(LIMITS, controller_file=['controller_robust.yaml',
                                                         'controller_robust_fast.yaml'])
    line = builtin_trajectory('line_offset')
    tracker.reset(line, line.initial_pose(), 0.0)
    error = (0.02, -0.01, 0.03)
    active = []
    for speed in [0.3] * 5 + [0.7] * 5 + [0.3] * 5:
        tracker._base_velocity = (speed, 0.0)
        before = tracker._active
        applied = tracker._feedback
        tracker._schedule(error)
        if tracker._active != before:
            assert tracker._runner.output(error) == pytest.approx(list(applied), abs=1e-9)
        wanted = tracker._runner.output(error)
        tracker._feedback = tuple(wanted)
        tracker._runner.advance(error, wanted, wanted)
        active.append(tracker._active)
    assert active == [0] * 5 + [1] * 5 + [0] * 5


def test_scheduled_tracker_follows_the_sinusoid_and_declares_the_goal():
    """The sinusoid's catch-up runs above 0.5 m/s, so the schedule is exercised in closed loop."""
    trajectory = builtin_trajectory('sinusoid')
    tracker = make_hinf_tracker(LIMITS, controller_file=['controller_robust.yaml',
                                                         'controller_robust_fast.yaml'])
    used = set()
    step = tracker.step

    def spy(time, pose):
        command = step(time, pose)
        used.add(tracker._active)
        return command

    tracker.step = spy
    run = run_closed_loop(tracker, trajectory, LIMITS)
    metrics = run_metrics(run, trajectory)
    assert used == {0, 1}
    assert math.isfinite(run.goal_time)
    assert metrics['final_position_error_m'] <= 0.010
    assert metrics['rms_position_error_m'] < 0.5


def test_tracker_settings_take_a_list_of_controller_files():
    settings = load_tracker_settings(controller_file=['a.yaml', 'b.yaml'])
    assert settings.controller_file == ('a.yaml', 'b.yaml')
    with pytest.raises(ConfigError, match='controller_file'):
        load_tracker_settings(controller_file=[])
    with pytest.raises(ConfigError, match='controller_file'):
        load_tracker_settings(controller_file=3)


def test_single_controller_tracker_never_switches():
    tracker = HinfTracker(load_controller(config_path('controller_robust.yaml')), LIMITS,
                          load_tracker_settings())
    assert len(tracker._runners) == 1 and tracker._speed_ranges == [(0.1, 0.5)]
    tracker._base_velocity = (0.9, 0.0)
    tracker._schedule((0.0, 0.0, 0.0))
    assert tracker._active == 0
