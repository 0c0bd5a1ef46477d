"""Static obstacles of the simulated world: axis-aligned boxes the lasers see and the robots hit.

An obstacle is given as ``(x, y, width, length)``: its centre [m] in the world (odom) frame, its
extent along x (``width``) and along y (``length``). Internally every body is a
:func:`robust_tracker.sim.laser.box_corners` row ``(cx, cy, heading, extent along the heading,
extent across)``; :func:`boxes_overlap` tells whether a robot's footprint touches any of them and
:func:`box_gap` how far apart two boxes are. Plain numpy, no rclpy.
"""
import math

import numpy as np

from .laser import box_corners
from .simulator import SimulatorError


def obstacle_rows(values, what='obstacles'):
    """A flat list ``[x, y, width, length, ...]`` [m] as box rows (cx, cy, 0, width, length),
    shape (n, 5); raises :class:`SimulatorError` naming what is wrong."""
    if isinstance(values, (str, bytes)) or any(isinstance(v, (bool, str, bytes)) for v in values):
        raise SimulatorError('%s must be a flat list of numbers x, y, width, length, ..., got %r'
                             % (what, values))
    try:
        flat = [float(v) for v in values]
    except (TypeError, ValueError):
        raise SimulatorError('%s must be a flat list of numbers x, y, width, length, ..., got %r'
                             % (what, values)) from None
    if len(flat) % 4:
        raise SimulatorError('%s needs a multiple of 4 numbers (x, y, width, length per box), got '
                             '%d' % (what, len(flat)))
    if not all(math.isfinite(v) for v in flat):
        raise SimulatorError('%s must be finite, got %r' % (what, flat))
    boxes = np.asarray(flat, dtype=float).reshape(-1, 4)
    if np.any(boxes[:, 2:] <= 0.0):
        raise SimulatorError('%s: every box needs a width and a length > 0 m, got %r'
                             % (what, boxes.tolist()))
    return np.column_stack((boxes[:, 0], boxes[:, 1], np.zeros(len(boxes)), boxes[:, 2],
                            boxes[:, 3]))


def _axes(corners):
    """The two edge normals of each box, shape (n, 2, 2)."""
    edges = np.stack((corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 1]), axis=1)
    normals = np.stack((-edges[..., 1], edges[..., 0]), axis=-1)
    return normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def boxes_overlap(box, boxes):
    """Per row of ``boxes``, True when it and ``box`` (rows ``(cx, cy, heading, length,
    width)``) overlap or touch: no separating axis among the four edge normals."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 5)
    if not boxes.size:
        return np.zeros(0, dtype=bool)
    a = box_corners(np.asarray(box, dtype=float).reshape(1, 5))          # (1, 4, 2)
    b = box_corners(boxes)                                                # (n, 4, 2)
    axes = np.concatenate((np.repeat(_axes(a), len(boxes), axis=0), _axes(b)), axis=1)  # (n, 4, 2)
    pa = np.einsum('nkd,cd->nkc', axes, a[0])                            # (n, 4 axes, 4 corners)
    pb = np.einsum('nkd,ncd->nkc', axes, b)
    separated = (pa.max(axis=2) < pb.min(axis=2)) | (pb.max(axis=2) < pa.min(axis=2))
    return ~separated.any(axis=1)


def _point_segment_distances(points, starts, ends):
    """Distance of every point (p, 2) to every segment (s, 2)-(s, 2), shape (p, s)."""
    d = ends - starts
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    rel = points[:, None, :] - starts[None, :, :]
    u = np.clip(np.sum(rel * d[None], axis=2) / length2[None], 0.0, 1.0)
    foot = starts[None] + u[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - foot, axis=2)


def box_gap(first, second):
    """Distance [m] between two boxes (rows ``(cx, cy, heading, length, width)``), 0 when they
    overlap or touch."""
    if boxes_overlap(first, second)[0]:
        return 0.0
    a = box_corners(np.asarray(first, dtype=float).reshape(1, 5))[0]
    b = box_corners(np.asarray(second, dtype=float).reshape(1, 5))[0]
    return float(min(_point_segment_distances(a, b, np.roll(b, -1, axis=0)).min(),
                     _point_segment_distances(b, a, np.roll(a, -1, axis=0)).min()))
