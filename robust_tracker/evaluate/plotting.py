"""The paper's figure layout, for simulated runs and recorded bags alike.

Fig. 10/12/13a: the xy-plane (reference, robot, start, goal, a leader's track); Fig. 11: x(t) and
y(t) against the reference; the position and cross-track error over time; Fig. 13b: the
leader-follower distance. :func:`draw_run_figure` puts the panels of one run into one PNG (the
evaluator's ``--plot``), :func:`write_figure_files` writes them as separate PNGs (``bag_report``).
Both draw with the same panel functions from one :class:`RunTrace`.
"""
import os
from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass
class RunTrace:
    """What a figure shows of one run; times [s] from the reference start, positions [m]."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    trajectory: object = None            # robust_tracker.reference.trajectories.Trajectory
    robot_label: str = 'robot'
    leader_xy: Optional[tuple] = None    # (x, y) arrays of the leader's track
    leader_label: str = 'leader'
    tracker_error: Optional[tuple] = None   # (t, position error, cross-track error) as reported
    distance: Optional[tuple] = None     # (t, distance [m]) of a leader follower
    distance_label: str = 'distance'
    time_note: str = ''                  # appended to the time axis label

    def reference(self):
        """(ref_x, ref_y, label) at the trace's times: the timed reference, or the closest path
        point of an untimed path; (None, None, None) without a trajectory."""
        trajectory = self.trajectory
        if trajectory is None:
            return None, None, None
        if trajectory.timed:
            ref_x, ref_y, _, _, _ = trajectory.sample(np.maximum(self.t, float(trajectory.t[0])))
            return ref_x, ref_y, 'reference'
        _, _, _, ref_x, ref_y = trajectory.project(self.x, self.y)
        return ref_x, ref_y, 'closest path point'


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def draw_xy_plane(axis, trace, title):
    """Figs. 10, 12, 13a: the xy-plane."""
    trajectory = trace.trajectory
    if trajectory is not None:
        axis.plot(trajectory.x, trajectory.y, 'k--', label='reference')
        axis.plot(trajectory.x[-1], trajectory.y[-1], 'kx', markersize=10, label='goal')
    if trace.leader_xy is not None and len(trace.leader_xy[0]):
        axis.plot(trace.leader_xy[0], trace.leader_xy[1], 'r', label=trace.leader_label)
        axis.plot(trace.leader_xy[0][0], trace.leader_xy[1][0], 'ro')
    axis.plot(trace.x, trace.y, 'b', label=trace.robot_label)
    axis.plot(trace.x[0], trace.y[0], 'bo', label='start')
    axis.set_aspect('equal', adjustable='datalim')
    axis.set_xlabel('x [m]')
    axis.set_ylabel('y [m]')
    axis.grid(True, alpha=0.3)
    axis.legend(loc='best', fontsize='small')
    axis.set_title(title)


def draw_xy_time(axes, trace):
    """Fig. 11: x(t) and y(t) against the reference, on two axes."""
    ref_x, ref_y, ref_label = trace.reference()
    for axis, robot, ref, label in ((axes[0], trace.x, ref_x, 'x [m]'),
                                    (axes[1], trace.y, ref_y, 'y [m]')):
        if ref is not None:
            axis.plot(trace.t, ref, 'k--', label=ref_label)
        axis.plot(trace.t, robot, 'b', label='robot')
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
        axis.legend(loc='best', fontsize='small')


def has_error_panel(trace):
    return trace.trajectory is not None or trace.tracker_error is not None


def draw_error(axis, trace):
    """Position error (time-indexed reference; the cross-track error on an untimed path) and
    cross-track error [mm] over time, and the tracker's own report where there is one."""
    trajectory = trace.trajectory
    if trajectory is not None:
        cross = trajectory.project(trace.x, trace.y)[1]
        if trajectory.timed:
            ref_x, ref_y, _ = trace.reference()
            error = np.hypot(trace.x - ref_x, trace.y - ref_y)
        else:
            error = cross
        axis.plot(trace.t, 1000 * error, 'r', label='position error')
        axis.plot(trace.t, 1000 * cross, 'g', label='cross-track error')
    if trace.tracker_error is not None:
        te, position, cross = trace.tracker_error
        axis.plot(te, 1000 * position, 'r:', label='position error (tracker)')
        axis.plot(te, 1000 * np.abs(cross), 'g:', label='|cross-track| (tracker)')
    axis.set_xlabel('t [s]' + trace.time_note)
    axis.set_ylabel('error [mm]')
    axis.grid(True, alpha=0.3)
    axis.legend(loc='best', fontsize='small')


def draw_distance(axis, trace, time_label='t [s]'):
    """Fig. 13b: the leader-follower distance over time."""
    t, distance = trace.distance
    axis.plot(t, distance, 'm', label=trace.distance_label)
    axis.set_xlabel(time_label)
    axis.set_ylabel('leader-follower distance [m]')
    axis.grid(True, alpha=0.3)
    axis.legend(loc='best', fontsize='small')


def draw_run_figure(trace, path, title):
    """One PNG: the xy-plane on the left; x(t), y(t) and the error on the right."""
    plt = _pyplot()
    figure = plt.figure(figsize=(11, 7.5))
    grid = figure.add_gridspec(3, 2, width_ratios=(1.2, 1))
    draw_xy_plane(figure.add_subplot(grid[:, 0]), trace, title)
    draw_xy_time([figure.add_subplot(grid[0, 1]), figure.add_subplot(grid[1, 1])], trace)
    if has_error_panel(trace):
        draw_error(figure.add_subplot(grid[2, 1]), trace)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def write_figure_files(trace, directory, title, distance_time_label='t [s]'):
    """Separate PNGs in ``directory``: xy_plane.png, xy_time.png, error.png (with a reference or
    the tracker's report) and distance.png (with a distance); returns their paths in that order."""
    plt = _pyplot()
    os.makedirs(directory, exist_ok=True)
    written = []

    def save(figure, name):
        path = os.path.join(directory, name)
        figure.tight_layout()
        figure.savefig(path, dpi=100)
        plt.close(figure)
        written.append(path)

    figure, axis = plt.subplots(figsize=(7, 6))
    draw_xy_plane(axis, trace, '%s: xy-plane' % title)
    save(figure, 'xy_plane.png')

    figure, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    draw_xy_time(axes, trace)
    axes[0].set_title('%s: x(t) and y(t)' % title)
    axes[1].set_xlabel('t [s]' + trace.time_note)
    save(figure, 'xy_time.png')

    if has_error_panel(trace):
        figure, axis = plt.subplots(figsize=(8, 4))
        draw_error(axis, trace)
        axis.set_title('%s: tracking error' % title)
        save(figure, 'error.png')

    if trace.distance is not None:
        figure, axis = plt.subplots(figsize=(8, 4))
        draw_distance(axis, trace, distance_time_label)
        axis.set_title('%s: leader-follower distance' % title)
        save(figure, 'distance.png')
    return written
