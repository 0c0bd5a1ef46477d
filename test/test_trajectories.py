"""Tests of robust_tracker.reference.trajectories: validation, sampling, built-ins, CSV, projection."""
import math

import numpy as np
import pytest

from robust_tracker.config import ConfigError, config_path, load_yaml
from robust_tracker.reference.trajectories import BUILTIN_TRAJECTORIES, Trajectory, TrajectoryError, builtin_trajectory, load_csv, project_onto_polyline, save_csv

CONFIG = load_yaml(config_path('trajectories.yaml'))


def turn_angles(xs, ys):
    """Heading changes [rad] between consecutive non-degenerate segments of a polyline."""
    phi = np.arctan2(np.diff(ys), np.diff(xs))
    return np.abs(np.angle(np.exp(1j * np.diff(phi))))


# -- validation --------------------------------------------------------------------------------
def test_valid_trajectory_is_read_only_float64():
    t = [0, 1, 2]
    tr = Trajectory('three', t, [0, 1, 2], [0, 0, 1])
    assert tr.x.dtype == np.float64 and tr.t.dtype == np.float64
    for array in (tr.t, tr.x, tr.y, tr.arc_lengths):
        with pytest.raises(ValueError):
            array[0] = 5.0
    t[0] = -10                       # the caller's list is copied, not aliased
    assert tr.t[0] == 0.0
    assert tr.length == pytest.approx(1.0 + math.sqrt(2.0))
    assert tr.duration == 2.0
    assert tr.initial_pose() == (0.0, 0.0, 0.0)
    assert tr.final_pose() == pytest.approx((2.0, 1.0, math.pi / 4))


@pytest.mark.parametrize('kwargs, message', [
    (dict(t=[0.0], x=[0.0], y=[0.0]), 'at least 2 points'),
    (dict(t=[], x=[], y=[]), 'empty'),
    (dict(t=[0, 1, 2], x=[0, 1], y=[0, 1, 2]), 'mismatched lengths'),
    (dict(t=[0, 1], x=[0, 1], y=[0, 1], theta=[0.0]), 'mismatched lengths'),
    (dict(t=[0, 1], x=[0, math.nan], y=[0, 1]), 'NaN/inf'),
    (dict(t=[0, math.inf], x=[0, 1], y=[0, 1]), 'NaN/inf'),
    (dict(t=[0, 1], x=[0, 1], y=[0, 1], theta=[0, math.nan]), 'NaN/inf'),
    (dict(t=[0, 1, 1], x=[0, 1, 2], y=[0, 0, 0]), 'strictly increasing'),
    (dict(t=[0, 2, 1], x=[0, 1, 2], y=[0, 0, 0]), 'strictly increasing'),
    (dict(t=[0, 1, 2], x=[0, 1, 1], y=[0, 0, 0], timed=False), 'consecutive duplicate'),
    (dict(t=[0, 1, 2], x=[1, 1, 1], y=[2, 2, 2]), 'zero total length'),
    (dict(t=[0, 1], x=['a', 1], y=[0, 1]), 'numeric'),
    (dict(t=[[0, 1]], x=[[0, 1]], y=[[0, 1]]), '1-D'),
    (dict(t=[0, 1], x=[0, 1], y=[0, 1], start_pose=(0, 0)), 'start_pose'),
    (dict(t=[0, 1], x=[0, 1], y=[0, 1], start_pose=(0, 0, math.nan)), 'start_pose'),
    (dict(t=[0, 1], x=[0, 1], y=[0, 1], timed='yes'), 'timed'),
])
def test_invalid_trajectories_rejected(kwargs, message):
    with pytest.raises(TrajectoryError, match=message):
        Trajectory('bad', **kwargs)
    assert issubclass(TrajectoryError, ValueError)


def test_timed_path_may_pause_untimed_may_not_repeat():
    tr = Trajectory('pause', [0, 1, 2, 3], [0, 1, 1, 2], [0, 0, 0, 0])
    x, y, theta, v, w = tr.sample(1.5)
    assert (x, y, v, w) == (1.0, 0.0, 0.0, 0.0) and theta == 0.0
    path = Trajectory.from_path('geo', [0, 1, 1], [0, 0, 1])
    assert not path.timed and path.t.tolist() == [0.0, 1.0, 2.0]
    with pytest.raises(TrajectoryError, match='untimed'):
        path.sample(0.5)
    # untimed t need not increase
    Trajectory('geo2', [5, 1, 3], [0, 1, 2], [0, 0, 0], timed=False)


