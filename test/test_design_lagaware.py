"""The lag-aware design (config/design_lagaware.yaml -> config/controller_lagaware.yaml)."""
import numpy as np
import pytest

from robust_tracker.design import loop
from robust_tracker.design import synthesis as design
from robust_tracker.design.cli import main as design_main
from robust_tracker.config import config_path
from robust_tracker.control.controller_file import load_controller
from robust_tracker.sim.robot import load_robot_limits

from design_compare import assert_same_design

LAGAWARE = config_path('design_lagaware.yaml')


@pytest.fixture(scope='module')
def result():
    return design.run_design(design.load_design_config(LAGAWARE), log=lambda *_: None)


def test_time_constant_is_the_robots():
    assert design.load_design_config(LAGAWARE).actuator_time_constant == pytest.approx(
        load_robot_limits().velocity_time_constant)
    assert design.load_design_config().actuator_time_constant == 0.0


def test_committed_file_equals_a_fresh_run(tmp_path):
    output = tmp_path / 'controller_lagaware.yaml'
    assert design_main(['--quiet', '--config', LAGAWARE, '--output', str(output)]) == 0
    with open(config_path('controller_lagaware.yaml')) as handle:
        assert_same_design(handle.read(), output.read_text(), what='controller_lagaware.yaml is stale')


def test_assumptions_gamma_and_reduction(result):
    assert result.assumptions.ok and all(result.assumptions.holds.values())
    assert result.controller[0].shape[0] == 11          # 3 + 2 lag + 3 H + 3 L_m states
    assert result.gamma < 1.0
    assert result.closed_loop_norm <= result.gamma * (1 + 1e-6)
    assert result.controller_d[0].shape == (5, 5)
    assert result.reduction_error <= result.reduction_bound
    assert result.reduction_error < 0.1


def test_robustly_stable_over_the_family_including_the_lag(result):
    family = result.family
    assert family.member(0.0)[0].shape == (5, 5)       # the lag is in every member
    for lam in np.linspace(-1, 1, 101):
        plant_d = loop.zoh_discretize(family.member(lam), 0.1)
        assert loop.spectral_radius(plant_d, result.controller_d) < 1.0, lam


def test_committed_controller_loads():
    controller = load_controller(config_path('controller_lagaware.yaml'))
    assert controller.states == 5 and controller.sample_time == 0.1
