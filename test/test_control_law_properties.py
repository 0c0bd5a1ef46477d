"""Property-based fault tests of the control law (issue 12, "Tests", last paragraph).

Hypothesis throws random finite and non-finite poses, paths, time sequences and settings at the
H-infinity tracker (the default K_rd of config/controller_robust.yaml, and the paper's own
config/controller.yaml with eqs. (54)-(55) literally, ``error_frame: bearing``) and at the two
baselines (Kanayama, Regulated Pure Pursuit). The contract checked:

- ``step()`` either raises :class:`TrackingInputError` (an unusable pose or time) or returns a
  finite (V, W) with |V| <= max_linear_velocity and |W| <= max_angular_velocity
  (config/pioneer2dx.yaml); a rejected input loses nothing (the next good step still works);
- a non-finite value inside the H-infinity tracker (reference, controller state, output) gives
  exactly (0, 0) and sets ``HinfTracker.fault``: never a command at a limit caused by NaN;
- a trajectory built from bad data raises :class:`TrajectoryError`, one built from good data is
  accepted;
- bad settings overrides raise :class:`ConfigError`, good ones give a working controller.

Every test is deterministic (``derandomize=True``): the same examples on every run.
"""
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

from robust_tracker.config import ConfigError, config_path, load_yaml, require_section
from robust_tracker.control.baselines import load_baseline_config
from robust_tracker.control.controller_file import load_controller
from robust_tracker.control.hinf import ERROR_FRAMES, FEEDFORWARDS, HinfTracker, load_tracker_settings
from robust_tracker.control.interface import TrackingInputError
from robust_tracker.control.kanayama import KanayamaController
from robust_tracker.control.pure_pursuit import PurePursuitController
from robust_tracker.reference.trajectories import Trajectory, TrajectoryError
from robust_tracker.sim.robot import load_robot_limits

# the absurd inputs overflow on purpose: numpy's overflow warnings are expected here
pytestmark = [pytest.mark.filterwarnings('ignore:overflow encountered:RuntimeWarning'),
              pytest.mark.filterwarnings('ignore:invalid value encountered:RuntimeWarning')]

LIMITS = load_robot_limits()
V_MAX = LIMITS.max_linear_velocity
W_MAX = LIMITS.max_angular_velocity
CONTROLLERS = {name: load_controller(config_path(name))
               for name in ('controller_robust.yaml', 'controller.yaml')}
TRACKER_DEFAULTS = require_section(load_yaml(config_path('tracker.yaml')), 'tracker')