# -- sampling ----------------------------------------------------------------------------------
def test_sample_interpolates_and_clamps():
    tr = Trajectory('l', [1.0, 3.0, 4.0], [0.0, 2.0, 2.0], [0.0, 0.0, 1.0])
    x, y, theta, v, w = tr.sample(2.0)
    assert (x, y) == (1.0, 0.0)
    assert v == pytest.approx(1.0)
    # the corner's heading is halfway, so the turn of pi/2 is spread over the adjacent segments
    assert theta == pytest.approx(math.pi / 8)
    assert w == pytest.approx((math.pi / 4) / 2.0)
    assert tr.sample(0.0) == (0.0, 0.0, 0.0, 0.0, 0.0)         # before the start: held, still
    end = tr.sample(10.0)
    assert end[:2] == (2.0, 1.0) and end[2] == pytest.approx(math.pi / 2) and end[3:] == (0.0, 0.0)
    assert tr.sample(4.0)[3:] == (0.0, 0.0)                    # zero at and after the end
    many = tr.sample(np.array([0.0, 2.0, 3.5, 10.0]))
    for k, t in enumerate([0.0, 2.0, 3.5, 10.0]):
        assert tuple(array[k] for array in many) == pytest.approx(tr.sample(t))
    with pytest.raises(TrajectoryError, match='finite'):
        tr.sample(math.nan)
    with pytest.raises(TrajectoryError, match='finite'):
        tr.sample(np.array([0.0, math.inf]))


def test_reverse_motion_has_negative_speed():
    tr = Trajectory('back', [0, 1, 2], [0, -1, -2], [0, 0, 0], theta=[0, 0, 0])
    assert tr.sample(0.5)[3] == pytest.approx(-1.0)


@pytest.mark.parametrize('name', BUILTIN_TRAJECTORIES)
def test_feed_forward_consistent_with_geometry(name):
    """Integrating the sampled (v, w) with eq. (1) reproduces the reference path."""
    tr = builtin_trajectory(name)
    # per segment: w dt is the heading change, |v| dt the segment length
    spans = np.diff(tr.t)
    _, _, _, v, w = tr.sample(tr.t[:-1] + 0.5 * spans)
    heading = np.unwrap(tr.headings)
    assert np.allclose(w * spans, np.diff(heading), atol=1e-12)
    assert np.allclose(np.abs(v) * spans, np.hypot(np.diff(tr.x), np.diff(tr.y)), atol=1e-12)
    # integrating eq. (1) with the sampled (theta, v) follows the reference path
    dt = 0.001
    times = np.arange(tr.t[0], tr.t[-1], dt)
    ref_x, ref_y, theta, v, _ = tr.sample(times)
    x = tr.x[0] + np.concatenate(([0.0], np.cumsum((v * np.cos(theta))[:-1] * dt)))
    y = tr.y[0] + np.concatenate(([0.0], np.cumsum((v * np.sin(theta))[:-1] * dt)))
    assert np.max(np.hypot(x - ref_x, y - ref_y)) < 0.02


# -- built-ins ---------------------------------------------------------------------------------
@pytest.mark.parametrize('name', BUILTIN_TRAJECTORIES)
def test_builtins_valid(name):
    tr = builtin_trajectory(name)
    assert tr.name == name and tr.timed
    assert len(tr) >= 100 and tr.length > 3.0
    period = CONFIG['sample_period']
    assert np.max(np.diff(tr.t)) <= 1.5 * period + 1e-9  # corners may stretch one segment
    assert tr.t[0] == 0.0
    # speeds stay in the range the paper's experiments use and below the robot's limit
    _, _, _, v, _ = tr.sample(tr.t[:-1] + 1e-6)
    assert 0.05 < np.max(np.abs(v)) <= 0.35


