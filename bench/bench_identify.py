#!/usr/bin/env python3
"""Your own robot, end to end, on a simulated base that is not the Pioneer: record -> identify ->
design -> track.

    python bench/bench_identify.py [--lag S] [--delay S] [--gains KV,KW] [--trajectories A,B]
                                   [--keep DIR]

1. **Record**: the Pioneer of config/pioneer2dx.yaml with its velocity lag set to ``--lag``
   (default 0.8 s, against the 0.46 s the shipped controllers are designed for), ``--delay`` and
   input gains ``--gains`` is driven through ``identify_base.recording_plan``
   (config/identify_base.yaml) by the simulator; the commands and its odometry (20 Hz, with
   velocity noise) are written to an mcap bag with the bag writer.
2. **Identify**: ``identify_base BAG`` writes the robot file.
3. **Design**: ``design_controller --robot ROBOT.yaml`` writes the controller file.
4. **Track**: ``evaluate.closed_loop`` runs the H-infinity tracker (config/tracker.yaml's
   settings) on that same plant (``PlantVariation(lag, delay, v_scale, w_scale)`` on the Pioneer)
   with
   - ``designed``: the designed controller and the identified robot file (the four commands);
   - ``shipped``: the Pioneer's shipped lag-aware K_rd (config/tracker.yaml's controller_file)
     with the Pioneer's robot file (what the base gets without the workflow);
   - ``shipped K_rd, identified file``: that K_rd with the identified robot file (what the new
     K_rd adds beyond the robot file's lag).

Prints the identified figures, the design's, and the RMS position error [mm] of each on each
trajectory (default: all built-ins; the issue's target is the abrupt path).
"""
import argparse
import contextlib
import dataclasses
import io
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from robust_tracker.bags.identify_base import main as identify_main  # noqa: E402
from robust_tracker.bags.identify_base import write_recording_bag  # noqa: E402
from robust_tracker.control.controller_file import load_controller  # noqa: E402
from robust_tracker.design.cli import main as design_main  # noqa: E402
from robust_tracker.evaluate.closed_loop import (make_controller, run_closed_loop,  # noqa: E402
                                                 run_metrics)
from robust_tracker.evaluate.variation import PlantVariation  # noqa: E402
from robust_tracker.reference.trajectories import (BUILTIN_TRAJECTORIES,  # noqa: E402
                                                   builtin_trajectory)
from robust_tracker.sim.identification import load_recording_plan, simulate_recording  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402


def record(directory, lag, delay, gains, seed=1):
    """Simulate the recording plan on the varied Pioneer and write it as a bag; returns its path."""
    plan = load_recording_plan()
    base = dataclasses.replace(load_robot_limits(), velocity_time_constant=lag,
                               command_delay=delay)
    cmd_t, cmd_v, cmd_w = plan.schedule()
    cmd_t = cmd_t + 1.7e9     # a wall-clock-like receive time
    odometry = simulate_recording(base, cmd_t, cmd_v, cmd_w, plan.odometry_rate, gains=gains,
                                  noise=plan.odometry_noise, seed=seed)
    return write_recording_bag(os.path.join(directory, 'recording'), cmd_t, cmd_v, cmd_w,
                               odometry)


def workflow(directory, lag, delay, gains, quiet=True):
    """Record, identify, design: (bag, robot file, controller file, identify's output text)."""
    bag = record(directory, lag, delay, gains)
    robot = os.path.join(directory, 'robot.yaml')
    controller = os.path.join(directory, 'controller.yaml')
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        status = identify_main([bag, '--output', robot, '--name', 'base']
                               + (['--quiet'] if quiet else []))
    if status != 0:
        raise SystemExit('identify_base failed (%d)' % status)
    status = design_main(['--robot', robot, '--output', controller]
                         + (['--quiet'] if quiet else []))
    if status != 0:
        raise SystemExit('design_controller failed (%d)' % status)
    return bag, robot, controller, text.getvalue()


def rms_mm(limits, plant_variation, trajectory_name, controller_file=None):
    """RMS position error [mm] of the H-infinity tracker built for ``limits`` (with
    ``controller_file``, default config/tracker.yaml's) on the Pioneer varied by
    ``plant_variation``, and whether it declared the goal."""
    trajectory = builtin_trajectory(trajectory_name)
    overrides = {} if controller_file is None else {'controller_file': controller_file}
    controller = make_controller('hinf', limits, **overrides)
    run = run_closed_loop(controller, trajectory, load_robot_limits(), variation=plant_variation)
    metrics = run_metrics(run, trajectory)
    return 1000.0 * metrics['rms_position_error_m'], bool(run.goal_time < float('inf'))


def compare(robot_file, controller_file, lag, delay, gains, trajectories):
    """{trajectory: {label: (rms mm, goal)}} of the three trackers on the varied plant."""
    plant = PlantVariation(lag=lag, delay=delay, v_scale=gains[0], w_scale=gains[1])
    identified = load_robot_limits(robot_file)
    pioneer = load_robot_limits()
    table = {}
    for name in trajectories:
        table[name] = {
            'designed': rms_mm(identified, plant, name, controller_file),
            'shipped': rms_mm(pioneer, plant, name),
            'shipped K_rd, identified file': rms_mm(identified, plant, name),
        }
    return table


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--lag', type=float, default=0.8, help='the base\'s velocity lag [s]')
    parser.add_argument('--delay', type=float, default=0.0, help='its command delay [s]')
    parser.add_argument('--gains', default='1,1', help='its input gains KV,KW [-]')
    parser.add_argument('--trajectories', default=','.join(BUILTIN_TRAJECTORIES))
    parser.add_argument('--keep', metavar='DIR', help='write the bag and files here (kept)')
    options = parser.parse_args(argv)
    gains = tuple(float(g) for g in options.gains.split(','))
    trajectories = [t for t in options.trajectories.split(',') if t]
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as scratch:
        directory = options.keep or scratch
        os.makedirs(directory, exist_ok=True)
        bag, robot, controller, text = workflow(directory, options.lag, options.delay, gains,
                                                quiet=False)
        identified = time.perf_counter()
        print('base: Pioneer with velocity lag %.3g s, command delay %.3g s, gains %s'
              % (options.lag, options.delay, gains))
        print(text.rstrip())
        design = load_controller(controller)
        print('designed controller: %d states, T0 %.3g s, verified speeds %s m/s (%s)' % (
            design.states, design.sample_time, design.speed_range, controller))
        table = compare(robot, controller, options.lag, options.delay, gains, trajectories)
    labels = ('designed', 'shipped', 'shipped K_rd, identified file')
    print()
    print('RMS position error [mm] on the base (record + identify + design took %.1f s):'
          % (identified - started))
    print('%-14s %12s %12s %30s' % (('trajectory',) + labels))
    for name, row in table.items():
        print('%-14s %s' % (name, ' '.join(
            '%*s' % (width, '%.1f%s' % (row[label][0], '' if row[label][1] else ' (no goal)'))
            for label, width in zip(labels, (12, 12, 30)))))
    print('total %.1f s' % (time.perf_counter() - started))
    return 0


if __name__ == '__main__':
    sys.exit(main())