# derandomize: the same examples on every run; no deadline (a shared 2-core machine); no
# shrinking (a failure prints the failing example as generated, and the file stays fast)
DETERMINISTIC = dict(derandomize=True, deadline=None, database=None,
                     phases=(Phase.explicit, Phase.generate),
                     suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _hinf(controller_file='controller_robust.yaml', **overrides):
    return HinfTracker(CONTROLLERS[controller_file], LIMITS, load_tracker_settings(**overrides))


# The controllers under test: the default H-infinity tracker, the paper's scheme (its K_rd and
# eqs. (54)-(55) literally) and the two baselines.
FACTORIES = {
    'hinf_robust': lambda: _hinf(),
    'hinf_paper_bearing': lambda: _hinf('controller.yaml', error_frame='bearing'),
    'kanayama': lambda: KanayamaController(LIMITS),
    'pure_pursuit': lambda: PurePursuitController(LIMITS),
}


def _assert_command(controller, command):
    """A command is a finite (V, W) within the speed limits; after a fault it is exactly zero."""
    v, w = command
    assert math.isfinite(v) and math.isfinite(w), (controller.name, command)
    assert abs(v) <= V_MAX and abs(w) <= W_MAX, (controller.name, command)
    if getattr(controller, 'fault', None) is not None:
        assert (v, w) == (0.0, 0.0), (controller.name, controller.fault, command)


# ---------------------------------------------------------------------------------------------
# Strategies
# ---------------------------------------------------------------------------------------------

NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
# coordinates [m] from tiny to 1e6 (finite, not absurd)
COORDINATE = st.one_of(st.floats(-10.0, 10.0), st.floats(-1e6, 1e6),
                       st.sampled_from([0.0, 1e-12, -1e-9, 1e-3]))
# what a pose component can be: sane (up to 1e6 m), or not finite at all; HUGE adds absurd
# finite values (1e300, near the float maximum) that overflow a product or a square
SANE_POSE_VALUE = st.one_of(st.floats(-20.0, 20.0), st.floats(-1e6, 1e6), NON_FINITE)
HUGE = st.sampled_from([1e300, -1e300, 1.7e308, -1.7e308])
HUGE_POSE_VALUE = st.one_of(st.floats(-20.0, 20.0), HUGE, NON_FINITE)
BAD_POSE_SHAPE = st.sampled_from([(0.0, 0.0), (0.0, 0.0, 0.0, 0.0), None, 'pose', (0.0, 'x', 0.0),
                                  (None, 0.0, 0.0), ()])


@st.composite
def paths(draw, timed=None, allow_faults=True):
    """(timed, t or None, x, y, theta or None, bad): random polylines of 2..50 points with
    repeated points, optional headings, optionally a NaN/inf somewhere or non-increasing times.
    ``bad`` says whether the data is invalid for a Trajectory (the oracle of the test)."""
    if timed is None:
        timed = draw(st.booleans())
    count = draw(st.integers(2, 50))
    scale = draw(st.sampled_from([1e-3, 1.0, 10.0, 1e3, 1e6]))
    points = []
    for _ in range(count):
        if points and draw(st.integers(0, 5)) == 0 and (allow_faults or timed):
            points.append(points[-1])          # a repeated point (an error only if untimed)
        else:
            points.append((draw(st.floats(-1.0, 1.0)) * scale, draw(st.floats(-1.0, 1.0)) * scale))
    x = [p[0] for p in points]
    y = [p[1] for p in points]
    theta = None
    if draw(st.booleans()):
        theta = draw(st.lists(st.floats(-10.0, 10.0), min_size=count, max_size=count))
    t = None
    if timed:
        steps = draw(st.lists(st.one_of(st.floats(1e-3, 2.0), st.sampled_from([1e-6, 50.0])),
                              min_size=count - 1, max_size=count - 1))
        if allow_faults and draw(st.integers(0, 4)) == 0:   # a non-monotone or repeated time
            index = draw(st.integers(0, count - 2))
            steps[index] = draw(st.sampled_from([0.0, -0.1, -5.0]))
        t0 = draw(st.floats(-100.0, 100.0))
        t = [t0]
        for step in steps:
            t.append(t[-1] + step)
    if allow_faults and draw(st.integers(0, 3)) == 0:  # a NaN/inf in one of the arrays
        arrays = [x, y] + ([t] if timed else []) + ([theta] if theta is not None else [])
        target = draw(st.sampled_from(arrays))
        target[draw(st.integers(0, count - 1))] = draw(NON_FINITE)
    values = [v for array in (t, x, y, theta) if array is not None for v in array]
    finite = all(math.isfinite(v) for v in values)
    moves = [math.hypot(x[i + 1] - x[i], y[i + 1] - y[i]) for i in range(count - 1)]
    if not finite:
        bad = True
    elif timed:
        bad = not all(b > a for a, b in zip(t, t[1:])) or not sum(moves) > 0.0
    else:
        bad = not all(move > 0.0 for move in moves)
    return timed, t, x, y, theta, bad


def _build(path):
    timed, t, x, y, theta, _ = path
    if timed:
        return Trajectory('random', t, x, y, theta)
    return Trajectory.from_path('random', x, y, theta)


@st.composite
def good_trajectories(draw, timed=None):
    """A Trajectory built from random valid data."""
    path = draw(paths(timed=timed, allow_faults=False).filter(lambda p: not p[-1]))
    return _build(path)


# One control step: the time increment [s] (normal, jitter, zero, backwards, a jump, or a
# non-finite absolute time) and the pose (the unicycle driven by the last command, or a random,
# possibly huge or non-finite one, or one of the wrong shape).
TIME_STEP = st.one_of(
    st.tuples(st.just('dt'), st.sampled_from([0.1, 0.1, 0.1, 0.0, -0.1, 0.05, 0.3])),
    st.tuples(st.just('dt'), st.floats(-2.0, 2.0)),
    st.tuples(st.just('dt'), st.sampled_from([1e3, 1e6, -1e6, 1e12])),
    st.tuples(st.just('at'), st.one_of(NON_FINITE, st.sampled_from([1e300, -1e300]))),
)
def _steps(value):
    pose_step = st.one_of(
        st.tuples(st.just('drive'), st.floats(-0.05, 0.05)),
        st.tuples(st.just('drive'), st.floats(-0.05, 0.05)),
        st.tuples(st.just('pose'), st.tuples(value, value, value)),
        st.tuples(st.just('shape'), BAD_POSE_SHAPE),
    )
    return st.lists(st.tuples(TIME_STEP, pose_step), min_size=1, max_size=40)


STEPS = _steps(SANE_POSE_VALUE)
HUGE_STEPS = _steps(HUGE_POSE_VALUE)


def _finite_pose(pose):
    try:
        return len(pose) == 3 and all(isinstance(v, float) and math.isfinite(v) for v in pose)
    except TypeError:
        return False


def _run(controller, trajectory, start, steps):
    """Reset on ``trajectory`` at ``start`` and play ``steps``; check every step's outcome."""
    controller.reset(trajectory, start, float(trajectory.t[0]))
    time, pose, command = float(trajectory.t[0]), start, (0.0, 0.0)
    for (time_kind, time_value), (pose_kind, pose_value) in steps:
        candidate_time = time + time_value if time_kind == 'dt' else time_value
        if pose_kind == 'drive':
            # the unicycle of eq. (1) under the last command, plus a disturbance
            x, y, theta = pose
            dt = controller.sample_time
            candidate = (x + command[0] * math.cos(theta) * dt + pose_value,
                         y + command[0] * math.sin(theta) * dt - pose_value,
                         theta + command[1] * dt + pose_value)
        else:
            candidate = pose_value
        usable = _finite_pose(candidate) and math.isfinite(candidate_time)
        if not usable:
            with pytest.raises(TrackingInputError):
                controller.step(candidate_time, candidate)
            continue
        command = controller.step(candidate_time, candidate)
        _assert_command(controller, command)
        time, pose = candidate_time, candidate
    # nothing was lost on a rejected input: a good step still gives a good command
    _assert_command(controller, controller.step(time + controller.sample_time, pose))


# ---------------------------------------------------------------------------------------------
# Paths: bad data is a TrajectoryError, good data a Trajectory
# ---------------------------------------------------------------------------------------------

@settings(max_examples=300, **DETERMINISTIC)
@given(paths())
def test_trajectory_construction_refuses_bad_data_and_accepts_good(path):
    bad = path[-1]
    if bad:
        with pytest.raises(TrajectoryError):
            _build(path)
    else:
        trajectory = _build(path)
        assert len(trajectory) == len(path[2])
        assert math.isfinite(trajectory.length) and trajectory.length > 0.0


# ---------------------------------------------------------------------------------------------
# Poses and time sequences: every command finite and within the limits
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize('name', sorted(FACTORIES))
@settings(max_examples=60, **DETERMINISTIC)
@given(trajectory=good_trajectories(),
       offset=st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-4.0, 4.0)),
       steps=STEPS)
