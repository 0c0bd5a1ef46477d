"""Convoy metrics: spacing, wrong-target scans and string stability of a column of robots.

Robot 0 tracks a path; robot k (a follower) follows robot k-1 with its own laser, as the seed
paper's follower of Sect. 6.1 follows its leader "keeping a predetermined distance" (Fig. 13b:
the relative distance). Everything here works on plain arrays from the robots' ground truth
(the simulator's ``<ns>/ground_truth``) and each follower's leader estimate (``<ns>/leader_pose``
of ``leader_follower_node``, in the follower's odometry frame), so the demo, the integration
test and ``bag_report`` compute the same figures. No rclpy.

* **Spacing** of follower k: the Euclidean distance between its true centre and its
  predecessor's (interpolated to the follower's stamps), and its error against
  ``follow_distance``. A follower has **caught up** the first time, after it started moving, that
  its spacing comes within ``catch_up_tolerance`` of ``follow_distance``; min/mean/max are taken
  from then on.
* **Wrong-target scans**: leader estimates (one per scan while the leader is tracked) nearer
  another robot than the predecessor, or farther than ``wrong_target_distance`` from it.
* **String stability** after a speed step of the leader's reference: for follower k >= 2,
  ``peak |spacing error| of k / peak |spacing error| of k-1`` within ``step_window`` after the
  step (<= 1: the disturbance does not grow down the chain). The first follower's predecessor,
  robot 0, keeps no spacing, so its ratio is ``None``.
"""
import math
import os
from dataclasses import dataclass

import numpy as np

from ..config import config_path, load_yaml, require, require_section
from .metrics import json_ready


class ConvoyError(ValueError):
    """Series handed to the convoy metrics are unusable (the message says why)."""


@dataclass(frozen=True)
class ConvoyMetricsConfig:
    """The ``metrics:`` numbers of ``config/convoy.yaml`` plus the follow distance [m, s, m/s]."""

    follow_distance: float
    band: float
    catch_up_tolerance: float
    start_motion: float
    wrong_target_distance: float
    speed_step_min: float
    step_window: float


@dataclass(frozen=True)
class LinkLossConfig:
    """The ``link_loss:`` scenario of ``config/convoy.yaml`` and its targets [s, m]."""

    before_step: float
    duration: float
    recovery: float
    min_spacing: float


@dataclass(frozen=True)
class ConvoyConfig:
    """``config/convoy.yaml``: the run (robots, reference, start column, timing), its metrics and
    the link-loss scenario."""

    robots: int
    trajectory: str
    spacing: float
    reference_delay: float
    hold_after_end: float
    metrics: ConvoyMetricsConfig
    link_loss: LinkLossConfig
    rooms: dict = None

    def names(self, count=None):
        """Namespaces ``robot_0`` ... of a convoy of ``count`` (default: :attr:`robots`) robots."""
        return ['robot_%d' % i for i in range(self.robots if count is None else count)]

    def walls(self, trajectory=None):
        """The simulator's walls (an ``(n, 4)`` list of world segments [m]) around the convoy on
        ``trajectory`` (default: :attr:`trajectory`): the room of ``convoy.rooms``, none without one."""
        room = (self.rooms or {}).get(trajectory or self.trajectory)
        if room is None:
            return []
        x0, y0, x1, y1 = room
        return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


