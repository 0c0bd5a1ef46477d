"""Closed-loop evaluator: one controller, one trajectory, the Pioneer simulator, the metrics.

    python -m robust_tracker.evaluate --controller {hinf,kanayama,pure_pursuit,mppi}
        (--trajectory NAME | --trajectory-file CSV) [--robot YAML] [--seed N] [--noise]
        [--lag S] [--delay S] [--v-scale K] [--w-scale K] [--slip SIGMA]
        [--start-offset=DX,DY,DTHETA] [--json] [--plot PNG]

The controller runs every sample time on the simulator's odometry; the simulator integrates
eq. (1) exactly behind its velocity lag. Metrics are taken on the true pose against the
time-indexed reference and the path geometry. ``controller_step_us`` is the mean wall time of
one ``step`` call. The plant-variation flags (:class:`.variation.PlantVariation`) change the
simulated plant only; the controller keeps its nominal model and settings. ``diverged``: the
cross-track error exceeded ``divergence.cross_track_m`` later than ``divergence.after_s`` after
the start (``config/robustness.yaml``).
"""
import argparse
import json
import math
import sys
import time as _time
from dataclasses import dataclass

import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, ros_parameters
from ..control.hinf import make_hinf_tracker
from ..control.kanayama import KanayamaController
from ..control.mppi import MppiController
from ..control.pure_pursuit import PurePursuitController
from ..reference.trajectories import (BUILTIN_TRAJECTORIES, TrajectoryError, builtin_trajectory,
                                      load_csv)
from ..sim.robot import load_odometry_noise, load_robot_limits
from ..sim.simulator import PioneerSimulator
from .limit import physical_limit, window_rms
from .metrics import default_divergence, json_ready, tracking_metrics
from .plotting import RunTrace, draw_run_figure
from .variation import NOMINAL, PlantVariation, PlantVariationError, parse_start_offset

CONTROLLERS = ('hinf', 'kanayama', 'pure_pursuit', 'mppi')


def make_controller(name, limits, **overrides):
    """A fresh controller of the given name with its configured parameters."""
    if name == 'hinf':
        return make_hinf_tracker(limits, **overrides)
    if name == 'kanayama':
        return KanayamaController(limits, **overrides)
    if name == 'pure_pursuit':
        return PurePursuitController(limits, **overrides)
    if name == 'mppi':
        return MppiController(limits, **overrides)
    raise ConfigError('unknown controller %r (choose from %s)' % (name, ', '.join(CONTROLLERS)))


@dataclass
class ClosedLoopRun:
    """Sampled record of one closed-loop run (one row per control sample)."""

    times: np.ndarray       # s, on the trajectory's clock
    poses: np.ndarray       # (N, 3) true pose x [m], y [m], theta [rad]
    odom: np.ndarray        # (N, 3) odometry pose the controller saw
    commands: np.ndarray    # (N, 2) V [m/s], W [rad/s]
    step_seconds: np.ndarray
    goal_time: float        # s, when the controller declared the goal reached (inf: never)


def run_closed_loop(controller, trajectory, limits, seed=None, odom_noise=None, substeps=5,
                    settle_time=20.0, hold_time=5.0, start_pose=None, lead_time=0.0,
                    variation=None):
    """Drive ``controller`` along ``trajectory`` on a :class:`PioneerSimulator`.

    Runs until ``hold_time`` seconds after the controller reports the goal reached, or
    ``settle_time`` seconds after the reference ends. The simulator takes ``substeps`` exact
    steps per control sample. ``lead_time`` [s]: the controller already runs this long before
    the trajectory's first point is due (as tracker_node does with a path whose first stamp lies
    in the future), so it may see the start coming through its feed-forward preview.
    ``limits`` are the plant's nominal limits; ``variation`` (a :class:`PlantVariation`,
    default none) changes the simulated plant and its start pose (displaced from ``start_pose``,
    default the trajectory's initial pose), never the controller.
    """
    variation = NOMINAL if variation is None else variation
    period = controller.sample_time
    pose0 = variation.start_pose(start_pose or trajectory.initial_pose())
    simulator = PioneerSimulator(variation.plant_limits(limits), pose=pose0, seed=seed,
                                 odom_noise=odom_noise, **variation.simulator_options())
    t0 = float(trajectory.t[0])
    controller.reset(trajectory, simulator.odom_pose, t0)
    end = t0 + (trajectory.duration if trajectory.timed else
                trajectory.length / max(getattr(controller.settings, 'path_speed', 0.1), 0.05)
                if hasattr(controller, 'settings') else trajectory.length / 0.1)
    samples = int(math.ceil((end - t0 + settle_time + lead_time) / period)) + 1
    times = np.empty(samples)
    poses = np.empty((samples, 3))
    odom = np.empty((samples, 3))
    commands = np.empty((samples, 2))
    step_seconds = np.empty(samples)
    goal_time = math.inf
    sub_dt = period / substeps
    count = 0
    for k in range(samples):
        now = t0 - lead_time + k * period
        seen = simulator.odom_pose
        started = _time.perf_counter()
        v, w = controller.step(now, seen)
        step_seconds[k] = _time.perf_counter() - started
        times[k] = now
        poses[k] = simulator.pose
        odom[k] = seen
        commands[k] = (v, w)
        count = k + 1
        if controller.goal_reached and goal_time == math.inf:
            goal_time = now
        if now - goal_time >= hold_time:
            break
        simulator.command(v, w, simulator.time)
        for _ in range(substeps):
            simulator.step(sub_dt)
    return ClosedLoopRun(times[:count], poses[:count], odom[:count], commands[:count],
                         step_seconds[:count], goal_time)