def test_random_poses_paths_and_times_give_finite_commands_within_limits(
        name, trajectory, offset, steps):
    controller = FACTORIES[name]()
    x0, y0, th0 = trajectory.initial_pose()
    _run(controller, trajectory, (x0 + offset[0], y0 + offset[1], th0 + offset[2]), steps)



@pytest.mark.parametrize('name', [
    'hinf_paper_bearing', 'hinf_robust',
    'kanayama',
    'pure_pursuit'])
@settings(max_examples=60, **DETERMINISTIC)
@given(trajectory=good_trajectories(), steps=HUGE_STEPS)
@example(trajectory=Trajectory('standing', [0.0, 1.0, 2.0], [0.0] * 3, [0.0, 0.001, 0.001]),
         steps=[(('dt', 1.0), ('pose', (0.0, 1.7e308, 0.0)))])   # found: Kanayama W = NaN
@example(trajectory=Trajectory('line', [0.0, 10.0], [0.0, 1.0], [0.0, 0.0]),
         steps=[(('dt', 0.1), ('pose', (-1e300, 1.7e308, 1e300)))])  # found: pure pursuit W = NaN
def test_huge_poses_give_finite_commands_within_limits(name, trajectory, steps):
    """Poses with 1e300 or near-maximum coordinates (finite, so accepted by check_pose): every
    command finite and within limits, zero when the tracker reports a fault."""
    _run(FACTORIES[name](), trajectory, trajectory.initial_pose(), steps)