def load_convoy_config(path=None, follow_distance=None):
    """Read ``config/convoy.yaml`` (or ``path``); ``follow_distance`` [m] defaults to
    ``reference.follow_distance`` of ``config/leader_follower.yaml`` (what the followers keep)."""
    path = path or config_path('convoy.yaml')
    data = load_yaml(path)
    run = require_section(data, 'convoy', path)
    section = require_section(data, 'metrics', path)
    if follow_distance is None:
        lf_path = config_path('leader_follower.yaml')
        follow_distance = require(load_yaml(lf_path), 'reference.follow_distance', lf_path, positive=True)
    robots = require(run, 'robots', path, positive=True)
    if int(robots) != robots or robots < 2:
        from ..config import ConfigError
        raise ConfigError('%s: convoy.robots must be a whole number >= 2, got %r' % (path, robots))
    trajectory = run.get('trajectory')
    if not isinstance(trajectory, str) or not trajectory:
        from ..config import ConfigError
        raise ConfigError('%s: convoy.trajectory must be a built-in trajectory name' % path)
    metrics = ConvoyMetricsConfig(
        follow_distance=float(follow_distance),
        band=require(section, 'band', path, positive=True),
        catch_up_tolerance=require(section, 'catch_up_tolerance', path, positive=True),
        start_motion=require(section, 'start_motion', path, positive=True),
        wrong_target_distance=require(section, 'wrong_target_distance', path, positive=True),
        speed_step_min=require(section, 'speed_step_min', path, positive=True),
        step_window=require(section, 'step_window', path, positive=True))
    loss = require_section(data, 'link_loss', path)
    link_loss = LinkLossConfig(
        before_step=require(loss, 'before_step', path, minimum=0.0),
        duration=require(loss, 'duration', path, positive=True),
        recovery=require(loss, 'recovery', path, positive=True),
        min_spacing=require(loss, 'min_spacing', path, positive=True))
    rooms = run.get('rooms', {}) or {}
    if not isinstance(rooms, dict) or not all(
            isinstance(v, list) and len(v) == 4 and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                          and math.isfinite(c) for c in v)
            and v[0] < v[2] and v[1] < v[3] for v in rooms.values()):
        from ..config import ConfigError
        raise ConfigError('%s: convoy.rooms must map trajectory names to [x_min, y_min, x_max, y_max] with '
                          'x_min < x_max and y_min < y_max' % path)
    return ConvoyConfig(robots=int(robots), trajectory=trajectory, rooms={k: [float(c) for c in v] for k, v in rooms.items()},
                        spacing=require(run, 'spacing', path, positive=True),
                        reference_delay=require(run, 'reference_delay', path, minimum=0.0),
                        hold_after_end=require(run, 'hold_after_end', path, minimum=0.0),
                        metrics=metrics, link_loss=link_loss)


def as_track(rows, what, columns=3):
    """``rows`` of (t [s], x [m], y [m][, theta [rad]]) as a float array sorted by time, finite
    rows only; at least two samples."""
    try:
        array = np.asarray(rows, dtype=float)
    except (TypeError, ValueError):
        raise ConvoyError('%s must be rows of numbers (t, x, y...), got %r' % (what, rows)) from None
    if array.ndim != 2 or array.shape[1] < columns:
        raise ConvoyError('%s must have rows of at least %d numbers, got shape %s'
                          % (what, columns, array.shape))
    array = array[np.isfinite(array[:, :columns]).all(axis=1)]
    if array.shape[0] < 2:
        raise ConvoyError('%s holds fewer than two finite samples' % what)
    return array[np.argsort(array[:, 0], kind='stable')]


def _at(track, times, column):
    """``track[:, column]`` interpolated to ``times`` (NaN outside the track's time span)."""
    values = np.interp(times, track[:, 0], track[:, column])
    return np.where((times >= track[0, 0]) & (times <= track[-1, 0]), values, np.nan)


def spacing(follower, predecessor):
    """``(t, distance)``: the Euclidean distance [m] between the true centres of ``follower`` and
    ``predecessor`` (tracks of (t, x, y)) at the follower's stamps within the predecessor's span."""
    follower = as_track(follower, 'follower track')
    predecessor = as_track(predecessor, 'predecessor track')
    t = follower[:, 0]
    px, py = _at(predecessor, t, 1), _at(predecessor, t, 2)
    keep = np.isfinite(px)
    return t[keep], np.hypot(px[keep] - follower[keep, 1], py[keep] - follower[keep, 2])


