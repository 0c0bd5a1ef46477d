"""The leader follower's configuration (``config/leader_follower.yaml``) and the input checks
every perception stage shares. Paper, section 6.1."""
import functools
import math
from dataclasses import dataclass

from ..config import ConfigError, config_path, load_yaml, require, require_list, require_section


class DetectionInputError(ValueError):
    """A scan, pose, time or position handed to the detector/tracker/reference is unusable."""


@dataclass(frozen=True)
class SegmentationConfig:
    """Scan clustering thresholds (section ``segmentation:``)."""

    jump_distance: float             # m
    max_gap_beams: int               # beams
    min_points: int                  # returns
    edge_margin: float               # m
    continuation_tolerance: float    # m


@dataclass(frozen=True)
class GateConfig:
    """Which cluster may be the leader, in the follower's base frame (section ``gate:``)."""

    min_range: float                 # m
    max_range: float                 # m
    bearing_half_width: float        # rad
    min_width: float                 # m
    max_width: float                 # m


@dataclass(frozen=True)
class TrackerConfig:
    """Constant-velocity Kalman filter and state machine (section ``tracker:``)."""

    measurement_std: float           # m
    accel_psd: float                 # m^2/s^3
    initial_velocity_std: float      # m/s
    max_speed: float                 # m/s
    gate_chi2: float                 # -
    association_distance: float      # m
    group_radius: float              # m
    track_max_range: float           # m
    acquire_scans: int               # scans
    acquire_min_displacement: float  # m
    acquire_window: float            # s
    acquire_motion_z: float          # -
    occlusion_timeout: float         # s
    lost_timeout: float              # s
    object_timeout: float            # s
    static_demote_time: float        # s
    switch_demote_time: float        # s
    reacquire_radius: float          # m
    reacquire_window: float          # s
    distinct_distance: float         # m
    group_max_width: float           # m
    cut_std_factor: float            # -
    velocity_gate: float             # m/s


@dataclass(frozen=True)
class ShapeConfig:
    """The leader's outline model, :class:`.leader_shape.LeaderShape` (section ``shape:``)."""

    history: int                     # detections
    size_history: int                # views
    min_samples: int                 # views
    person_share: float              # -
    merged_legs: float               # leg diameters
    min_speed: float                 # m/s
    rigid_samples: int               # views
    rigid_multi: float               # -
    rigid_spread: float              # m
    heading_gain: float              # -
    max_turn: float                  # rad
    min_visible: float               # -
    max_visible: float               # -
    face_band: float                 # m
    rigid_measurement_std: float     # m


@dataclass(frozen=True)
class BackgroundConfig:
    """Static-background map in the odometry frame (section ``background:``)."""

    cell_size: float                 # m
    grid_cells: int                  # cells per side
    time_constant: float             # s
    min_time: float                  # s
    max_scan_interval: float         # s
    clear_margin: float              # m
    clear_window: float              # s


@dataclass(frozen=True)
class FreeSpaceConfig:
    """Motion told by free space, :mod:`.free_space` (section ``free_space:``)."""

    min_share: float                 # -
    scans: int                       # scans
    hit_tolerance: float             # m
    static_time: float               # s


@dataclass(frozen=True)
class ScanTimingConfig:
    """The scan latency estimate of a recording, :mod:`.scan_timing` (section ``scan_timing:``)."""

    latency_min: float               # s
    latency_max: float               # s
    latency_step: float              # s
    gaps: tuple                      # scans
    min_turn: float                  # rad
    min_motion: float                # m
    min_returns: int                 # returns
    block_time: float                # s
    min_blocks: int                  # blocks
    min_z: float                     # -

    @property
    def candidates(self):
        """The latencies tried [s]: latency_min..latency_max by latency_step."""
        n = int(math.floor((self.latency_max - self.latency_min) / self.latency_step + 1e-9))
        return tuple(round(self.latency_min + k * self.latency_step, 9) for k in range(n + 1))


