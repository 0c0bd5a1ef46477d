"""A path's stretches of one direction of travel, split at its cusps.

The navigation stack's convention: a pose heading that opposes the direction of travel marks a
stretch driven backwards (:attr:`Trajectory.travel_directions`). A cusp is where the direction
of travel reverses while the heading stays; a parking or docking manoeuvre has several.
:func:`split_at_cusps` cuts a path there into :class:`Piece` s, each in its *frame of travel*:
the headings of a backward piece turned by pi, so that they point along the travel and the
forward tracking law applies to it in the mirrored frame (:mod:`robust_tracker.control.navigation`).
No rclpy.
"""
import math
from dataclasses import dataclass

import numpy as np

from .trajectories import Trajectory


@dataclass(frozen=True)
class Piece:
    """One stretch of a path between cusps (or the path's ends).

    ``trajectory``: the stretch in its frame of travel (headings along the travel; for a timed
    path the original times); ``reverse``: driven backwards; ``first``, ``last``: indices of its
    first and last point in the original path; ``arc_offset``: arc length [m] of its first point
    along the original path."""

    trajectory: Trajectory
    reverse: bool
    first: int
    last: int
    arc_offset: float


def segment_directions(trajectory):
    """+1 / -1 per segment (forward / backward); a segment that does not move (a timed path
    standing still) keeps the direction of the last moving segment before it (the first moving
    one for a standing start), whatever its heading does meanwhile."""
    directions = np.array(trajectory.travel_directions, dtype=float)
    moving = np.diff(trajectory.arc_lengths) > 0.0
    index = np.where(moving, np.arange(moving.size), -1)
    index = np.maximum.accumulate(index)
    index = np.where(index < 0, int(np.argmax(moving)), index)
    return directions[index]


def split_at_cusps(trajectory):
    """The :class:`Piece` s of ``trajectory`` in driving order. A path driven forwards all the
    way is one piece holding the trajectory itself (unchanged)."""
    directions = segment_directions(trajectory)
    cusps = np.flatnonzero(np.diff(directions) != 0.0) + 1     # segment index where one starts
    if not cusps.size and directions[0] > 0.0:
        return [Piece(trajectory, False, 0, len(trajectory) - 1, 0.0)]
    starts = np.concatenate(([0], cusps))
    ends = np.concatenate((cusps, [directions.size]))         # exclusive segment index
    pieces = []
    for number, (start, end) in enumerate(zip(starts.tolist(), ends.tolist())):
        first, last = start, end                                # point indices
        reverse = bool(directions[start] < 0.0)
        theta = trajectory.theta
        if theta is not None:
            theta = np.asarray(theta[first:last + 1]) + (math.pi if reverse else 0.0)
        name = '%s[%d%s]' % (trajectory.name, number, ' backwards' if reverse else '')
        x, y = trajectory.x[first:last + 1], trajectory.y[first:last + 1]
        if trajectory.timed:
            piece = Trajectory(name, trajectory.t[first:last + 1], x, y, theta)
        else:
            piece = Trajectory.from_path(name, x, y, theta)
        pieces.append(Piece(piece, reverse, first, last, float(trajectory.arc_lengths[first])))
    return pieces