def caught_up_time(follower, t, distance, follow_distance, tolerance, start_motion):
    """The first time [s] at which the follower, having moved ``start_motion`` [m] from where it
    started, has its spacing ``distance`` (at ``t``) within ``tolerance`` of ``follow_distance``;
    ``None`` if it never has."""
    follower = as_track(follower, 'follower track')
    moved = np.hypot(follower[:, 1] - follower[0, 1], follower[:, 2] - follower[0, 2]) >= start_motion
    if not moved.any():
        return None
    started = follower[np.argmax(moved), 0]
    close = (t >= started) & (np.abs(np.asarray(distance) - follow_distance) <= tolerance)
    return float(t[np.argmax(close)]) if close.any() else None


def estimates_in_world(estimates, follower_odom=None, follower_truth=None):
    """Leader estimates ``(t, x, y)`` of a follower, given in its odometry frame, in the world
    frame: each moved by the follower's odometry error at its stamp (true pose composed with the
    inverse of the odometry pose, both interpolated). Without ``follower_odom`` the odometry
    frame is the world frame (the simulator's odometry without noise)."""
    estimates = as_track(estimates, 'leader estimates')
    if follower_odom is None:
        return estimates[:, :3]
    odom = as_track(follower_odom, 'follower odometry', columns=4)
    truth = as_track(follower_truth, 'follower ground truth', columns=4)
    t = estimates[:, 0]
    ox, oy = _at(odom, t, 1), _at(odom, t, 2)
    oth = np.interp(t, odom[:, 0], np.unwrap(odom[:, 3]))
    tx, ty = _at(truth, t, 1), _at(truth, t, 2)
    tth = np.interp(t, truth[:, 0], np.unwrap(truth[:, 3]))
    dx, dy = estimates[:, 1] - ox, estimates[:, 2] - oy       # estimate relative to the odom pose
    c, s = np.cos(-oth), np.sin(-oth)
    lx, ly = c * dx - s * dy, s * dx + c * dy                  # ... in the robot frame
    c, s = np.cos(tth), np.sin(tth)
    out = np.column_stack([t, tx + c * lx - s * ly, ty + s * lx + c * ly])
    return out[np.isfinite(out).all(axis=1)]


def wrong_target_scans(estimates, tracks, follower, predecessor, max_distance):
    """Count of leader estimates ``(t, x, y)`` (world frame, one per tracked scan) that are not on
    the predecessor: nearer another robot's true centre than the predecessor's, or farther than
    ``max_distance`` [m] from it. ``tracks``: ``{name: (t, x, y) rows}`` of every robot;
    ``follower``/``predecessor``: names in it. Estimates outside the predecessor's time span
    are not judged. Returns ``(wrong, judged)``."""
    estimates = as_track(estimates, 'leader estimates')
    t = estimates[:, 0]
    centres = {}
    for name, rows in tracks.items():
        if name == follower:
            continue
        track = as_track(rows, 'track of %s' % name)
        centres[name] = np.hypot(_at(track, t, 1) - estimates[:, 1], _at(track, t, 2) - estimates[:, 2])
    if predecessor not in centres:
        raise ConvoyError('no track of the predecessor %r' % (predecessor,))
    own = centres[predecessor]
    judged = np.isfinite(own)
    wrong = judged & (own > max_distance)
    for name, gap in centres.items():
        if name != predecessor:
            wrong |= judged & np.isfinite(gap) & (gap < own)
    return int(np.count_nonzero(wrong)), int(np.count_nonzero(judged))


def speed_step_time(reference, min_step):
    """Time [s] of the largest rise of the path speed in ``reference`` rows (t, x, y) between
    neighbouring segments, if it is at least ``min_step`` [m/s]; else ``None``."""
    reference = as_track(reference, 'reference')
    dt = np.diff(reference[:, 0])
    ok = dt > 0.0
    if np.count_nonzero(ok) < 2:
        return None
    speed = np.hypot(np.diff(reference[:, 1]), np.diff(reference[:, 2]))[ok] / dt[ok]
    starts = reference[:-1, 0][ok]
    rise = np.diff(speed)
    k = int(np.argmax(rise))
    return float(starts[k + 1]) if rise[k] >= min_step else None


