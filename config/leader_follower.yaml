# Leader detection, tracking and reference generation for leader-robot following (paper, section 6.1),
# read by robust_tracker.perception.config.load_leader_follower_config(). Distances in m, times in s,
# angles in deg (converted to rad on load).

# Splitting a scan into clusters (robust_tracker.perception.segmentation.segment_scan).
segmentation:
  jump_distance: 0.25       # m, consecutive returns farther apart than this start a new cluster
                            #    (about the gap between a walking person's legs, so both legs form one cluster)
  max_gap_beams: 3          # beams, at most this many missing/invalid returns inside one cluster
  min_points: 2             # returns, smaller clusters are ignored as noise
  edge_margin: 0.10         # m, a cluster end is the object's own edge only when the next beam sees
                            #    nothing or something at least this much farther; a nearer neighbour
                            #    (occluder), the end of the field of view or a return within this of
                            #    range_max cuts the object, whose visible centre then slides with the
                            #    view (a wall fragment): such scans never count as evidence of motion
  continuation_tolerance: 0.05  # m, ... and so does a farther neighbour within this of the extension of the
                            #    cluster's last step (a wall broken into pieces at grazing incidence)

# Which cluster may be the leader (all in the follower's base frame).
gate:
  min_range: 0.25           # m, nearer returns are the follower's own body or noise
  max_range: 4.0            # m, acquisition only within this distance (person/robot ahead)
  bearing_half_width_deg: 50.0  # deg, acquisition only within +-this of straight ahead
  min_width: 0.03           # m, a leg at 1 deg resolution is at least a couple of centimetres wide
  max_width: 0.75           # m, a person's two legs/body or a Pioneer seen across its diagonal (0.58 m)

# Constant-velocity Kalman filter in the odometry frame (robust_tracker.perception.leader_tracker.LeaderTracker).
tracker:
  measurement_std: 0.10     # m, std of the centroid measurement (leg alternation, surface sampling, odometry;
                            #    a rigid leader placed from its outline: shape.rigid_measurement_std)
  accel_psd: 1.0            # m^2/s^3, white-acceleration density (~1 m/s^2 changes over ~1 s: walking, turning)
  initial_velocity_std: 0.7 # m/s, velocity uncertainty of a new track
  max_speed: 1.5            # m/s, fastest plausible leader (brisk walk; Pioneer 2DX tops at ~1.6 m/s)
  gate_chi2: 13.8           # -, Mahalanobis^2 association gate (chi^2, 2 dof, 99.9 %)
  association_distance: 0.5 # m, and never farther than this from the prediction (+ max_speed * time unseen)
  group_radius: 0.45        # m, leg-sized clusters this close to each other are one object (a person's
                            #    two legs); the measurement is their mean centre
  group_max_width: 0.25     # m, only clusters up to this wide are grouped (legs; never a box beside a robot)
  cut_std_factor: 3.0       # -, a measurement whose outline is cut (an end borders a nearer return, the
                            #    field of view or range_max) has this times measurement_std
  track_max_range: 5.0      # m, clusters beyond this are never associated with the track
  acquire_scans: 3          # scans, detections of one object (within object_timeout of each other) before it can become the leader
  acquire_min_displacement: 0.2  # m, ... and it must have moved this far (static clutter never qualifies)
  acquire_window: 2.0       # s, within this time window (least-squares fit of its positions)
  acquire_motion_z: 3.0     # -, and its fitted speed must exceed this many standard errors (jitter has no direction)
  occlusion_timeout: 1.0    # s, the track is predicted through occlusions up to this long
  lost_timeout: 2.5         # s, unseen this long -> LOST (a new leader is then searched for)
  object_timeout: 0.5       # s, every other object (mover or clutter) is forgotten when unseen this long
  static_demote_time: 3.0   # s, a leader track that sits on an object never seen moving for this long
                            #    (a box, a pillar, a wall piece it slid onto) is LOST; a leader that stops
                            #    keeps its track: it is the object that was seen moving before it stopped
  switch_demote_time: 1.0   # s, ... and a track that moved off its object onto another never seen moving
                            #    (the leader hidden, a box face beside it taking the gate) is LOST after this
                            #    unless that object moves (for a single-body leader, shape.rigid_multi: a
                            #    person's legs are objects of their own that take turns standing still)
  reacquire_radius: 1.0     # m, after LOST, a mover this close to the last leader position is taken
  reacquire_window: 5.0     # s,   first (nearest to it) for this long; then the nearest to the robot
  velocity_gate: 0.6        # m/s, an established mover (not part of the leader within acquire_window) whose
                            #    fitted velocity differs from the leader's by more than this is another object
                            #    (a person crossing between the robots) and never feeds the leader's filter
  distinct_distance: 1.5    # m, an established mover that was this far from the detected leader within
                            #    acquire_window is another object (a person crossing between the robots)
                            #    and never feeds the leader's filter; a person's other leg is never this far