@pytest.mark.parametrize('name', sorted(FACTORIES))
@settings(max_examples=40, **DETERMINISTIC)
@given(trajectory=good_trajectories(),
       start=st.tuples(SANE_POSE_VALUE, SANE_POSE_VALUE, SANE_POSE_VALUE),
       start_time=st.one_of(st.floats(-1e6, 1e6), NON_FINITE))
def test_reset_refuses_an_unusable_start_and_accepts_a_finite_one(name, trajectory, start,
                                                                  start_time):
    controller = FACTORIES[name]()
    if not (_finite_pose(start) and math.isfinite(start_time)):
        with pytest.raises(TrackingInputError):
            controller.reset(trajectory, start, start_time)
        return
    controller.reset(trajectory, start, start_time)
    for k in range(1, 6):
        _assert_command(controller, controller.step(start_time + k * controller.sample_time,
                                                    start))


@pytest.mark.parametrize('name', sorted(FACTORIES))
def test_step_before_reset_is_a_tracking_input_error(name):
    with pytest.raises(TrackingInputError):
        FACTORIES[name]().step(0.0, (0.0, 0.0, 0.0))


# ---------------------------------------------------------------------------------------------
# Absurd (finite) path coordinates: accepted or refused, never a NaN-driven command
# ---------------------------------------------------------------------------------------------

UNIT = st.floats(-1.0, 1.0).filter(lambda v: abs(v) > 1e-3)


@pytest.mark.parametrize('name', [
    'hinf_paper_bearing',
    'hinf_robust',
    'kanayama',
    'pure_pursuit'])
@settings(max_examples=40, **DETERMINISTIC)
@given(magnitude=st.sampled_from([1e150, 1e200, 1e300, 1e307, 1.7e308]),
       xs=st.lists(UNIT, min_size=2, max_size=8), ys=st.lists(UNIT, min_size=8, max_size=8),
       timed=st.booleans(), on_path=st.booleans())
# the failing examples found (issue 12), run first on every run
@example(magnitude=1e200, xs=[1.0, 0.5, 1.0], ys=[1.0] * 8, timed=False, on_path=True)
@example(magnitude=1.7e308, xs=[-0.5, 0.9], ys=[0.3, -0.8] + [0.5] * 6, timed=True, on_path=True)
@example(magnitude=1.7e308, xs=[0.0, 1.0], ys=[0.0, -1.0] + [0.5] * 6, timed=True,
         on_path=False)