def string_stability(errors, step_time, window):
    """Peak ``|spacing error|`` of each follower within ``window`` s after ``step_time`` and the
    ratio of each follower's peak to its predecessor follower's (``None`` for the first follower,
    and where a peak is undefined). ``errors``: list of ``(t, error)`` per follower, in convoy
    order. Returns ``(peaks, ratios)``."""
    peaks = []
    for t, error in errors:
        t, error = np.asarray(t, dtype=float), np.asarray(error, dtype=float)
        inside = (t >= step_time) & (t <= step_time + window)
        peaks.append(float(np.max(np.abs(error[inside]))) if inside.any() else None)
    ratios = [None]
    for before, after in zip(peaks[:-1], peaks[1:]):
        ratios.append(after / before if before and after is not None else None)
    return peaks, ratios


def back_in_band(t, distance, follow_distance, band, since, until=math.inf):
    """Seconds after ``since`` until the spacing ``distance`` (at ``t``) is within ``band`` of
    ``follow_distance`` for good (up to ``until``): 0 if it never left the band; ``None`` if it
    is still outside at ``until``."""
    t, distance = np.asarray(t, dtype=float), np.asarray(distance, dtype=float)
    inside = (t >= since) & (t <= until)
    if not inside.any():
        return None
    t, out = t[inside], np.abs(distance[inside] - follow_distance) > band
    if not out.any():
        return 0.0
    last = int(np.flatnonzero(out)[-1])
    if last == t.shape[0] - 1:
        return None
    return float(t[last + 1] - since)


