#!/usr/bin/env python3
"""Print the simulator's real-time factor and the path-projection cost per call.

    .venv/bin/python bench/bench_simulator.py [--seconds S]

Real-time factor = simulated seconds per wall-clock second = steps/s x dt, for one robot in plain
Python, (a) holding a command, (b) with a new command every step (closed-loop use), (c) as (b)
with odometry noise. Multi-robot world (robust_tracker.sim.multi_robot, issue 14): N = 1, 3, 5, 10
robots in a column on the pioneer_sim_node grid (100 Hz steps, a new command per robot at 10 Hz,
every robot's 181-beam laser at 10 Hz seeing the others and four walls, range noise on), printed
as ms of wall time per simulated second, per robot, and the real-time factor (target >= 100x at
N = 10). Projection: per call onto the figure-eight (1001 points) without and with a
hint, and per point in batch mode; Trajectory.sample per scalar call.
"""
import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from robust_tracker.sim.laser import load_laser_config  # noqa: E402
from robust_tracker.sim.multi_robot import MultiRobotWorld, RobotSpec, lineup_poses  # noqa: E402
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


ROOM = [(-20.0, -20.0, 20.0, -20.0), (20.0, -20.0, 20.0, 20.0), (20.0, 20.0, -20.0, 20.0),
        (-20.0, 20.0, -20.0, -20.0)]   # m, four walls around the column


def world_cost(count, sim_seconds, repeats=3, sim_rate=100.0, scan_rate=10.0, command_rate=10.0):
    """Best-of-``repeats`` wall time [s] per simulated second of a ``count``-robot world stepped
    as pioneer_sim_node does: ``sim_rate`` steps, ``scan_rate`` scans of every laser (one
    vectorised call), a new command for every robot at ``command_rate``."""
    limits, laser = load_robot_limits(), load_laser_config()
    dt = 1.0 / sim_rate
    steps = int(round(sim_seconds * sim_rate))
    scan_every = int(round(sim_rate / scan_rate))
    command_every = int(round(sim_rate / command_rate))
    best = cpu = math.inf
    for _ in range(repeats):
        poses = lineup_poses((0.0, 0.0, 0.3), count, 1.0)
        world = MultiRobotWorld([RobotSpec('robot_%d' % i, pose, seed=i) for i, pose in enumerate(poses)],
                                limits, laser, ROOM)
        rng = np.random.default_rng(1)
        start, start_cpu = time.perf_counter(), time.process_time()
        for k in range(steps):
            if k % command_every == 0:
                for i in range(count):
                    world.command(i, 0.3 + 0.1 * math.sin(0.01 * k + i), 0.2 * math.cos(0.013 * k + i))
            world.step(dt)
            if k % scan_every == 0:
                world.scan(rng)
        best = min(best, time.perf_counter() - start)
        cpu = min(cpu, time.process_time() - start_cpu)
    return best / sim_seconds, cpu / sim_seconds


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
    print('multi-robot world (100 Hz steps, commands at 10 Hz, all lasers at 10 Hz, 181 beams, '
          'range noise):')
    print('  (wall clock, best of 3; CPU time of this process in brackets: the machine may be shared)')
    for count in (1, 3, 5, 10):
        cost, cpu = world_cost(count, min(args.seconds, 60.0))
        print('  N = %2d  %6.2f ms per simulated second (%5.2f)  %5.3f ms per simulated second per '
              'robot (%5.3f)  real-time factor %5.0f x (%5.0f x)'
              % (count, cost * 1e3, cpu * 1e3, cost * 1e3 / count, cpu * 1e3 / count, 1.0 / cost,
                 1.0 / cpu))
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