def test_huge_path_coordinates_never_drive_the_robot_by_overflow(name, magnitude, xs, ys, timed,
                                                                 on_path):
    """The issue's 1e300 ``nav_msgs/Path``: either a TrajectoryError at construction, or every
    command finite and within limits (zero with ``fault`` set where the numbers overflow)."""
    x = [value * magnitude for value in xs]
    y = [value * magnitude for value in ys[:len(xs)]]
    try:
        if timed:
            trajectory = Trajectory('huge', np.arange(len(x)) * 10.0, x, y)
        else:
            trajectory = Trajectory.from_path('huge', x, y)
    except TrajectoryError:
        return
    controller = FACTORIES[name]()
    start = trajectory.initial_pose() if on_path else (0.0, 0.0, 0.0)
    try:
        controller.reset(trajectory, start, float(trajectory.t[0]))
    except (TrackingInputError, TrajectoryError):
        return
    for k in range(1, 21):
        command = controller.step(float(trajectory.t[0]) + k * controller.sample_time, start)
        _assert_command(controller, command)


# ---------------------------------------------------------------------------------------------
# A non-finite value inside the H-infinity tracker: (0, 0) and fault, never a limit
# ---------------------------------------------------------------------------------------------

HINF = ('hinf_robust', 'hinf_paper_bearing')



@pytest.mark.parametrize('name', HINF)
@settings(max_examples=60, **DETERMINISTIC)
@given(trajectory=good_trajectories(), warmup=st.integers(0, 15), value=NON_FINITE,
       data=st.data())
def test_non_finite_controller_state_gives_zero_and_fault(name, trajectory, warmup, value, data):
    """Fault injection: a NaN/inf written into K_rd's state while tracking (what an overflow
    would leave). The command is exactly (0, 0) from then on (never a limit), ``fault`` says
    why, and a reset tracks again with finite commands."""
    _inject(name, trajectory, warmup, 'state', value, data)


@pytest.mark.parametrize('name', [name for name in HINF])
@settings(max_examples=60, **DETERMINISTIC)
@given(trajectory=good_trajectories(), where=st.sampled_from(['a', 'b', 'c', 'd']),
       value=NON_FINITE, behind=st.floats(0.0, 1.0), data=st.data())
@example(trajectory=Trajectory('line', [0.0, 15.0], [0.0, 3.0], [0.0, 0.0]), where='d',
         value=math.inf, behind=0.5, data=None)   # found: +inf masked by the stopping speed
def test_non_finite_controller_matrix_gives_zero_and_fault(name, trajectory, where, value, behind,
                                                           data):
    """Fault injection: a NaN/inf in one entry of A, B, C or D (a controller that bypassed the
    file checks), the robot ``behind`` m behind the start of the reference. The command is
    (0, 0) from the first sample the value reaches the output."""
    _inject(name, trajectory, 0, where, value, data, behind)


@pytest.mark.parametrize('name', HINF)
@settings(max_examples=20, **DETERMINISTIC)
@given(trajectory=good_trajectories(), data=st.data())
def test_nan_operating_heading_is_refused_before_it_can_reach_a_command(name, trajectory, data):
    """The issue's ``operating_point_heading: .nan`` handed to the tracker in code (the file
    loader refuses it earlier): refused at construction with a ConfigError naming theta0."""
    base = FACTORIES[name]()
    with pytest.raises(ConfigError, match='theta0'):
        HinfTracker(dataclasses.replace(base.controller, operating_heading=math.nan), LIMITS,
                    base.settings)