@dataclass(frozen=True)
class ReferenceConfig:
    """Breadcrumb reference (section ``reference:``)."""

    follow_distance: float           # m
    crumb_spacing: float             # m
    min_separation: float            # m
    resume_distance: float           # m
    max_crumbs: int                  # crumbs
    acceleration_window: float       # s
    max_acceleration: float          # m/s^2
    acceleration_settle: float       # s
    fallback_time_headway: float     # s
    gap_ramp_rate: float             # m/s
    predecessor_window: float        # s


@dataclass(frozen=True)
class LeaderFollowerConfig:
    """Everything of ``config/leader_follower.yaml`` (build it with :func:`load_leader_follower_config`)."""

    segmentation: SegmentationConfig
    gate: GateConfig
    tracker: TrackerConfig
    shape: ShapeConfig
    background: BackgroundConfig
    free_space: FreeSpaceConfig
    reference: ReferenceConfig
    scan_timing: ScanTimingConfig
    leader_length: float             # m, leader footprint along its heading (Pioneer 2DX)
    leader_width: float              # m, across


def load_leader_follower_config(path=None, profile=None):
    """Read ``config/leader_follower.yaml`` (or ``path``) into a :class:`LeaderFollowerConfig`.

    The top-level sections describe the paper's set-up (a Pioneer 2DX leader). ``profile`` names
    an entry of the file's ``profiles:`` mapping whose sections override individual keys, e.g.
    ``'person'`` for a walking person seen at leg height (an empty ``profiles: {name: {}}`` entry
    is the defaults under that name). Every value is range-checked; a missing
    or invalid one raises :class:`ConfigError` naming the file and the key.
    """
    path = path or config_path('leader_follower.yaml')
    data = load_yaml(path)
    if profile is not None:
        profiles = data.get('profiles')
        if not isinstance(profiles, dict) or not isinstance(profiles.get(profile), dict):
            raise ConfigError('%s: no profile %r under profiles:' % (path, profile))
        merged = {key: dict(value) if isinstance(value, dict) else value for key, value in data.items()}
        for section, overrides in profiles[profile].items():
            if not isinstance(overrides, dict) or not isinstance(merged.get(section), dict):
                raise ConfigError('%s: profile %r overrides unknown section %r' % (path, profile, section))
            unknown = set(overrides) - set(merged[section])
            if unknown:
                raise ConfigError('%s: profile %r sets unknown keys %s.%s'
                                  % (path, profile, section, ', '.join(sorted(unknown))))
            merged[section].update(overrides)
        data = merged
    for name in ('segmentation', 'gate', 'tracker', 'shape', 'background', 'free_space', 'reference',
                 'scan_timing', 'leader'):
        require_section(data, name, path)

    def num(key, **kw):
        return require(data, key, path, **kw)

    def integer(key, minimum):
        return require(data, key, path, kind=int, minimum=minimum)

    segmentation = SegmentationConfig(
        jump_distance=num('segmentation.jump_distance', positive=True),
        max_gap_beams=integer('segmentation.max_gap_beams', 0),
        min_points=integer('segmentation.min_points', 1),
        edge_margin=num('segmentation.edge_margin', minimum=0.0),
        continuation_tolerance=num('segmentation.continuation_tolerance', minimum=0.0))
    gate = GateConfig(
        min_range=num('gate.min_range', minimum=0.0),
        max_range=num('gate.max_range', positive=True),
        bearing_half_width=math.radians(num('gate.bearing_half_width_deg', positive=True, maximum=180.0)),
        min_width=num('gate.min_width', minimum=0.0),
        max_width=num('gate.max_width', positive=True))
    if not gate.min_range < gate.max_range:
        raise ConfigError('%s: gate.min_range must be < gate.max_range' % path)
    if not gate.min_width < gate.max_width:
        raise ConfigError('%s: gate.min_width must be < gate.max_width' % path)
    tracker = TrackerConfig(
        measurement_std=num('tracker.measurement_std', positive=True),
        accel_psd=num('tracker.accel_psd', positive=True),
        initial_velocity_std=num('tracker.initial_velocity_std', positive=True),
        max_speed=num('tracker.max_speed', positive=True),
        gate_chi2=num('tracker.gate_chi2', positive=True),
        association_distance=num('tracker.association_distance', positive=True),
        group_radius=num('tracker.group_radius', minimum=0.0),
        track_max_range=num('tracker.track_max_range', positive=True),
        acquire_scans=integer('tracker.acquire_scans', 1),
        acquire_min_displacement=num('tracker.acquire_min_displacement', minimum=0.0),
        acquire_window=num('tracker.acquire_window', positive=True),
        acquire_motion_z=num('tracker.acquire_motion_z', minimum=0.0),
        occlusion_timeout=num('tracker.occlusion_timeout', minimum=0.0),
        lost_timeout=num('tracker.lost_timeout', positive=True),
        object_timeout=num('tracker.object_timeout', positive=True),
        static_demote_time=num('tracker.static_demote_time', positive=True),
        switch_demote_time=num('tracker.switch_demote_time', positive=True),
        reacquire_radius=num('tracker.reacquire_radius', minimum=0.0),
        reacquire_window=num('tracker.reacquire_window', minimum=0.0),
        distinct_distance=num('tracker.distinct_distance', positive=True),
        group_max_width=num('tracker.group_max_width', positive=True),
        cut_std_factor=num('tracker.cut_std_factor', minimum=1.0),
        velocity_gate=num('tracker.velocity_gate', positive=True))
    shape = ShapeConfig(
        history=integer('shape.history', 5),
        size_history=integer('shape.size_history', 5),
        min_samples=integer('shape.min_samples', 1),
        person_share=num('shape.person_share', positive=True, maximum=1.0),
        merged_legs=num('shape.merged_legs', minimum=1.0),
        min_speed=num('shape.min_speed', positive=True),
        rigid_samples=integer('shape.rigid_samples', 1),
        rigid_multi=num('shape.rigid_multi', minimum=0.0, maximum=1.0),
        rigid_spread=num('shape.rigid_spread', positive=True),
        heading_gain=num('shape.heading_gain', positive=True, maximum=1.0),
        max_turn=math.radians(num('shape.max_turn_deg', positive=True, maximum=90.0)),
        min_visible=num('shape.min_visible', positive=True, maximum=1.0),
        max_visible=num('shape.max_visible', minimum=1.0),
        face_band=num('shape.face_band', positive=True),
        rigid_measurement_std=num('shape.rigid_measurement_std', positive=True))
    if shape.rigid_multi >= shape.person_share:
        raise ConfigError('%s: shape.rigid_multi must be < shape.person_share' % path)
    if tracker.occlusion_timeout > tracker.lost_timeout:
        raise ConfigError('%s: tracker.occlusion_timeout must be <= tracker.lost_timeout' % path)
    if tracker.track_max_range < gate.max_range:
        raise ConfigError('%s: tracker.track_max_range must be >= gate.max_range' % path)
    background = BackgroundConfig(
        cell_size=num('background.cell_size', positive=True),
        grid_cells=integer('background.grid_cells', 16),
        time_constant=num('background.time_constant', positive=True),
        min_time=num('background.min_time', positive=True),
        max_scan_interval=num('background.max_scan_interval', positive=True),
        clear_margin=num('background.clear_margin', positive=True),
        clear_window=num('background.clear_window', positive=True))
    if background.cell_size * background.grid_cells < 4.0 * tracker.track_max_range:
        raise ConfigError('%s: background grid (cell_size * grid_cells) must span >= 4 * tracker.track_max_range'
                          % path)
    free_space = FreeSpaceConfig(
        min_share=num('free_space.min_share', positive=True, maximum=1.0),
        scans=integer('free_space.scans', 1),
        hit_tolerance=num('free_space.hit_tolerance', positive=True),
        static_time=num('free_space.static_time', positive=True))
    reference = ReferenceConfig(
        follow_distance=num('reference.follow_distance', positive=True),
        crumb_spacing=num('reference.crumb_spacing', positive=True),
        min_separation=num('reference.min_separation', minimum=0.0),
        resume_distance=num('reference.resume_distance', minimum=0.0),
        max_crumbs=integer('reference.max_crumbs', 2),
        acceleration_window=num('reference.acceleration_window', minimum=0.0),
        max_acceleration=num('reference.max_acceleration', minimum=0.0),
        acceleration_settle=num('reference.acceleration_settle', minimum=0.0),
        fallback_time_headway=num('reference.fallback_time_headway', minimum=0.0),
        gap_ramp_rate=num('reference.gap_ramp_rate', positive=True),
        predecessor_window=num('reference.predecessor_window', positive=True))
    if reference.crumb_spacing >= reference.follow_distance:
        raise ConfigError('%s: reference.crumb_spacing must be < reference.follow_distance' % path)
    gaps = require_list(data, 'scan_timing.gaps', path)
    if not gaps or not all(float(g).is_integer() and g >= 1 for g in gaps):
        raise ConfigError('%s: scan_timing.gaps must be a non-empty list of integers >= 1, got %r' % (path, gaps))
    scan_timing = ScanTimingConfig(
        latency_min=num('scan_timing.latency_min', minimum=-5.0, maximum=0.0),
        latency_max=num('scan_timing.latency_max', minimum=0.0, maximum=5.0),
        latency_step=num('scan_timing.latency_step', positive=True),
        gaps=tuple(int(g) for g in gaps),
        min_turn=num('scan_timing.min_turn', minimum=0.0),
        min_motion=num('scan_timing.min_motion', minimum=0.0),
        min_returns=integer('scan_timing.min_returns', 1),
        block_time=num('scan_timing.block_time', positive=True),
        min_blocks=integer('scan_timing.min_blocks', 2),
        min_z=num('scan_timing.min_z', minimum=0.0))
    if scan_timing.latency_step > scan_timing.latency_max - scan_timing.latency_min:
        raise ConfigError('%s: scan_timing.latency_step must be <= latency_max - latency_min' % path)
    return LeaderFollowerConfig(
        segmentation=segmentation, gate=gate, tracker=tracker, shape=shape, background=background,
        free_space=free_space, reference=reference, scan_timing=scan_timing,
        leader_length=num('leader.footprint_length', positive=True),
        leader_width=num('leader.footprint_width', positive=True))


