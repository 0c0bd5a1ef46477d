"""When was a laser scan taken, relative to its stamp? Estimated from a recording's static scene.

A driver may stamp a scan when it has been read rather than when its sweep was taken (the Neato's
``neato_node2`` stamps about 0.25 s late), and a pose source may run on another clock, so the robot
pose at the stamp is not the pose the scan was taken from. While the robot turns, every wall then
appears to rotate about it by ``yaw rate x latency`` (0.3 rad/s x 0.25 s puts a wall 4 m away 0.3 m
off), and where the yaw rate changes (a turn starts or ends) fragments of walls and furniture
"move" from scan to scan: the leader tracker sees movers that are not there. The latency is a
property of the laser driver and the pose source, like the laser's mounting: measured once per robot
(``leader_replay --scan-latency auto``) and given to the leader follower (its ``scan_latency``
parameter), which then takes the robot pose at ``stamp - scan_latency``.

:func:`estimate_scan_latency` finds the latency ``L`` for which pairs of scans, each placed with the
robot pose at ``stamp - L``, agree best. For a pair (an earlier and a later scan, ``gaps`` scans
apart, between which the robot moved or turned) and each candidate ``L`` (``candidates``), the later
scan's returns are carried into the earlier scan's laser frame and compared with the earlier scan's
range on the beam they fall on (projective association: one array lookup per return); the pair's
cost is the median of those range differences (walls and furniture dominate a median; people,
occlusions and dropouts do not). At a constant velocity the pose change between two scans does not
depend on ``L``, so pairs farther apart, which span more changes of velocity, tell more. The
candidate of least mean cost over all pairs, refined by a parabola through its neighbours, is the
estimate. It is significant when its cost lies ``min_z`` standard errors below that of ``L = 0``,
judged over blocks of ``block_time`` seconds (pairs share scans and are correlated; each block's mean
cost difference is one sample), at least ``min_blocks`` of them. Plain numpy; no rclpy.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ScanLatencyEstimate:
    """``latency`` [s]: the scans were taken this long before their stamps (negative: after), the
    minimum of ``costs`` [m] (the mean pair cost) over ``candidates`` [s]; ``pairs`` the scan pairs
    that told (the robot moved or turned between them), in ``blocks`` blocks; ``z`` how many
    standard errors the best candidate's cost lies below that of latency 0; ``significant``:
    ``z >= min_z`` over at least ``min_blocks`` blocks."""

    latency: float
    candidates: np.ndarray
    costs: np.ndarray
    pairs: int
    blocks: int
    z: float
    significant: bool

    @property
    def at_edge(self):
        """The minimum lies at an end of the candidates: the true latency may lie beyond them."""
        k = int(np.argmin(self.costs))
        return k == 0 or k == len(self.costs) - 1

    @property
    def chosen(self):
        """The latency to use [s]: the estimate where it is significant, else 0 (the stamps kept)."""
        return self.latency if self.significant else 0.0


def _laser_poses(stamps, t, x, y, yaw, mount):
    """Laser poses at ``stamps`` from the robot poses (t, x, y, unwrapped yaw): complex positions
    and headings."""
    px = np.interp(stamps, t, x)
    py = np.interp(stamps, t, y)
    heading = np.interp(stamps, t, yaw)
    return px + 1j * py + np.exp(1j * heading) * complex(mount[0], mount[1]), heading + mount[2]


def _pair_costs(earlier, later, candidates, poses, mount, min_returns):
    """Median range difference per candidate latency of the ``later`` scan's returns carried into
    the ``earlier`` scan's laser frame (the module docstring), or None when fewer than
    ``min_returns`` returns compare. A scan: (stamp, ranges, angle_min, angle_increment,
    range_min, range_max)."""
    t0, r0, a0, inc0, rmin0, rmax0 = earlier
    t1, r1, a1, inc1, rmin1, rmax1 = later
    valid0 = (r0 >= rmin0) & (r0 <= rmax0)
    k1 = np.flatnonzero((r1 >= rmin1) & (r1 <= rmax1))
    if k1.shape[0] < min_returns or np.count_nonzero(valid0) < min_returns:
        return None
    z1 = r1[k1] * np.exp(1j * (a1 + inc1 * k1))                      # later returns, its laser frame
    p0, h0 = _laser_poses(t0 - candidates, *poses, mount)
    p1, h1 = _laser_poses(t1 - candidates, *poses, mount)
    q = np.exp(1j * (h1 - h0))[:, None] * z1[None, :] + ((p1 - p0) * np.exp(-1j * h0))[:, None]
    n0 = r0.shape[0]
    beam = np.rint((np.angle(q) - a0) / inc0)
    if abs(inc0 * n0) >= 2.0 * math.pi - 1.5 * abs(inc0):          # a full circle: the beams wrap
        beam = np.mod(beam, n0)
    inside = (beam >= 0) & (beam < n0)
    beam = np.where(inside, beam, 0).astype(np.intp)
    ok = inside & valid0[beam]
    counts = np.count_nonzero(ok, axis=1)
    if counts.min() < min_returns:
        return None
    # each row's median over its compared returns (the others sorted past them as +inf)
    diff = np.sort(np.where(ok, np.abs(np.abs(q) - r0[beam]), np.inf), axis=1)
    return diff[np.arange(diff.shape[0]), (counts - 1) // 2]


def estimate_scan_latency(records, laser_mount, cfg):
    """The latency of a recording's scan stamps against its robot poses (module docstring).

    ``records``: the scans in stamp order, each with ``stamp``, ``ego_pose`` (the robot pose at
    the stamp) and the ``LaserScan`` fields ``ranges``, ``angle_min``, ``angle_increment``,
    ``range_min``, ``range_max`` (:class:`robust_tracker.bags.scan_replay.ScanRecord`);
    ``laser_mount`` the laser's (x, y, yaw) in the robot's frame; ``cfg`` the ``scan_timing``
    section (:class:`.config.ScanTimingConfig`). Returns a :class:`ScanLatencyEstimate`, or None
    when the robot never moved or turned between two scans (nothing tells the latency)."""
    candidates = np.unique(np.append(np.asarray(cfg.candidates, dtype=float), 0.0))
    zero = int(np.flatnonzero(candidates == 0.0)[0])
    t = np.array([r.stamp for r in records], dtype=float)
    if t.shape[0] < 2:
        return None
    pose = np.array([r.ego_pose for r in records], dtype=float)
    poses = (t, pose[:, 0], pose[:, 1], np.unwrap(pose[:, 2]))
    mount = tuple(float(v) for v in laser_mount)
    scans = [(r.stamp, np.asarray(r.ranges, dtype=float), r.angle_min, r.angle_increment, r.range_min,
              r.range_max) for r in records]
    # poses at stamp - L exist for every candidate L only inside the recorded span
    first, last = t[0] + max(0.0, candidates[-1]), t[-1] + min(0.0, candidates[0])
    total = np.zeros(len(candidates))
    pairs = 0
    blocks = []                    # per block: [start stamp, sum of gains, pairs]
    for j in range(t.shape[0]):
        if t[j] > last:
            break
        for gap in cfg.gaps:
            i = j - gap
            if i < 0 or t[i] < first:
                continue
            if (abs(poses[3][j] - poses[3][i]) < cfg.min_turn
                    and math.hypot(pose[j, 0] - pose[i, 0], pose[j, 1] - pose[i, 1]) < cfg.min_motion):
                continue
            cost = _pair_costs(scans[i], scans[j], candidates, poses, mount, cfg.min_returns)
            if cost is None:
                continue
            total += cost
            pairs += 1
            gain = cost[zero] - cost
            if blocks and t[j] - blocks[-1][0] < cfg.block_time:
                blocks[-1][1] = blocks[-1][1] + gain
                blocks[-1][2] += 1
            else:
                blocks.append([t[j], gain, 1])
    if pairs == 0:
        return None
    costs = total / pairs
    best = int(np.argmin(costs))
    latency = float(candidates[best])
    if 0 < best < len(costs) - 1:
        c_left, c_mid, c_right = costs[best - 1:best + 2]
        curvature = c_left - 2.0 * c_mid + c_right
        if curvature > 0.0:
            step = 0.5 * (candidates[best + 1] - candidates[best - 1])
            latency += float(np.clip(0.5 * (c_left - c_right) / curvature, -0.5, 0.5)) * step
    samples = np.array([b[1][best] / b[2] for b in blocks])
    z = 0.0
    if len(samples) > 1 and samples.std(ddof=1) > 0.0:
        z = float(samples.mean() / (samples.std(ddof=1) / math.sqrt(len(samples))))
    return ScanLatencyEstimate(latency, candidates, costs, pairs, len(samples), z,
                               len(samples) >= cfg.min_blocks and z >= cfg.min_z)