# The leader's outline, learnt over its track (robust_tracker.perception.leader_shape.LeaderShape): a
# person's legs, or a rigid body's rectangle (width x length along its heading) from which the centre is
# placed given the faces a scan shows (a robot seen from behind: its back face + half its length).
shape:
  history: 50               # detections remembered for the kind of leader, its leg sizes and visible extents
  size_history: 100         # uncut views remembered for the rectangle's width and length (medians)
  min_samples: 3            # views before a learnt size replaces its prior (the length: that of section
                            #    leader: for a leader of its width within rigid_spread, else a square)
  person_share: 0.3         # -, share of detections that are groups of leg-sized clusters: a person
  merged_legs: 1.6          # leg diameters, a person's single cluster this wide holds both legs
  min_speed: 0.15           # m/s, a slower leader keeps its last heading
  rigid_samples: 5          # widths seen before a leader may count as rigid
  rigid_multi: 0.05         # -, a rigid leader is a group of clusters in at most this share of detections
  rigid_spread: 0.05        # m, ... and the interquartile range of its widths is at most this
                            #    (a person's vary between one leg and both)
  heading_gain: 0.5         # -, share of a new face direction taken into the heading
  max_turn_deg: 28.6        # deg, a face direction farther than this from the heading is not the leader's
                            #    (a rigid body turns gradually; something merged into the view); a heading
                            #    this far from the direction of motion is stale and restarts from the face
                            #    nearest the motion
  min_visible: 0.6          # -, an uncut view of a rigid leader spans at least this share of its smaller
                            #    side (a passer-by's leg in front of it does not), when farther returns bound
                            #    both its edges (beside a dropout its extent is only a lower bound)
  max_visible: 1.2          # -, ... and at most this share of its diagonal, once its length is known
  face_band: 0.04           # m, returns within this of the nearest return across a face of the rectangle
                            #    form that face (its position is their mean: the nearest return alone lies
                            #    ~2 noise std short)
  rigid_measurement_std: 0.05  # m, std of a rigid leader's centre placed from its outline (the scenario suite
                            #    measures 15-34 mm mean error), used for it instead of tracker.measurement_std
                            #    (a person's legs alternate); cut views get cut_std_factor times this

# Static-background map in the odometry frame: returns in cells (or next to cells) that have held
# returns for min_time (decaying with time_constant) are walls/furniture and are removed before
# clustering. Every return is learnt except the leader's own (so a leader that stops is not absorbed,
# while whatever a demoted track sat on is).
background:
  cell_size: 0.10           # m, grid resolution (a cell and its 8 neighbours are checked)
  grid_cells: 256           # cells per side of the wrapping grid (25.6 m >> laser range)
  time_constant: 10.0       # s, evidence decay (forgets odometry drift and objects that moved)
  min_time: 2.0             # s, a cell seen occupied this long is background (longer than a
                            #    planted leg of a person turning on the spot)
  max_scan_interval: 0.5    # s, credit per scan is the scan interval, at most this
  clear_margin: 0.15        # m, a cell that held a return of the previous scan is seen free (its evidence
                            #    forgotten) when the beam towards it and both neighbouring beams now reach
                            #    at least this much farther: a person who stood still and walks away
  clear_window: 0.5         # s, ... and so is a static cell whose last return is at most this old (an object
                            #    that stood still and left slowly: a robot waiting at the start of a convoy
                            #    whose back face recedes 1-2 cm per scan at first)

# Motion told by free space (robust_tracker.perception.free_space): an object moves when its returns lie
# where an earlier scan's beams saw through (it entered free space), or its earlier returns are seen through
# now (it left them), the beam and both neighbours reaching background.clear_margin beyond the point. A wall
# fragment sliding with the robot's view, or a box's face coming into view, is never seen through.
free_space:
  min_share: 0.5            # -, share of an object's returns (entered) or of an earlier view's (left) that
                            #    must be seen through
  scans: 4                  # scans, the earlier scans of the last tracker.acquire_window compared (spread
                            #    over it; bounds the cost)
  hit_tolerance: 0.10       # m, a beam that ended this close to a point hit it
  static_time: 1.0          # s, a measurement most of whose returns were hit by earlier scans, by returns not
                            #    the leader's, and never seen through since, lies on static structure: the
                            #    leader never takes it (a box corner beside its path). For a leader that is not
                            #    a single body (shape.rigid_multi) the hits must be this old: a person's other
                            #    leg stands still for a step (0.3-0.6 s; once 1.1 s in the Neato person bag)