@functools.lru_cache(maxsize=1)
def default_config():
    return load_leader_follower_config()


def finite_number(value, what):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise DetectionInputError('%s must be a number, got %r' % (what, value)) from None
    if not math.isfinite(value):
        raise DetectionInputError('%s must be finite, got %r' % (what, value))
    return value


def check_pose(pose, what='pose', allow_xy=False):
    """``pose`` as finite floats (x, y, theta); with ``allow_xy`` a 2-vector gives theta = None."""
    try:
        values = [float(v) for v in pose]
    except (TypeError, ValueError):
        raise DetectionInputError('%s must be numbers (x, y, theta), got %r' % (what, pose)) from None
    if len(values) == 2 and allow_xy:
        values.append(0.0)
        heading = None
    elif len(values) == 3:
        heading = values[2]
    else:
        raise DetectionInputError('%s must be (x, y, theta)%s, got %r'
                                  % (what, ' or (x, y)' if allow_xy else '', pose))
    x, y, theta = values
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
        raise DetectionInputError('%s must be finite, got %r' % (what, pose))
    return x, y, (heading if allow_xy else theta)


def check_point(point, what):
    try:
        x, y = (float(v) for v in point)
    except (TypeError, ValueError):
        raise DetectionInputError('%s must be two numbers (x, y), got %r' % (what, point)) from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise DetectionInputError('%s must be finite, got %r' % (what, point))
    return x, y
