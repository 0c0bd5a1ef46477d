"""The 4-robot diamond (config/formations.yaml diamond_1m) offline: one H-infinity closed loop per
slot trajectory, slot errors per robot.

    python bench/bench_formation.py [--formation diamond_1m] [--plot-dir DIR]

For each formation-scale built-in of config/formation_trajectories.yaml (sinusoid, circle) and the
package's own sinusoid (config/trajectories.yaml), the formation's slot trajectories are built and
checked against the Pioneer's limits (config/pioneer2dx.yaml, feasibility: of config/formations.yaml);
an infeasible one prints its violations instead of a run. Every feasible slot is tracked by its own
H-infinity tracker (robust_tracker.evaluate.closed_loop.evaluate, the robot starting on its slot,
the tracker running start_delay of config/formation_node.yaml before the path's first point, as
formation_node stamps it) and the slot error |robot - slot| is taken on the true pose after the
settling time (robust_tracker.evaluate.formation). Prints RMS and max per robot [mm] (and, "all",
over the whole path from its first point, start-up included) and the
largest pairwise distance change between robots [mm] (the rigid formation keeps it constant).
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.config import config_path, load_yaml, require, ros_parameters  # noqa: E402
from robust_tracker.evaluate.closed_loop import evaluate  # noqa: E402
from robust_tracker.evaluate.formation import (default_settling_time, draw_formation_figure,  # noqa: E402
                                               slot_error_metrics)
from robust_tracker.reference.formation import (load_formation, load_slot_limits,  # noqa: E402
                                                plan_formation)
from robust_tracker.reference.trajectories import builtin_trajectory  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402

CASES = (('sinusoid', 'formation_trajectories.yaml'), ('circle', 'formation_trajectories.yaml'),
         ('sinusoid', 'trajectories.yaml'))


def start_delay():
    """formation_node's start_delay [s] (config/formation_node.yaml)."""
    path = config_path('formation_node.yaml')
    return require(ros_parameters(load_yaml(path), path), 'start_delay', path, minimum=0.0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--formation', default='diamond_1m')
    parser.add_argument('--plot-dir', default=None, help='write one PNG per case here')
    args = parser.parse_args(argv)
    robot = load_robot_limits()
    limits = load_slot_limits(robot)
    formation = load_formation(args.formation)
    lead = start_delay()
    settling = default_settling_time()
    print('formation %s (%d robots), H-infinity tracker per slot, lead %.1f s, settling %.1f s'
          % (formation.name, len(formation.slots), lead, settling))
    print('%-9s %-28s %-8s %10s %10s %14s %14s %9s' % (
        'path', 'file', 'robot', 'rms [mm]', 'max [mm]', 'rms all [mm]', 'max all [mm]',
        'run [s]'))
    for name, file_name in CASES:
        reference = builtin_trajectory(name, config_path(file_name))
        plan = plan_formation(reference, formation, limits)
        if not plan.feasible:
            print('%-9s %-28s infeasible: %d violation(s)' % (name, file_name, len(plan.violations)))
            for violation in plan.violations:
                print('    %s' % violation)
            continue
        runs = []
        tracks = []
        for slot in formation.slots:
            trajectory = plan.slots[slot.name]
            started = time.perf_counter()
            run, _ = evaluate('hinf', trajectory, limits=robot, lead_time=lead)
            elapsed = time.perf_counter() - started
            metrics = slot_error_metrics(run.times, run.poses[:, 0], run.poses[:, 1], trajectory,
                                         settling)
            whole = slot_error_metrics(run.times, run.poses[:, 0], run.poses[:, 1], trajectory,
                                       0.0)
            print('%-9s %-28s %-8s %10.1f %10.1f %14.1f %14.1f %9.2f' % (
                name, file_name, slot.name, 1e3 * metrics['slot_error_rms_m'],
                1e3 * metrics['slot_error_max_m'], 1e3 * whole['slot_error_rms_m'],
                1e3 * whole['slot_error_max_m'], elapsed))
            runs.append((slot.name, run.times, run.poses[:, 0], run.poses[:, 1], trajectory))
            tracks.append(run)
        # rigidity of the driven formation: pairwise distances on the common time grid
        count = min(len(run.times) for run in tracks)
        window = (tracks[0].times[:count] >= reference.t[0] + settling) & \
                 (tracks[0].times[:count] <= reference.t[-1])
        worst = 0.0
        for j in range(len(tracks)):
            for k in range(j):
                a, b = formation.slots[j], formation.slots[k]
                nominal = np.hypot(a.along - b.along, a.left - b.left)
                d = np.hypot(*(tracks[j].poses[:count, :2] - tracks[k].poses[:count, :2]).T)
                worst = max(worst, float(np.max(np.abs(d[window] - nominal))))
        print('%-9s %-28s %-8s max pairwise distance change %.1f mm' % (name, file_name, 'all',
                                                                       1e3 * worst))
        if args.plot_dir:
            os.makedirs(args.plot_dir, exist_ok=True)
            path = os.path.join(args.plot_dir, 'formation_%s_%s.png'
                                % (name, os.path.splitext(file_name)[0]))
            try:
                draw_formation_figure(runs, path, '%s on %s' % (formation.name, name), settling)
                print('wrote %s' % path)
            except ImportError as error:
                print('no figure: %s' % error)
    return 0


if __name__ == '__main__':
    sys.exit(main())