def convoy_metrics(names, truths, estimates, config, reference=None, odoms=None, gaps=None,
                   link_loss=None):
    """The convoy's figures, ``{'followers': [...]}`` in the issue's ``--json`` layout plus detail.

    ``names``: the robots in convoy order (``names[0]`` tracks the path); ``truths``: ``{name:
    (t, x, y[, theta]) rows}`` of their ground truth; ``estimates``: ``{follower: (t, x, y) rows}``
    of each follower's leader estimate in its odometry frame (absent or empty: no scan judged);
    ``config``: a :class:`ConvoyMetricsConfig`; ``reference``: robot 0's reference rows
    (t, x, y) with the speed step (``None``: no string stability); ``odoms``: ``{follower:
    (t, x, y, theta)}`` odometry, to put the estimates in the world frame when it is noisy (with
    the follower's truth rows carrying theta); ``gaps``: ``{follower: (t, gap) rows}`` of the gap
    each follower was keeping (``follow_gap`` of leader_follower_node: a time headway's,
    ramping), against which the string-stability errors are taken (absent: ``follow_distance``);
    ``link_loss``: (start, end) [s] of a link loss.

    Per follower: ``spacing_min_m``/``mean``/``max`` once caught up and while robot 0's reference
    runs (until its last point: a convoy on the move; ``None`` if it never caught up),
    ``caught_up_s`` (from the first ground-truth stamp of robot 0), ``max_spacing_error_m``
    once caught up, ``closest_m`` (the nearest it came to its predecessor, whole run),
    ``wrong_target_scans`` (and ``judged_scans``), ``peak_error_after_step_m`` and
    ``string_stability_ratio`` (of ``spacing - gap``); with ``link_loss``: ``back_in_band_s``
    (:func:`back_in_band` from the link's return), ``fallback_peak_m`` and ``fallback_ratio``
    (the string-stability peaks and ratio while the link is down).
    """
    if len(names) < 2:
        raise ConvoyError('a convoy needs at least two robots, got %r' % (list(names),))
    tracks = {name: as_track(truths[name], 'ground truth of %s' % name) for name in names}
    origin = float(tracks[names[0]][0, 0])
    step = None if reference is None else speed_step_time(reference, config.speed_step_min)
    end = math.inf if reference is None else float(as_track(reference, 'reference')[-1, 0])
    followers, errors = [], []
    for k in range(1, len(names)):
        name, ahead = names[k], names[k - 1]
        t, distance = spacing(tracks[name], tracks[ahead])
        caught = caught_up_time(tracks[name], t, distance, config.follow_distance,
                                config.catch_up_tolerance, config.start_motion)
        entry = {'name': name, 'predecessor': ahead, 'spacing_min_m': None, 'spacing_mean_m': None,
                 'spacing_max_m': None, 'max_spacing_error_m': None,
                 'caught_up_s': None if caught is None else caught - origin,
                 'closest_m': float(distance.min()) if distance.size else None}
        if link_loss is not None:
            entry['back_in_band_s'] = back_in_band(t, distance, config.follow_distance, config.band,
                                                   link_loss[1], end)
        after = distance[(t >= caught) & (t <= end)] if caught is not None else distance[:0]
        if after.size:
            entry.update(spacing_min_m=float(after.min()), spacing_mean_m=float(after.mean()),
                         spacing_max_m=float(after.max()),
                         max_spacing_error_m=float(np.max(np.abs(after - config.follow_distance))))
        rows = estimates.get(name) if estimates else None
        if rows is not None and len(rows) >= 2:
            odom = None if not odoms or name not in odoms else odoms[name]
            world = estimates_in_world(rows, odom, truths[name] if odom is not None else None)
            wrong, judged = wrong_target_scans(world, tracks, name, ahead,
                                               config.wrong_target_distance)
        else:
            wrong, judged = 0, 0
        entry['wrong_target_scans'] = wrong
        entry['judged_scans'] = judged
        followers.append(entry)
        kept = gaps.get(name) if gaps else None
        if kept is not None and len(kept) >= 2:
            kept = as_track(kept, 'gaps of %s' % name, columns=2)
            errors.append((t, distance - np.interp(t, kept[:, 0], kept[:, 1])))
        else:
            errors.append((t, distance - config.follow_distance))
    result = {'followers': followers, 'follow_distance_m': config.follow_distance,
              'speed_step_s': None if step is None else step - origin}
    if step is not None:
        peaks, ratios = string_stability(errors, step, config.step_window)
    else:
        peaks, ratios = [None] * len(followers), [None] * len(followers)
    for entry, peak, ratio in zip(followers, peaks, ratios):
        entry['peak_error_after_step_m'] = peak
        entry['string_stability_ratio'] = ratio
    if link_loss is not None:
        peaks, ratios = string_stability(errors, link_loss[0], link_loss[1] - link_loss[0])
        for entry, peak, ratio in zip(followers, peaks, ratios):
            entry['fallback_peak_m'] = peak
            entry['fallback_ratio'] = ratio
    return result


def exact_follower_demand(predecessor, distance, start, end, smoothing=0.5):
    """What keeping exactly ``distance`` [m] (straight line) behind ``predecessor`` on its own track
    demands of a follower: ``(t, speed, acceleration)`` at the predecessor's stamps in
    ``[start, end]`` [s], speed [m/s] and acceleration [m/s^2] along the track.

    At each stamp the follower's place is the point of the predecessor's track so far at
    ``distance`` from the predecessor (:func:`~robust_tracker.perception.follow_reference.point_at_distance`,
    the reference of ``distance_mode: euclidean``); its arc coordinate is differentiated after a
    centred moving average over ``smoothing`` [s] (the ground truth's sample-to-sample jitter would
    otherwise dominate the second derivative). Where this acceleration exceeds the robot's
    ``max_linear_acceleration``, no tracker can hold the distance exactly: on the figure-eight's
    0.31 m lobes the convoy's first follower would need more than the Pioneer's 0.3 m/s^2 in
    about an eighth of the run (``bench/bench_convoy.py`` prints it).
    """
    from ..perception.follow_reference import point_at_distance
    track = as_track(predecessor, 'predecessor track')
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(track[:, 1]), np.diff(track[:, 2])))))
    t, s = [], []
    for k in np.flatnonzero((track[:, 0] >= start) & (track[:, 0] <= end)):
        found = point_at_distance(track[:k + 1, 1:3], track[k, 1:3], distance)
        if found is not None:
            t.append(track[k, 0])
            s.append(arc[k] - found[3])
    t, s = np.asarray(t), np.asarray(s)
    width = max(1, int(round(smoothing / float(np.median(np.diff(t)))))) if t.shape[0] >= 2 else 1
    if t.shape[0] < 2 * width + 3:                # too short for the two averages and gradients
        return t[:0], t[:0], t[:0]
    kernel = np.ones(width) / width
    t1 = np.convolve(t, kernel, mode='valid')
    speed = np.gradient(np.convolve(s, kernel, mode='valid'), t1)
    t2 = np.convolve(t1, kernel, mode='valid')
    acceleration = np.gradient(np.convolve(speed, kernel, mode='valid'), t2)
    half = (width - 1) // 2
    return t2, speed[half:half + t2.shape[0]], acceleration


