#!/usr/bin/env python3
"""Print the simulator's real-time factor and the path-projection cost per call.

    .venv/bin/python bench/bench_simulator.py [--seconds S]

Real-time factor = simulated seconds per wall-clock second = steps/s x dt, for one robot in plain
Python, (a) holding a command, (b) with a new command every step (closed-loop use), (c) as (b)
with odometry noise. Projection: per call onto the figure-eight (1001 points) without and with a
hint, and per point in batch mode; Trajectory.sample per scalar call.
"""
import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.sim.robot import load_odometry_noise, load_robot_limits  # noqa: E402
from robust_tracker.sim.simulator import PioneerSimulator  # noqa: E402
from robust_tracker.reference.trajectories import builtin_trajectory  # noqa: E402


def real_time_factor(dt, sim_seconds, varying, noise, repeats=5):
    """Best of ``repeats`` runs (the machine is shared: the best run is the least disturbed)."""
    steps = int(sim_seconds / dt)
    best = math.inf
    for _ in range(repeats):
        sim = PioneerSimulator(load_robot_limits(), seed=1,
                               odom_noise=load_odometry_noise() if noise else None)
        step = sim.step
        command = sim.command
        start = time.perf_counter()
        if varying:
            for k in range(steps):
                command(0.4 + 0.3 * math.sin(0.01 * k), 0.5 * math.cos(0.013 * k))
                step(dt)
        else:
            for k in range(steps):
                if k % 10 == 0:   # a 10x slower controller refreshing the same command
                    command(0.5, 0.3)
                step(dt)
        best = min(best, time.perf_counter() - start)
    return steps / best * dt, best / steps


def per_call(function, count, repeats=5):
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(count):
            function()
        best = min(best, time.perf_counter() - start)
    return best / count


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=400.0,
                        help='simulated seconds per run (best of 5 runs per case)')
    args = parser.parse_args()
    print('simulator (one robot, plain Python):')
    for dt in (0.01, 0.02):
        for label, varying, noise in (('held command', False, False),
                                      ('new command every step', True, False),
                                      ('new command + odometry noise', True, True)):
            rtf, cost = real_time_factor(dt, args.seconds, varying, noise)
            print('  dt=%.2f s  %-30s real-time factor %8.0f x   (%.2f us/step)'
                  % (dt, label, rtf, cost * 1e6))
    eight = builtin_trajectory('figure_eight')
    rng = np.random.default_rng(0)
    px, py = rng.uniform(-1.5, 1.5, 2000), rng.uniform(-0.75, 0.75, 2000)
    points = list(zip(px.tolist(), py.tolist()))
    it = iter(points * 30)
    print('projection onto figure_eight (%d points, %.2f m):' % (len(eight), eight.length))
    print('  global search      %7.1f us/call' % (per_call(lambda: eight.project(*next(it)), 10000) * 1e6))
    it = iter(points * 30)
    print('  with hint (window) %7.1f us/call' % (per_call(lambda: eight.project(*next(it), hint=400), 10000) * 1e6))
    batch = per_call(lambda: eight.project(px, py), 5) / px.size
    print('  batch of %d      %7.2f us/point' % (px.size, batch * 1e6))
    times = iter(np.linspace(0.0, eight.duration, 20000).tolist() * 30)
    print('Trajectory.sample (scalar) %7.2f us/call' % (per_call(lambda: eight.sample(next(times)), 100000) * 1e6))


if __name__ == '__main__':
    main()