def _inject(name, trajectory, warmup, where, value, data, behind=0.0):
    """Run a tracker with ``value`` injected at ``where`` (entry (0, 0) when ``data`` is None)
    and check the fault contract."""
    def index(size):
        return 0 if data is None else data.draw(st.integers(0, size - 1))

    base = FACTORIES[name]()
    controller = base.controller
    if where in 'abcd':
        matrix = np.array(getattr(controller, where), dtype=float)
        matrix[index(matrix.shape[0]), index(matrix.shape[1])] = value
        controller = dataclasses.replace(controller, **{where: matrix})
    elif where == 'operating_heading':
        controller = dataclasses.replace(controller, operating_heading=value)
    tracker = HinfTracker(controller, LIMITS, base.settings)
    x0, y0, theta0 = trajectory.initial_pose()
    pose = (x0 - behind * math.cos(theta0), y0 - behind * math.sin(theta0), theta0)
    time = float(trajectory.t[0])
    tracker.reset(trajectory, pose, time)
    if where == 'state':
        for _ in range(warmup):
            time += tracker.sample_time
            _assert_command(tracker, tracker.step(time, pose))
        state = tracker._runner.x
        state[index(len(state))] = value
    mode_before = tracker.mode
    commands = []
    for _ in range(3):
        time += tracker.sample_time
        commands.append(tracker.step(time, pose))
        _assert_command(tracker, commands[-1])
    # the start of arrival resets the state before the output (the injected value is gone)
    arrival_reset = where == 'state' and mode_before == 'tracking' and tracker.mode == 'arriving'
    if where in ('c', 'd', 'operating_heading', 'state') and not (
            tracker.goal_reached or tracker.mode == 'stopped' or arrival_reset):
        # the output reads every state and error entry: the first step sees the value
        assert tracker.fault is not None, (where, commands)
        assert commands[0] == (0.0, 0.0)
    if tracker.fault is not None:
        assert tracker.mode == 'fault'
        first = commands.index((0.0, 0.0))
        assert all(command == (0.0, 0.0) for command in commands[first:]), commands
        assert tracker.last_command == (0.0, 0.0)
    if where == 'state':
        tracker.reset(trajectory, pose, time)
        assert tracker.fault is None
        for _ in range(3):
            time += tracker.sample_time
            command = tracker.step(time, pose)
            _assert_command(tracker, command)
        assert tracker.fault is None


# ---------------------------------------------------------------------------------------------
# Settings overrides: bad ones are ConfigError, good ones give a working tracker
# ---------------------------------------------------------------------------------------------

POSITIVE = ('max_position_error', 'max_along_error', 'max_cross_error', 'freeze_radius',
            'max_arrival_heading_error', 'goal_tolerance', 'goal_speed', 'goal_timeout',
            'path_speed', 'wait_stop')
NONNEGATIVE = ('turn_window', 'wait_start')
NOT_A_NUMBER = st.sampled_from([True, False, None, '1.0', [1.0], {'v': 1.0}])
BAD_NUMBER = st.one_of(NON_FINITE, NOT_A_NUMBER)


def _setting(key):
    """(valid values, invalid values) of one tracker.yaml setting."""
    if key == 'heading_gate':
        return st.booleans(), st.sampled_from([0, 1, 'yes', None, math.nan, 1.0])
    if key == 'feedforward':
        return st.sampled_from(FEEDFORWARDS), st.sampled_from([True, False, 'Preview', '', 1,
                                                                None])
    if key == 'error_frame':
        return st.sampled_from(ERROR_FRAMES), st.sampled_from(['world', '', 'Robot', 1, None])
    if key == 'aim_samples':
        return st.integers(1, 50), st.one_of(st.sampled_from([0, -1, 51, 1000, 1.0, 2.5, True,
                                                              '3', None]), NON_FINITE)
    if key == 'corner_slowdown':
        return st.floats(0.0, 1.0), st.one_of(st.floats(1.0, 1e6, exclude_min=True),
                                              st.floats(-1e6, 0.0, exclude_max=True), BAD_NUMBER)
    if key in NONNEGATIVE:
        return (st.one_of(st.floats(0.0, 5.0), st.just(1e6)),
                st.one_of(st.floats(-1e6, 0.0, exclude_max=True), BAD_NUMBER))
    assert key in POSITIVE, key
    return (st.one_of(st.floats(1e-3, 10.0), st.sampled_from([1e-9, 1e6, 1e300])),
            st.one_of(st.floats(-1e6, 0.0), BAD_NUMBER))


SETTING_KEYS = ('feedforward', 'error_frame', 'aim_samples', 'heading_gate', 'corner_slowdown') \
    + NONNEGATIVE + POSITIVE