def spacing_errors(names, truths, follow_distance):
    """``[(name, t, spacing - follow_distance)]`` for every follower (for figures)."""
    out = []
    for k in range(1, len(names)):
        t, distance = spacing(truths[names[k]], truths[names[k - 1]])
        out.append((names[k], t, distance - follow_distance))
    return out


def within_band(result, band):
    """True when every follower caught up and stayed within ``band`` [m] of the follow distance."""
    return all(f['max_spacing_error_m'] is not None and f['max_spacing_error_m'] <= band
               for f in result['followers'])


def json_summary(result):
    """The issue's ``--json`` object: ``{"followers": [{"name", "spacing_min_m", "spacing_mean_m",
    "spacing_max_m", "wrong_target_scans", "string_stability_ratio"}, ...]}``."""
    keys = ('name', 'spacing_min_m', 'spacing_mean_m', 'spacing_max_m', 'wrong_target_scans',
            'string_stability_ratio')
    return json_ready({'followers': [{key: f[key] for key in keys} for f in result['followers']]})


def draw_convoy_figures(names, truths, errors, directory, title, follow_distance, band=None,
                        reference=None):
    """Two PNGs in ``directory``: every robot in the xy-plane (``convoy_xy_plane.png``, start
    marked, robot 0's ``reference`` rows (t, x, y) dashed) and each follower's spacing error over
    time (``convoy_spacing.png``, from robot 0's first sample, ``band`` dotted). ``errors``: the
    rows of :func:`spacing_errors` (empty: no spacing panel). Returns the paths written."""
    from .plotting import _pyplot
    plt = _pyplot()
    os.makedirs(directory, exist_ok=True)
    paths = []
    figure, axis = plt.subplots(figsize=(7, 6))
    if reference is not None and len(reference):
        ref = np.asarray(reference, dtype=float)
        axis.plot(ref[:, 1], ref[:, 2], 'k--', linewidth=1, label='%s reference' % names[0])
    for name in names:
        track = as_track(truths[name], 'ground truth of %s' % name)
        line, = axis.plot(track[:, 1], track[:, 2], label=name)
        axis.plot(track[0, 1], track[0, 2], 'o', color=line.get_color())
    axis.set_xlabel('x [m]')
    axis.set_ylabel('y [m]')
    axis.set_aspect('equal', adjustable='datalim')
    axis.grid(True)
    axis.legend(loc='best', fontsize='small')
    axis.set_title('%s: robots in the xy-plane (ground truth)' % title)
    path = os.path.join(directory, 'convoy_xy_plane.png')
    figure.savefig(path, dpi=100, bbox_inches='tight')
    plt.close(figure)
    paths.append(path)
    if errors:
        origin = float(as_track(truths[names[0]], 'ground truth')[0, 0])
        figure, axis = plt.subplots(figsize=(8, 4))
        for name, t, error in errors:
            axis.plot(np.asarray(t) - origin, error, label='%s (to the robot ahead)' % name)
        if band is not None:
            for level in (-band, band):
                axis.axhline(level, color='k', linestyle=':', linewidth=1)
        axis.axhline(0.0, color='k', linewidth=0.5)
        axis.set_xlabel('t [s] (from the first ground-truth sample)')
        axis.set_ylabel('spacing - %.2f m [m]' % follow_distance)
        axis.grid(True)
        axis.legend(loc='best', fontsize='small')
        axis.set_title('%s: spacing error of each follower' % title)
        path = os.path.join(directory, 'convoy_spacing.png')
        figure.savefig(path, dpi=100, bbox_inches='tight')
        plt.close(figure)
        paths.append(path)
    return paths