def run_metrics(run, trajectory):
    """:func:`tracking_metrics` of a run (from the trajectory's first point on, with
    ``diverged`` by :func:`default_divergence`) plus the controller's mean step time."""
    due = run.times >= float(trajectory.t[0]) - 1e-9
    metrics = tracking_metrics(run.times[due], run.poses[due, 0], run.poses[due, 1], trajectory,
                               v_cmd=run.commands[:, 0], w_cmd=run.commands[:, 1],
                               divergence=default_divergence())
    metrics['controller_step_us'] = float(1e6 * np.mean(run.step_seconds))
    metrics['controller_goal_time_s'] = (run.goal_time - float(trajectory.t[0])
                                         if math.isfinite(run.goal_time) else math.inf)
    return metrics


def evaluate(controller_name, trajectory, limits=None, seed=None, noise=False, lead_time=0.0,
             variation=None, **overrides):
    """Run one controller on one trajectory; returns (run, metrics).

    The controller is built for the nominal ``limits``; ``variation`` (a
    :class:`PlantVariation`) changes only the simulated plant (:func:`run_closed_loop`)."""
    limits = limits or load_robot_limits()
    odom_noise = None
    if noise:
        odom_noise = load_odometry_noise()
    controller = make_controller(controller_name, limits, **overrides)
    run = run_closed_loop(controller, trajectory, limits, seed=seed, odom_noise=odom_noise,
                          lead_time=lead_time, variation=variation)
    return run, run_metrics(run, trajectory)