@st.composite
def tracker_overrides(draw):
    """(overrides, expected valid): a few settings, each valid or not; sometimes an unknown key
    or a bad controller_file."""
    overrides, valid = {}, True
    for key in draw(st.lists(st.sampled_from(SETTING_KEYS), min_size=1, max_size=5,
                             unique=True)):
        good, bad = _setting(key)
        if draw(st.integers(0, 3)) == 0:
            overrides[key] = draw(bad)
            valid = False
        else:
            overrides[key] = draw(good)
    extra = draw(st.integers(0, 9))
    if extra == 0:
        overrides[draw(st.sampled_from(['corner_scope', 'gain', 'Feedforward', '']))] = 1.0
        valid = False
    elif extra == 1:
        overrides['controller_file'] = draw(st.sampled_from([123, [], [''], None, 1.5]))
        valid = False
    merged = dict(TRACKER_DEFAULTS, **overrides)
    if valid and not merged['wait_stop'] > merged['wait_start']:
        valid = False
    return overrides, valid


@pytest.mark.parametrize('controller_file', sorted(CONTROLLERS))
@settings(max_examples=150, **DETERMINISTIC)
@given(case=tracker_overrides(), trajectory=good_trajectories(), steps=STEPS)
def test_tracker_settings_overrides_bad_is_config_error_good_tracks(controller_file, case,
                                                                     trajectory, steps):
    overrides, valid = case
    if not valid:
        with pytest.raises(ConfigError):
            load_tracker_settings(**overrides)
        return
    settings_ = load_tracker_settings(**overrides)
    for key, value in overrides.items():
        assert getattr(settings_, key) == value
    tracker = HinfTracker(CONTROLLERS[controller_file], LIMITS, settings_)
    _run(tracker, trajectory, trajectory.initial_pose(), steps)


KANAYAMA_KEYS = [f.name for f in dataclasses.fields(load_baseline_config()['kanayama'])]
RPP_FLAGS = ('use_velocity_scaled_lookahead_dist', 'use_regulated_linear_velocity_scaling',
             'use_rotate_to_heading')
RPP_NONNEGATIVE = ('regulated_linear_scaling_min_speed', 'min_approach_linear_velocity')
RPP_KEYS = [f.name for f in dataclasses.fields(load_baseline_config()['pure_pursuit'])]


@st.composite
def baseline_overrides(draw, keys, flags=(), nonnegative=()):
    overrides, valid = {}, True
    for key in draw(st.lists(st.sampled_from(keys), min_size=1, max_size=5, unique=True)):
        broken = draw(st.integers(0, 3)) == 0
        if key in flags:
            value = draw(st.sampled_from([0, 1, 'true', None]) if broken else st.booleans())
        elif key == 'desired_linear_vel':
            value = draw(st.one_of(st.floats(-1.0, 0.0), BAD_NUMBER.filter(lambda v: v is not None))
                         if broken else st.one_of(st.none(), st.floats(1e-3, 2.0)))
        elif key in nonnegative:
            value = draw(st.one_of(st.floats(-1e3, 0.0, exclude_max=True), BAD_NUMBER)
                         if broken else st.floats(0.0, 2.0))
        else:
            value = draw(st.one_of(st.floats(-1e3, 0.0), BAD_NUMBER)
                         if broken else st.one_of(st.floats(1e-3, 20.0), st.just(1e6)))
        overrides[key] = value
        valid = valid and not broken
    if draw(st.integers(0, 9)) == 0:
        overrides['no_such_gain'] = 1.0
        valid = False
    return overrides, valid


def _rpp_consistent(overrides):
    params = dataclasses.replace(load_baseline_config()['pure_pursuit'], **overrides)
    return params.min_lookahead_dist <= params.max_lookahead_dist


