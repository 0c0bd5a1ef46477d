# Robust design for the tracker (the default, config/tracker.yaml controller_file), fast
# half of the speed schedule: the lag-aware model of config/design_lagaware.yaml with a
# performance weight that asks for tracking, not only robustness, and the design's own check
# over the whole plant family the base may turn out to be before a controller is written.
#   design_controller --config config/design_robust_fast.yaml --output config/controller_robust_fast.yaml
# Its companion for 0.1-0.5 m/s is config/design_robust.yaml; docs/hinf_tuning.md has the
# search that chose the weights and the ablation.
design:
  # tau [s]: velocity_time_constant of config/pioneer2dx.yaml (fitted, 0.46 s); 0 = the paper's
  # pure-kinematics G11. test/test_design_lagaware.py checks the two agree.
  actuator_time_constant: 0.46
  # Pure command delay in G11 [s] (Pade of pade_order): at speed the lateral loop gain grows with
  # V, and without it the loop loses stability at V = 0.9 m/s with 0.2 s of delay.
  command_delay: 0.1
  pade_order: 1
  operating_point:                  # eq. (7)
    linear_velocity: 0.7            # V0 [m/s]: the middle of 0.5-0.9 m/s
    heading_deg: 45.0               # theta0 [deg]
  uncertainty:                      # eqs. (22)-(23)
    velocity_spread: 0.2            # dV [m/s]: the family spans V0 +/- dV (lambda in [-1, 1]), A1 = dV dA/dV
    b1: [[0.007, 0.0],              # B1 of eq. (23) [-]
         [0.007, 0.0],
         [0.0, 0.001]]
    c1_diagonal: 0.001              # C1 = c1 I3 of eq. (23) [-]
  weights:
    performance:                    # H(s) of eq. (45) on ex, ey, etheta
      # ex, ey: (s / M + wb) / (s + wb A), the usual mixed-sensitivity performance weight:
      # |S| below A (near-integral action) at low frequency, rising to M above wb; it asks the
      # loop for tracking up to wb, where eq. (45)'s 0.17 / (0.2 s + 1) asks for almost none.
      # etheta keeps eq. (45)'s gain / (time_constant s + 1) (bandwidth 0 = that form).
      form: bandwidth
      bandwidth: [0.2, 0.2, 0.0]    # wb [rad/s]
      peak: [3.0, 3.0, 0.0]         # M [-]
      low_frequency: [0.2, 0.2, 0.0]  # A [-]
      gains: [0.17, 0.17, 0.17]     # [-] (etheta; ex, ey only where bandwidth is 0)
      time_constants: [0.2, 0.2, 0.06667]   # [s]
    robustness:                     # Lm(s) of eq. (46): (n1 s + n0) / (d1 s + d0) I3
      numerator: [0.004018, 0.8036]   # [n1 (s), n0 (-)]
      denominator: [2.0, 1.0]         # [d1 (s), d0 (-)]
    # rho: weight on the control effort u in z (the D12 of eq. (49) is rho I before scaling).
    # With rho = 0 D12 loses rank and SB10AD never returns; the design refuses it.
    control_weight: 0.1             # rho [s/m, s/rad]
    # Gain of the two extra exogenous inputs of eqs. (51)-(53), entering the plant's y and theta
    # states. The paper prints 0.7 in eq. (53); with 0.7 the second Hankel singular value misses the
    # paper's 3.0157 by 59 %, with 0.4 the top four land within 5 % of the printed Sigma, so 0.4 is
    # what the published controller was evidently designed with.
    extra_input_gain: 0.4           # [-]
  frequency_grid:                   # for the Lm bound, the rank tests and the norm checks
    min: 0.001                      # [rad/s]
    max: 10000.0                    # [rad/s]
    points: 400                     # [-]
  synthesis:
    time_limit: 30.0                # [s] SB10AD runs in a child process and is stopped after this
  reduction:
    order: 5                        # states of K_r(s): with the lag, 3 states leave ||K - K_r||_inf = 0.54
                                    # (bound 0.92), 5 states 0.051 (bound 0.099); sigma_6 = 0.024
  discretization:
    sample_time: 0.1                # T0 [s], the Pioneer 2DX control cycle
  robust_stability:
    lambda_points: 81               # [-] grid over lambda in [-1, 1] (V from V0 - dV to V0 + dV)
  # The plant family the sampled loop must be stable over, or no controller is written: every
  # combination of `points` values over each range (the ranges of bench/bench_robustness.py).
  # This design holds it for V from 0.5 m/s up; below, config/design_robust.yaml.
  plant_family:
    velocity: [0.5, 0.9]            # V [m/s] of eq. (22)
    velocity_time_constant: [0.2, 0.8]   # tau [s] of the base's velocity lag
    command_delay: [0.0, 0.2]       # [s] pure delay on V and W (Pade of pade_order)
    linear_gain: [0.9, 1.1]         # [-] applied V / commanded V
    angular_gain: [0.85, 1.15]      # [-] applied W / commanded W
    points: 3                       # [-] per range
    pade_order: 2                   # [-]