def test_abrupt_matches_config_and_has_sharp_corners():
    cfg = CONFIG['abrupt']
    tr = builtin_trajectory('abrupt')
    corners = np.array(cfg['waypoints'], dtype=float)
    assert (tr.x[0], tr.y[0]) == tuple(corners[0])
    assert (tr.x[-1], tr.y[-1]) == pytest.approx(tuple(corners[-1]))
    for cx, cy in corners:           # every corner is a node, never cut
        assert np.min(np.hypot(tr.x - cx, tr.y - cy)) < 1e-12
    turns = turn_angles(corners[:, 0], corners[:, 1])
    assert np.all(turns >= math.radians(45) - 1e-9) and np.sum(turns >= math.radians(90) - 1e-9) >= 4
    assert np.max(turns) > math.radians(90) + 0.1     # at least one sharper than a right angle
    assert tr.length == pytest.approx(np.sum(np.hypot(*np.diff(corners, axis=0).T)))
    assert tr.duration == pytest.approx(tr.length / cfg['speed'])
    _, _, _, v, _ = tr.sample(tr.t[:-1] + 1e-6)
    assert np.allclose(v, cfg['speed'])
    assert tr.initial_pose() == (0.0, 0.0, 0.0) and tr.start_pose is None


def test_sinusoid_fig12_start():
    tr = builtin_trajectory('sinusoid')
    assert (tr.x[0], tr.y[0]) == (1.0, 1.0)
    assert tr.start_pose == (0.0, 0.0, 0.0) and tr.initial_pose() == (0.0, 0.0, 0.0)
    cfg = CONFIG['sinusoid']
    expected = 1.0 + cfg['amplitude'] * np.sin(2 * np.pi * (tr.x - 1.0) / cfg['wavelength'])
    assert np.allclose(tr.y, expected)
    assert tr.x[-1] == pytest.approx(1.0 + cfg['length_x'])


def test_line_offset_starts_half_a_metre_off():
    tr = builtin_trajectory('line_offset')
    sx, sy, sth = tr.initial_pose()
    _, distance, segment, _, _ = tr.project(sx, sy)
    assert distance == pytest.approx(CONFIG['line_offset']['lateral_offset'])
    assert segment == 0 and sth == tr.final_pose()[2]
    assert np.allclose(turn_angles(tr.x, tr.y), 0.0)


def test_circle_closes_on_its_radius():
    cfg = CONFIG['circle']
    tr = builtin_trajectory('circle')
    cx, cy = cfg['center']
    assert np.allclose(np.hypot(tr.x - cx, tr.y - cy), cfg['radius'])
    assert (tr.x[-1], tr.y[-1]) == pytest.approx((tr.x[0], tr.y[0]), abs=1e-12)
    _, _, _, v, w = tr.sample(tr.t[:-1] + 1e-6)
    assert np.allclose(w, cfg['speed'] / cfg['radius'], rtol=1e-3)
    assert np.allclose(v, cfg['speed'], rtol=1e-3)