# ---------------------------------------------------------------------------------------------
# The time headway a follower without communication needs (docs/convoy.md)
# ---------------------------------------------------------------------------------------------
def feedforward_delay(feedforward, predecessor, preview, start, end, search=1.0, step=0.01):
    """The delay [s] of a follower's feed-forward speed behind its predecessor's true speed.

    ``feedforward``: rows (t, speed) of the speed the follower's tracker feeds forward at t (its
    reference's speed ``preview`` [s] ahead, what HinfTracker samples); ``predecessor``: the
    predecessor's ground-truth rows (t, x, y[, theta]). Ideally the feed-forward at t is the
    predecessor's speed at ``t + preview``; the delay is the shift ``d`` (within +-``search`` s,
    in steps of ``step``) that best matches it to the speed at ``t + preview - d`` over
    [``start``, ``end``] (least squares). On a straight line (the line_step), where the point at
    the follow distance moves as the predecessor does, this is the theta of
    :func:`headway_bound`."""
    feedforward = as_track(feedforward, 'feed-forward speeds', columns=2)
    track = as_track(predecessor, 'predecessor track')
    dt = np.diff(track[:, 0])
    keep = dt > 0.0
    mid = 0.5 * (track[1:, 0] + track[:-1, 0])[keep]
    speed = (np.hypot(np.diff(track[:, 1]), np.diff(track[:, 2]))[keep] / dt[keep])
    inside = (feedforward[:, 0] >= start) & (feedforward[:, 0] <= end)
    if np.count_nonzero(inside) < 3:
        raise ConvoyError('fewer than three feed-forward samples between %.1f and %.1f s'
                          % (start, end))
    t, ff = feedforward[inside, 0], feedforward[inside, 1]
    shifts = np.arange(-search, search + 0.5 * step, step)
    cost = [float(np.sum((np.interp(t + preview - d, mid, speed) - ff) ** 2)) for d in shifts]
    return float(shifts[int(np.argmin(cost))])


def headway_bound(lag, delay, preview):
    """The smallest time headway [s] that keeps a follower's spacing error from growing down
    the chain for any positive feedback gain, to first order in frequency (docs/convoy.md):
    ``lag + delay - preview`` (at least 0) for a base that follows its velocity command through
    a first-order ``lag`` [s], a feed-forward speed ``delay`` [s] late
    (:func:`feedforward_delay`) and a tracker sampling it ``preview`` [s] ahead."""
    return max(0.0, float(lag) + float(delay) - float(preview))


def error_gain(headway, gain, lag, delay, preview, omega):
    """``|G(j omega)|`` of the linear model in docs/convoy.md: the spacing error of follower k
    over that of follower k-1 at the angular frequencies ``omega`` [rad/s], for a time
    ``headway`` [s], a feedback ``gain`` [1/s] on the spacing error, the base's velocity ``lag``
    [s], the feed-forward's ``delay`` [s] and the tracker's ``preview`` [s]:
    ``G(s) = (e^((preview - delay) s) s + gain) / (s (lag s + 1) + gain (1 + headway s))``."""
    s = 1j * np.asarray(omega, dtype=float)
    feedforward = np.exp((float(preview) - float(delay)) * s)
    return np.abs((feedforward * s + gain) / (s * (lag * s + 1.0) + gain * (1.0 + headway * s)))