def plot_run(run, trajectory, path, title=None):
    """The paper's figure layout of a simulated run in one PNG (:mod:`.plotting`)."""
    trace = RunTrace(run.times, run.poses[:, 0], run.poses[:, 1], trajectory)
    return draw_run_figure(trace, path, title or trajectory.name)


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (``evaluate: error: ...``) and exit code 2."""

    def error(self, message):
        self.exit(2, 'evaluate: error: %s\n' % message)


def _plant_number(text):
    """An argparse type: any float (range checks are :class:`PlantVariation`'s)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError('must be a number, got %r' % (text,)) from None


def _start_offset(text):
    try:
        return parse_start_offset(text)
    except PlantVariationError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def limit_metrics(trajectory, limits, variation=None):
    """The physical limit (:mod:`.limit`) of ``trajectory`` on the (varied, noise-free) plant,
    warm-started from every controller's run on the same plant, and each controller's RMS over
    the same window with its ratio to the limit. Returns (result, metrics dict)."""
    variation = variation or NOMINAL
    if variation.slip:
        raise ConfigError('the physical limit is for a deterministic plant: --slip must be 0')
    runs = {name: run_closed_loop(make_controller(name, limits), trajectory, limits,
                                  variation=variation) for name in CONTROLLERS}
    start = variation.start_pose(trajectory.initial_pose())
    result = physical_limit(trajectory, limits, [run.commands for run in runs.values()],
                            variation=variation, start_pose=start)
    limit = result.rms_position_error_m
    metrics = {'rms_position_error_m': limit, 'rms_model_m': result.rms_model_m,
               'solver_status': result.status, 'solver_message': result.message,
               'solver_evaluations': result.evaluations,
               'restart_change': result.restart_change, 'seconds': result.seconds}
    for name, run in runs.items():
        rms = window_rms(run, trajectory)
        metrics['%s_window_rms_m' % name] = rms
        metrics['%s_over_limit' % name] = rms / limit if limit > 0 else math.inf
    return result, metrics


def tracker_max_path_coordinate():
    """tracker_node's ``max_path_coordinate`` [m] (config/tracker_node.yaml): the evaluator
    refuses a trajectory file the tracker would refuse as a path."""
    path = config_path('tracker_node.yaml')
    return require(ros_parameters(load_yaml(path), path), 'max_path_coordinate', path,
                   positive=True)


def main(args=None):
    parser = _Parser(prog='python -m robust_tracker.evaluate', description=__doc__.splitlines()[0])
    parser.add_argument('--controller', choices=CONTROLLERS + ('limit',), default='hinf',
                        help="'limit': the physical limit (robust_tracker.evaluate.limit), not a "
                             'controller: the best RMS any controller could reach here')
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--trajectory', choices=BUILTIN_TRAJECTORIES)
    source.add_argument('--trajectory-file', metavar='CSV',
                        help="CSV with header t,x,y[,theta]; finite, within tracker_node's "
                             'max_path_coordinate (config/tracker_node.yaml)')
    parser.add_argument('--robot', metavar='YAML', help='robot limits (default: Pioneer 2DX)')
    parser.add_argument('--seed', type=int, default=None,
                        help='seed for the odometry noise (turns it on) and for --slip')
    parser.add_argument('--noise', action='store_true', help='simulate odometry noise and drift')
    plant = parser.add_argument_group('plant variation (the simulated plant only; the controller '
                                      'keeps its nominal model)')
    plant.add_argument('--lag', metavar='S', type=_plant_number,
                       help='velocity-lag time constant of V and W [s] (default: the robot '
                            "file's velocity_time_constant)")
    plant.add_argument('--delay', metavar='S', type=_plant_number,
                       help="pure command delay [s]: a command issued at t acts at t + S "
                            "(default: the robot file's command_delay)")
    plant.add_argument('--v-scale', metavar='K', type=_plant_number, default=1.0,
                       help='applied V = K x commanded V (the speed and acceleration limits '
                            'scale with it)')
    plant.add_argument('--w-scale', metavar='K', type=_plant_number, default=1.0,
                       help='applied W = K x commanded W (likewise)')
    plant.add_argument('--slip', metavar='SIGMA', type=_plant_number, default=0.0,
                       help='std of the multiplicative Gaussian slip on applied V and W, one '
                            'draw per command, seeded by --seed')
    plant.add_argument('--start-offset', metavar='DX,DY,DTHETA', type=_start_offset,
                       default=(0.0, 0.0, 0.0),
                       help="start DX forward and DY left [m] of the trajectory's initial pose, "
                            'in its frame, turned DTHETA [rad] (negative first value: '
                            '--start-offset=-0.2,0,0)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--plot', metavar='PNG', help='write the paper-style figure here')
    options = parser.parse_args(args)
    try:
        variation = PlantVariation(lag=options.lag, delay=options.delay, v_scale=options.v_scale,
                                   w_scale=options.w_scale, slip=options.slip,
                                   start_offset=options.start_offset)
        limits = load_robot_limits(options.robot)
        trajectory = (builtin_trajectory(options.trajectory) if options.trajectory
                      else load_csv(options.trajectory_file,
                                    max_coordinate=tracker_max_path_coordinate()))
        noise = options.noise or options.seed is not None
        if options.controller == 'limit':
            if noise:
                raise ConfigError('the physical limit is for a noise-free plant: no --noise '
                                  'or --seed')
            if options.plot:
                raise ConfigError('--plot is for controllers, not the limit')
            run = None
            _, metrics = limit_metrics(trajectory, limits, variation)
        else:
            run, metrics = evaluate(options.controller, trajectory, limits, seed=options.seed,
                                    noise=noise, variation=variation)
    except (ConfigError, TrajectoryError) as error:
        print('evaluate: error: %s' % error, file=sys.stderr)
        return 2
    plant = dict(variation.as_dict(limits), odometry_noise=noise)
    metrics = dict(controller=options.controller, trajectory=trajectory.name, **metrics,
                   plant_variation=plant)
    if options.plot:
        plot_run(run, trajectory, options.plot, '%s on %s' % (options.controller, trajectory.name))
    if options.json:
        print(json.dumps(json_ready(metrics), sort_keys=True))
    else:
        flat = dict(metrics)
        for key, value in flat.pop('plant_variation').items():
            flat['plant_' + key] = value
        for key, value in flat.items():
            print('%-28s %s' % (key, '%.4f' % value if isinstance(value, float) else value))
        if options.plot:
            print('%-28s %s' % ('plot', options.plot))
    return 0


if __name__ == '__main__':
    sys.exit(main())