def test_figure_eight_crosses_itself():
    tr = builtin_trajectory('figure_eight')
    cx, cy = CONFIG['figure_eight']['center']
    near = np.flatnonzero(np.hypot(tr.x - cx, tr.y - cy) < 1e-9)
    assert near.tolist() == [0, len(tr) // 2, len(tr) - 1]          # start, crossing, end
    # the two branches cross at an angle (not tangent)
    h = tr.headings
    assert abs(np.angle(np.exp(1j * (h[len(tr) // 2] - h[0])))) > math.radians(60)


def test_unknown_builtin_lists_names(tmp_path):
    with pytest.raises(TrajectoryError) as info:
        builtin_trajectory('spiral')
    for name in BUILTIN_TRAJECTORIES:
        assert name in str(info.value)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('sample_period: 0.05\ncircle:\n  center: [0, 1]\n  radius: -1\n')
    with pytest.raises(ConfigError, match='radius'):
        builtin_trajectory('circle', config_file=str(bad))


def test_builtin_reads_its_numbers_from_config(tmp_path):
    text = open(config_path('trajectories.yaml')).read().replace('radius: 1.0 ', 'radius: 2.0 ')
    path = tmp_path / 'trajectories.yaml'
    path.write_text(text)
    assert builtin_trajectory('circle', config_file=str(path)).length == pytest.approx(4 * math.pi, rel=1e-3)


# -- CSV ---------------------------------------------------------------------------------------
@pytest.mark.parametrize('with_theta', [False, True])
def test_csv_round_trip(tmp_path, with_theta):
    original = builtin_trajectory('sinusoid')
    path = tmp_path / 'ref.csv'
    if with_theta:
        save_csv(original, path)
    else:
        path.write_text('t,x,y\n' + ''.join('%r,%r,%r\n' % row for row in zip(
            original.t.tolist(), original.x.tolist(), original.y.tolist())))
    loaded = load_csv(path)
    assert loaded.name == 'ref' and loaded.timed
    assert np.array_equal(loaded.t, original.t) and np.array_equal(loaded.x, original.x)
    assert np.array_equal(loaded.y, original.y)
    if with_theta:
        assert np.array_equal(loaded.theta, original.theta)
    else:
        assert loaded.theta is None
        assert np.max(np.abs(np.angle(np.exp(1j * (loaded.headings - original.theta))))) < 0.01


@pytest.mark.parametrize('content, message', [
    ('', 'empty file'),
    ('# only a comment\n\n', 'empty file'),
    ('time,x,y\n0,0,0\n1,1,1\n', ':1: header must be'),
    ('t,y,x\n0,0,0\n1,1,1\n', 'header must be'),
    ('t,x,y\n', 'at least 2 data rows'),
    ('t,x,y\n0,0,0\n', 'at least 2 data rows'),
    ('t,x,y\n0,0,0\n1,abc,1\n', ':3: column x: \'abc\' is not a number'),
    ('t,x,y\n0,0,0\n\n# pause\n1,1,\n', ':5: column y'),
    ('t,x,y\n0,0,0\n1,1\n', ':3: expected 3 values'),
    ('t,x,y,theta\n0,0,0,0\n1,1,1,1,1\n', ':3: expected 4 values'),
    ('t,x,y\n0,0,0\n1,nan,1\n', 'not finite'),
    ('t,x,y\n0,0,0\n0,1,1\n', 'strictly increasing'),
    ('t,x,y\n0,1,1\n1,1,1\n', 'zero total length'),
])
def test_csv_bad_inputs(tmp_path, content, message):
    path = tmp_path / 'bad.csv'
    path.write_text(content)
    with pytest.raises(TrajectoryError, match=message.replace('(', r'\(')) as info:
        load_csv(path)
    assert str(path) in str(info.value)


def test_csv_missing_or_unreadable(tmp_path):
    with pytest.raises(TrajectoryError, match='file not found'):
        load_csv(tmp_path / 'nope.csv')
    with pytest.raises(TrajectoryError, match='directory'):
        load_csv(tmp_path)
    binary = tmp_path / 'bin.csv'
    binary.write_bytes(b'\xff\xfe\x00\x81t,x,y')
    with pytest.raises(TrajectoryError, match='UTF-8'):
        load_csv(binary)


def test_csv_header_whitespace_and_comments(tmp_path):
    path = tmp_path / 'ok.csv'
    path.write_text('# reference\n T , X , y \n0, 0, 0\n\n1, 1.5, 0\n')
    tr = load_csv(path)
    assert tr.x.tolist() == [0.0, 1.5] and tr.length == 1.5


# -- projection --------------------------------------------------------------------------------
L_X = np.array([0.0, 2.0, 2.0])
L_Y = np.array([0.0, 0.0, 3.0])


@pytest.mark.parametrize('point, expected', [
    ((1.0, 0.5), (1.0, 0.5, 0, 1.0, 0.0)),        # above the first leg
    ((-1.0, -1.0), (0.0, math.sqrt(2), 0, 0.0, 0.0)),   # before the start: clamped
    ((3.0, 1.0), (3.0, 1.0, 1, 2.0, 1.0)),        # beside the second leg
    ((2.0, 5.0), (5.0, 2.0, 1, 2.0, 3.0)),        # past the end: clamped
    ((2.0, 0.0), (2.0, 0.0, 0, 2.0, 0.0)),        # on the corner (first segment wins the tie)
    ((1.9, 0.2), (2.2, 0.1, 1, 2.0, 0.2)),        # inside the corner, nearer the second leg
])
def test_projection_hand_made(point, expected):
    result = project_onto_polyline(L_X, L_Y, *point)
    assert result[2] == expected[2]
    assert result == pytest.approx(expected, abs=1e-12)
    assert isinstance(result[2], int) and isinstance(result[0], float)


def test_projection_batch_equals_single():
    rng = np.random.default_rng(1)
    tr = builtin_trajectory('figure_eight')
    px, py = rng.uniform(-2, 2, 300), rng.uniform(-1.5, 1.5, 300)
    batch = tr.project(px, py)
    for k in range(0, 300, 7):
        single = tr.project(float(px[k]), float(py[k]))
        assert single[1] == pytest.approx(batch[1][k], abs=1e-12)
        assert single[0] == pytest.approx(batch[0][k], abs=1e-12)
    # brute force: distance to the path resampled every 0.5 mm is at most 0.25 mm longer
    dense = tr.sample_arc(np.linspace(0, tr.length, int(tr.length / 5e-4) + 1))
    brute = np.min(np.hypot(px[:, None] - dense[0][None, :], py[:, None] - dense[1][None, :]), axis=1)
    assert np.all(batch[1] <= brute + 1e-12) and np.all(brute - batch[1] <= 2.6e-4)
    # the foot point is on the path at arc length arc_s
    foot = tr.sample_arc(batch[0])
    assert np.allclose(foot[0], batch[3], atol=1e-12) and np.allclose(foot[1], batch[4], atol=1e-12)


def test_projection_figure_eight_hint_keeps_the_branch():
    tr = builtin_trajectory('figure_eight')
    half = len(tr) // 2
    # at the crossing: without a hint the first pass wins; with a hint from the second pass, it stays
    assert tr.project(0.0, 0.0)[0] == pytest.approx(0.0)
    arc, distance, segment, _, _ = tr.project(0.0, 0.0, hint=half - 3)
    assert arc == pytest.approx(tr.arc_lengths[half]) and distance < 1e-12 and segment >= half - 3
    # follow the whole figure with a slightly offset robot: progress never jumps back or ahead
    hint = 0
    previous = 0.0
    offsets = 0.03 * np.sin(np.arange(len(tr)) * 0.37)
    normals = tr.headings + math.pi / 2
    for k in range(1, len(tr) - 1, 3):
        px = float(tr.x[k] + offsets[k] * math.cos(normals[k]))
        py = float(tr.y[k] + offsets[k] * math.sin(normals[k]))
        arc, distance, hint, _, _ = tr.project(px, py, hint=hint)
        assert arc >= previous - 1e-9
        assert arc == pytest.approx(tr.arc_lengths[k], abs=0.05)
        assert distance <= abs(offsets[k]) + 1e-9
        previous = arc
    # without hints the crossing region is ambiguous: some point snaps to the other branch
    jumps = [abs(tr.project(float(tr.x[k]) + 0.02, float(tr.y[k]))[0] - tr.arc_lengths[k])
             for k in range(half - 5, half + 5)]
    assert max(jumps) > 1.0


def test_projection_window_limits_the_search():
    xs = np.linspace(0.0, 10.0, 101)         # 0.1 m segments
    ys = np.zeros_like(xs)
    arc, _, segment, _, _ = project_onto_polyline(xs, ys, 8.0, 0.5, hint=10, window=1.0)
    assert segment <= 21 and arc == pytest.approx(2.1)
    assert project_onto_polyline(xs, ys, 8.0, 0.5, hint=10, window=10.0)[0] == pytest.approx(8.0)
    assert project_onto_polyline(xs, ys, 0.5, 0.1, hint=10)[0] == pytest.approx(1.0)  # never back


@pytest.mark.parametrize('kwargs, message', [
    (dict(xs=[0.0], ys=[0.0], px=0.0, py=0.0), 'at least 2'),
    (dict(xs=[0.0, 1.0], ys=[0.0], px=0.0, py=0.0), 'same length'),
    (dict(xs=[0.0, math.nan], ys=[0.0, 1.0], px=0.0, py=0.0), 'finite'),
    (dict(xs=[0.0, 1.0], ys=[0.0, 1.0], px=math.nan, py=0.0), 'finite'),
    (dict(xs=[0.0, 1.0], ys=[0.0, 1.0], px=0.0, py=0.0, hint=1), 'outside'),
    (dict(xs=[0.0, 1.0], ys=[0.0, 1.0], px=0.0, py=0.0, hint=0.5), 'int'),
    (dict(xs=[0.0, 1.0], ys=[0.0, 1.0], px=0.0, py=0.0, hint=0, window=-1.0), 'window'),
    (dict(xs=[0.0, 1.0], ys=[0.0, 1.0], px=[0.0, 1.0], py=[0.0, 1.0], hint=0), 'single point'),
    (dict(xs=[0.0, 1.0], ys=[0.0, 1.0], px=[0.0, 1.0], py=[0.0], hint=None), 'same shape'),
])
def test_projection_bad_input(kwargs, message):
    with pytest.raises(TrajectoryError, match=message):
        project_onto_polyline(**kwargs)


def test_sample_arc():
    tr = Trajectory.from_path('geo', L_X, L_Y)
    # heading linear in arc length between the point headings (0, pi/4 at the corner, pi/2)
    assert tr.sample_arc(1.0) == pytest.approx((1.0, 0.0, math.pi / 8))
    assert tr.sample_arc(3.5) == pytest.approx((2.0, 1.5, 3 * math.pi / 8))
    assert tr.sample_arc(np.array([1.0]))[2][0] == pytest.approx(math.pi / 8)
    assert tr.sample_arc(-1.0)[:2] == (0.0, 0.0) and tr.sample_arc(99.0)[:2] == (2.0, 3.0)
    with pytest.raises(TrajectoryError, match='finite'):
        tr.sample_arc(math.nan)


# --- batch projection on long paths (issue 12, item 11: evaluate was quadratic in CSV rows) ------

def _random_paths():
    rng = np.random.default_rng(12)
    a = np.linspace(0.0, 4.0 * np.pi, 1500)
    xs, ys = np.round(rng.uniform(0, 5, 800), 1), np.round(rng.uniform(0, 5, 800), 1)
    xs[5:9], ys[5:9] = xs[4], ys[4]                      # zero-length segments
    return [
        (np.cumsum(rng.normal(size=2500)), np.cumsum(rng.normal(size=2500))),   # random walk
        (np.sin(a), np.sin(a) * np.cos(a)),              # a figure-eight: crosses itself
        (xs, ys),                                        # a 0.1 m grid: many exact ties
        (np.array([0.0, 100.0, 100.0, 100.1]), np.array([0.0, 0.0, 0.1, 0.1])),  # one long segment
    ], rng


def test_pruned_batch_projection_equals_the_brute_force(monkeypatch):
    from robust_tracker.reference import trajectories as module
    paths, rng = _random_paths()
    for xs, ys in paths:
        px = np.round(rng.uniform(xs.min() - 1, xs.max() + 1, 3000), 1)
        py = np.round(rng.uniform(ys.min() - 1, ys.max() + 1, 3000), 1)
        monkeypatch.setattr(module, '_PROJECTION_BRUTE_FORCE_MAX', 10 ** 18)
        brute = project_onto_polyline(xs, ys, px, py)
        monkeypatch.setattr(module, '_PROJECTION_BRUTE_FORCE_MAX', 0)
        pruned = project_onto_polyline(xs, ys, px, py)
        for a, b in zip(brute, pruned):
            np.testing.assert_array_equal(a, b)


def test_batch_projection_on_a_long_path_is_not_quadratic(monkeypatch):
    """Projecting the samples of a run onto a 100,000-segment path compares each sample with a
    handful of segments, not all of them (the brute force compared 2e8 pairs here)."""
    from robust_tracker.reference import trajectories as module
    compared = []
    original = module._squared_distances

    def counting(px, py, x0, *rest):
        compared.append(px.size * x0.size)
        return original(px, py, x0, *rest)
    monkeypatch.setattr(module, '_squared_distances', counting)
    t = np.arange(100001) * 0.001
    trajectory = Trajectory('long', t, 0.2 * t, 0.05 * np.sin(t))
    samples = np.linspace(0.0, t[-1], 2000)
    px, py = 0.2 * samples + 0.01, 0.05 * np.sin(samples) - 0.02
    arc, distance, _, _, _ = trajectory.project(px, py)
    assert sum(compared) < 200 * samples.size
    assert np.all(distance < 0.03) and np.all(np.diff(arc) > 0)