@pytest.mark.parametrize('cls, cases', [
    (KanayamaController, baseline_overrides(KANAYAMA_KEYS)),
    (PurePursuitController, baseline_overrides(RPP_KEYS, RPP_FLAGS, RPP_NONNEGATIVE)),
], ids=['kanayama', 'pure_pursuit'])
@settings(max_examples=100, **DETERMINISTIC)
@given(data=st.data(), trajectory=good_trajectories(), steps=STEPS)
def test_baseline_overrides_bad_is_config_error_good_tracks(cls, cases, data, trajectory, steps):
    overrides, valid = data.draw(cases)
    if valid and cls is PurePursuitController:
        valid = _rpp_consistent(overrides)
    if not valid:
        with pytest.raises(ConfigError):
            cls(LIMITS, **overrides)
        return
    _run(cls(LIMITS, **overrides), trajectory, trajectory.initial_pose(), steps)


# ---------------------------------------------------------------------------------------------
# The failing examples the properties found (issue 12), fixed: each stays as a regression test
# ---------------------------------------------------------------------------------------------

def test_known_failure_kanayama_huge_pose_on_a_standing_reference():
    standing = Trajectory('standing', [0.0, 1.0, 2.0], [0.0, 0.0, 0.0], [0.0, 0.001, 0.001])
    controller = KanayamaController(LIMITS)
    controller.reset(standing, (0.0, 0.0, 0.0), 0.0)
    _assert_command(controller, controller.step(1.0, (0.0, 1.7e308, 0.0)))  # today (0.0, nan)


def test_known_failure_pure_pursuit_huge_pose():
    line = Trajectory('line', [0.0, 10.0], [0.0, 1.0], [0.0, 0.0])
    controller = PurePursuitController(LIMITS)
    controller.reset(line, (0.0, 0.0, 0.0), 0.0)
    _assert_command(controller, controller.step(0.1, (-1e300, 1.7e308, 1e300)))  # (0.1, nan)


def test_known_failure_pure_pursuit_huge_path():
    huge = Trajectory('huge', [0.0, 10.0], [0.0, 1.7e308], [0.0, -1.7e308])
    controller = PurePursuitController(LIMITS)
    controller.reset(huge, (0.0, 0.0, 0.0), 0.0)
    _assert_command(controller, controller.step(0.1, (0.0, 0.0, 0.0)))  # today (1.0, nan)


@pytest.mark.parametrize('name', HINF)
def test_known_failure_hinf_untimed_path_with_1e200_coordinates(name):
    huge = Trajectory.from_path('huge', [1e200, 5e199, 1e200], [1e200, 1e200, 1e200])
    tracker = FACTORIES[name]()
    tracker.reset(huge, (1e200, 1e200, math.pi), 0.0)
    command = tracker.step(0.1, (1e200, 1e200, math.pi))
    _assert_command(tracker, command)
    assert tracker.fault is not None


@pytest.mark.parametrize('name', HINF)
def test_known_failure_hinf_inf_output_masked_by_the_stopping_speed(name):
    """Today: D[0][0] = inf with the robot 0.5 m behind the reference gives (0.138, 0.0) and no
    fault (the +inf forward output went through min(v, stopping speed) and then the band
    a_max T0 / (1 - e^(-T0/tau)) = 0.154 m/s); the state is already inf and only the next sample
    faults."""
    base = FACTORIES[name]()
    d = np.array(base.controller.d)
    d[0, 0] = math.inf
    tracker = HinfTracker(dataclasses.replace(base.controller, d=d), LIMITS, base.settings)
    line = Trajectory('line', [0.0, 15.0], [0.0, 3.0], [0.0, 0.0])
    tracker.reset(line, (-0.5, 0.0, 0.0), 0.0)
    assert tracker.step(0.1, (-0.5, 0.0, 0.0)) == (0.0, 0.0)
    assert tracker.fault is not None


def test_known_failure_hinf_inf_operating_heading_is_a_config_error():
    base = FACTORIES['hinf_robust']()
    with pytest.raises(ConfigError):
        HinfTracker(dataclasses.replace(base.controller, operating_heading=math.inf), LIMITS,
                    base.settings)