# How long before its stamp each scan was taken, estimated from a recording's static scene
# (robust_tracker.perception.scan_timing; leader_replay --scan-latency auto): the pose source and the
# laser driver need not agree (the Neato's driver stamps ~0.25 s late). The leader follower node then
# takes the robot pose at stamp - its scan_latency parameter. Not used while following.
scan_timing:
  latency_min: -0.3         # s, the latencies tried: from
  latency_max: 0.5          # s, ... to
  latency_step: 0.025       # s, ... by
  gaps: [1, 2, 4, 8]        # scans, each scan is compared with the scans this many earlier
  min_turn: 0.01            # rad, ... when the robot turned at least this much between the two
  min_motion: 0.01          # m,   ... or moved at least this far (else the pair tells nothing)
  min_returns: 10           # returns, a pair counts when at least this many compare
  block_time: 1.0           # s, significance is judged over blocks this long (pairs sharing scans are
                            #    correlated; each block's mean is one sample)
  min_blocks: 10            # blocks, at least this many ...
  min_z: 3.0                # -, ... and the estimate beats latency 0 by this many standard errors

# Breadcrumb reference: the point follow_distance (arc length) behind the leader along its own track.
reference:
  follow_distance: 1.0      # m, arc length kept between follower and leader ("predetermined distance")
  crumb_spacing: 0.20       # m, minimum distance between stored leader positions: 10x the estimate's
                            #    jitter, so the zig-zag of noisy crumbs lengthens the track by only ~1 %
  min_separation: 0.6       # m, the follower holds position when nearer the leader than this (Euclidean)
  resume_distance: 0.10     # m, a holding follower moves again once the leader is this much farther than
                            #    follow_distance ahead (hysteresis: a stopped leader's jitter causes no creep)
  max_crumbs: 4000          # -, oldest crumbs are dropped beyond this (bounded memory)
  acceleration_window: 0.5  # s, the leader's acceleration along its track is the least-squares slope of its
                            #    estimated speed over this window (fewer than three speeds in it give 0);
                            #    the timed reference predicts the leader with it (0: at constant speed).
                            #    Predicted at constant speed, a leader that speeds up is followed one base
                            #    lag late all the while: bench_convoy's robot_2 peaked at 1.13-1.15 m
                            #    instead of 1.08-1.10 m. 0.25 s (three scans at 10 Hz) follows the convoy
                            #    closer still but makes a steady leader's 2 s reference path 0.07 m/s fast
  max_acceleration: 0.3     # m/s^2, ... bounded by this (the follower's base, robot.yaml
                            #    max_linear_acceleration: it cannot follow a faster change; a walking
                            #    person's estimated speed is noisy: over 0.5 s of the Neato
                            #    person_follower bag's 5 Hz scans the unbounded slope is >= 1.5 m/s^2
                            #    in a tenth of them)
  acceleration_settle: 2.0  # s, ... and 0 for this long after the leader is (re)acquired: the velocity
                            #    estimate of a leader acquired on the move is still settling (0.295..0.331
                            #    m/s for a steady 0.3 m/s); extrapolated, the reference ran at 0.18-0.24 m/s
  fallback_time_headway: 0.6  # s, a cooperative follower whose link to its predecessor is down changes its gap
                            #    by this * the change of its own speed (time headway, from the gap it had).
                            #    String stable without communication needs h >= lag + theta - preview = theta
                            #    for the base of config/pioneer2dx.yaml (docs/convoy.md), theta the delay of the
                            #    laser-only feed-forward: 0.18-0.52 s (bench_convoy.py --trajectory line_step)
  gap_ramp_rate: 0.2        # m/s, after a change of time headway (the link returning) the gap moves back to
                            #    the policy's at this rate, never by a jump. 5-s link loss, bench_convoy.py
                            #    --link-loss --trajectory line_step --seeds 12: robot_2's ratio <= 1 in 9 of 12
                            #    runs at 0.2, 3 of 12 at 0.05, 5 of 12 at 0.02 (the gap it closes is h * dv)
  predecessor_window: 5.0   # s, the predecessor's odometry is checked against the laser's view of it over
                            #    the scans of this window (PredecessorLink)

# The leader robot of the paper's experiment: a Pioneer 2DX (the simulators' leader and convoy robots).
# The leader tracker takes its length for a rigid leader of this width whose side it has not seen.
leader:
  footprint_length: 0.44    # m, along its heading
  footprint_width: 0.38     # m, across

# Overrides for other leaders: load_leader_follower_config(profile='person'). The leader's centre is
# found from its visible outline (no size setting), so a walking person seen at leg height (e.g. the
# Neato's laser, ~10 cm up) needs no override today; the profile is kept for users' own settings.
profiles:
  person: {}
