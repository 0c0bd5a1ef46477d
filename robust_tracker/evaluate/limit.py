"""The physical limit: the best RMS position error any controller could reach on a trajectory.

Not a controller but a bound. It knows the whole reference in advance and the true plant, and
it chooses the whole command sequence at once. The problem it solves is the closed-loop
evaluator's, with the same sample time, the same zero-order hold and the same start pose: find
the commands u_k = (V_k, W_k), one per sample T0, that minimise the RMS position error of the
simulated robot against the time-indexed reference at the control samples. The plant is the
Pioneer model of :mod:`robust_tracker.sim.simulator`: the unicycle of eq. (1) behind the
first-order velocity lag, with its speed and acceleration limits, and under plant variation the
varied plant (lag, delay, V and W gain errors).

The method is single shooting with exact forward sensitivities, solved by
``scipy.optimize.least_squares`` (trust region with bounds).
- **Speed limits** are bounds on the commands.
- **The acceleration limit** |k u - v| <= k a T0 / (1 - exp(-T0/tau)) (where the lag model
  promises a T0 over the sample, the most the base can gain, as the tracker limits its commands:
  :func:`robust_tracker.sim.simulator.band_time`; v the base's velocity when the command takes
  effect, the delay rounded to samples; k the gain) is a penalty residual.
- **Warm start:** the commands of a controller's run (the H-infinity tracker's by default).
- **The figure reported** is the RMS of those commands replayed in the real
  :class:`PioneerSimulator`: an achievable run of the true plant, so an upper bound on the true
  optimum, and a lower bound on what any controller can do, up to the solver's optimality gap.
- **How close it is:** the solver status and the cost change when the solver is restarted from
  its own solution with a small perturbation, repeated while a restart still gains 1 % or more
  (the change reported is the last one: above -1 %, converged to 1 %).

The error window is the reference's duration plus ``hold_time`` (the same 5 s a controller gets
after declaring its goal in the evaluator).
"""
import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ..sim.simulator import PioneerSimulator, band_time


@dataclass
class LimitResult:
    """The best run found and how it was found."""

    rms_position_error_m: float      # replayed in the real simulator
    rms_model_m: float               # in the optimisation model
    commands: np.ndarray             # (N, 2) V [m/s], W [rad/s]
    times: np.ndarray                # (N,) s, on the trajectory's clock
    poses: np.ndarray                # (N, 3) replayed true poses
    status: int                      # scipy least_squares status
    message: str
    evaluations: int
    restart_change: float            # relative RMS change after a perturbed restart
    seconds: float


class _Model:
    """The plant as a differentiable map from the command sequence to the poses at the samples.

    Per substep h = T0 / substeps: v <- u + (v - u) e^(-h / tau) (the lag below its rate limit),
    the mean velocity over the substep moves the pose along the exact arc of eq. (1). Commands
    act ``delay_substeps`` substeps late, scaled by (k_V, k_W)."""

    def __init__(self, period, substeps, lag, delay, v_scale, w_scale, start_pose):
        self.period, self.substeps = period, substeps
        self.h = period / substeps
        self.lag = lag
        self.decay = math.exp(-self.h / lag) if lag > 0.0 else 0.0
        # mean of v over a substep: u + (v0 - u) * mean_factor
        self.mean_factor = (lag * (1.0 - self.decay) / self.h) if lag > 0.0 else 0.0
        # a delay of (D + f) substeps: each substep follows (1 - f) of the command D substeps
        # back and f of the one before (exact for f = 0, first order in h otherwise)
        whole = math.floor(delay / self.h + 1e-9)
        self.delay_substeps = int(whole)
        self.delay_fraction = max(0.0, delay / self.h - whole)
        self.scale = np.array([v_scale, w_scale])
        self.start = np.array(start_pose, dtype=float)

    def simulate(self, commands, sensitivities=False):
        """Poses at the N samples (N, 3), base velocities before each sample (N, 2), and with
        ``sensitivities`` the Jacobians d pose_k / d u (N, 3, 2N) and d vel_k / d u (N, 2, 2N)."""
        n = commands.shape[0]
        applied = np.repeat(commands * self.scale, self.substeps, axis=0)
        fraction = self.delay_fraction
        if self.delay_substeps:
            applied = np.vstack([np.zeros((self.delay_substeps, 2)),
                                 applied[:-self.delay_substeps]])
        if fraction:
            applied = (1.0 - fraction) * applied + fraction * np.vstack([np.zeros((1, 2)),
                                                                         applied[:-1]])
        x, y, theta = self.start
        v = np.zeros(2)
        poses = np.empty((n, 3))
        velocities = np.empty((n, 2))
        if sensitivities:
            # state derivatives with respect to every command component
            dpose = np.zeros((3, 2 * n))
            dvel = np.zeros((2, 2 * n))
            jac_pose = np.empty((n, 3, 2 * n))
            jac_vel = np.empty((n, 2, 2 * n))
        decay, mean_factor, h = self.decay, self.mean_factor, self.h
        for j in range(n * self.substeps):
            if j % self.substeps == 0:
                k = j // self.substeps
                poses[k] = (x, y, theta)
                velocities[k] = v
                if sensitivities:
                    jac_pose[k] = dpose
                    jac_vel[k] = dvel
            u = applied[j]
            mean = u + (v - u) * mean_factor
            distance, rotation = mean[0] * h, mean[1] * h
            half = 0.5 * rotation
            sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
            heading = theta + half
            c, s = math.cos(heading), math.sin(heading)
            if sensitivities:
                # the commands this substep follows: (column, weight)
                sources = []
                source = j - self.delay_substeps
                if source >= 0:
                    sources.append((source // self.substeps, 1.0 - fraction))
                if fraction and source - 1 >= 0:
                    sources.append(((source - 1) // self.substeps, fraction))
                # d mean / d v = mean_factor; d mean / d u (this substep's command) = 1 - mean_factor
                dmean = mean_factor * dvel
                for column, weight in sources:
                    dmean[0, 2 * column] += weight * (1.0 - mean_factor) * self.scale[0]
                    dmean[1, 2 * column + 1] += weight * (1.0 - mean_factor) * self.scale[1]
                # d sinc / d half
                if abs(half) < 1e-4:
                    dsinc = -half / 3.0
                else:
                    dsinc = (math.cos(half) * half - math.sin(half)) / (half * half)
                chord = distance * sinc
                dchord = h * sinc * dmean[0] + distance * dsinc * 0.5 * h * dmean[1]
                dheading = dpose[2] + 0.5 * h * dmean[1]
                dpose[0] += c * dchord - chord * s * dheading
                dpose[1] += s * dchord + chord * c * dheading
                dpose[2] += h * dmean[1]
                dnew = decay * dvel
                for column, weight in sources:
                    dnew[0, 2 * column] += weight * (1.0 - decay) * self.scale[0]
                    dnew[1, 2 * column + 1] += weight * (1.0 - decay) * self.scale[1]
                dvel = dnew
            chord = distance * sinc
            x, y, theta = x + chord * c, y + chord * s, theta + rotation
            v = u + (v - u) * decay
        if sensitivities:
            return poses, velocities, jac_pose, jac_vel
        return poses, velocities


def physical_limit(trajectory, limits, warm_starts, variation=None, start_pose=None,
                   hold_time=5.0, period=0.1, substeps=5, model_substeps=1, max_evaluations=200,
                   acceleration_weight=100.0, lsmr_iterations=60, max_restarts=6,
                   converged=0.01):
    """The best RMS position error found for ``trajectory`` on the (varied) plant.

    ``warm_starts``: (N, 2) command sequences at ``period`` (controllers' runs), each cut or
    padded with zeros to the window; the solver starts from the one whose replay is best, so
    the result is never worse than any of them (the plant is deterministic: replaying a
    controller's commands reproduces its run). The optimisation model takes ``model_substeps`` steps per
    sample (its small discretisation error does not enter the result: the commands are replayed
    in the real simulator with ``substeps``). The solver is restarted from its best solution,
    perturbed, until a restart gains less than ``converged`` (relative RMS) or ``max_restarts``
    restarts; :attr:`LimitResult.restart_change` is the last restart's change. Returns a
    :class:`LimitResult`.
    """
    from scipy.optimize import least_squares
    from scipy.sparse import csr_matrix
    started = _time.perf_counter()
    lag = limits.velocity_time_constant
    delay, v_scale, w_scale = limits.command_delay, 1.0, 1.0
    if variation is not None:
        lag = variation.lag if variation.lag is not None else lag
        delay = variation.delay if variation.delay is not None else delay
        v_scale, w_scale = variation.v_scale, variation.w_scale
    t0 = float(trajectory.t[0])
    n = int(math.ceil((trajectory.duration + hold_time) / period)) + 1
    times = t0 + period * np.arange(n)
    ref_x, ref_y, _, _, _ = trajectory.sample(times)
    pose0 = start_pose or trajectory.initial_pose()
    # the robot file's gains act in the model as in the simulator (the replay applies them itself)
    model = _Model(period, model_substeps, lag, delay, v_scale * limits.linear_gain,
                   w_scale * limits.angular_gain, pose0)
    low = np.tile([-limits.max_linear_velocity, -limits.max_angular_velocity], n)
    high = -low

    def replay(candidate):
        return _replay(limits, candidate, pose0, times, ref_x, ref_y, period, substeps, lag,
                       delay, v_scale, w_scale)

    starts = []
    for warm_start in warm_starts:
        padded = np.zeros((n, 2))
        warm = np.asarray(warm_start, dtype=float)[:n]
        padded[:warm.shape[0]] = warm
        padded = np.clip(padded.ravel(), low, high).reshape(n, 2)
        starts.append((replay(padded)[0], padded))
    if not starts:
        raise ValueError('physical_limit needs at least one warm start')
    best_start_rms, best_start = min(starts, key=lambda item: item[0])
    initial = best_start.ravel()
    scale = 1.0 / math.sqrt(n)
    band = np.array([limits.max_linear_acceleration, limits.max_angular_acceleration]) * \
        band_time(lag, period)
    # the band binds when a command takes effect: delay (rounded to samples) after it is issued
    act_shift = int(round(delay / period))

    def residuals_and_jacobian(flat):
        commands = flat.reshape(n, 2)
        poses, velocities, jac_pose, jac_vel = model.simulate(commands, sensitivities=True)
        if act_shift:
            # the base's velocity when each command takes effect (the delay rounded to samples)
            index = np.minimum(np.arange(n) + act_shift, n - 1)
            velocities, jac_vel = velocities[index], jac_vel[index]
        position = np.concatenate([(poses[:, 0] - ref_x), (poses[:, 1] - ref_y)]) * scale
        jac_position = np.concatenate([jac_pose[:, 0, :], jac_pose[:, 1, :]]) * scale
        # the applied command (gain x command) within gain x the band of the base's velocity
        applied = commands * model.scale
        excess = np.abs(applied - velocities) - band * model.scale     # (n, 2)
        active = excess > 0.0
        penalty = np.where(active, excess, 0.0).ravel() * acceleration_weight * scale
        sign = np.sign(applied - velocities)
        jac_penalty = -(sign[:, :, None] * jac_vel)              # d|k u - v| / du, -dv part
        rows = np.arange(n)
        jac_penalty[rows, 0, 2 * rows] += sign[:, 0] * model.scale[0]
        jac_penalty[rows, 1, 2 * rows + 1] += sign[:, 1] * model.scale[1]
        jac_penalty = (jac_penalty * active[:, :, None]).reshape(2 * n, 2 * n) * \
            acceleration_weight * scale
        return np.concatenate([position, penalty]), np.vstack([jac_position, jac_penalty])

    cache = {}

    def fun(flat):
        residuals, jacobian = residuals_and_jacobian(flat)
        # the position block is lower-triangular in time and the penalty block mostly empty:
        # sparse, the trust-region solver's products cost a fraction of the dense ones
        cache['r'], cache['j'] = residuals, csr_matrix(jacobian)
        cache['x'] = flat.copy()
        return cache['r']

    def jac(flat):
        if 'x' not in cache or not np.array_equal(cache['x'], flat):
            fun(flat)
        return cache['j']

    solution = least_squares(fun, initial, jac=jac, bounds=(low, high), method='trf',
                             max_nfev=max_evaluations, x_scale='jac', tr_solver='lsmr',
                             tr_options={'maxiter': lsmr_iterations})
    commands = solution.x.reshape(n, 2)

    rms, poses = replay(commands)
    if best_start_rms < rms:        # the solver made the best start worse in the true plant
        rms, poses, commands = best_start_rms, replay(best_start)[1], best_start
    # restart from the best solution, slightly perturbed: how much further does the solver get?
    # Again while a restart gains more than `converged` (up to `max_restarts`); the change
    # reported is the last restart's (> -converged: converged to that tolerance)
    rng = np.random.default_rng(0)
    evaluations = solution.nfev
    change = 0.0
    for _ in range(max_restarts):
        perturbed = np.clip(commands.ravel() + rng.normal(0.0, 0.01, commands.size), low, high)
        again = least_squares(fun, perturbed, jac=jac, bounds=(low, high), method='trf',
                              max_nfev=max(10, max_evaluations // 3), x_scale='jac',
                              tr_solver='lsmr', tr_options={'maxiter': lsmr_iterations})
        evaluations += again.nfev
        rms_again, poses_again = replay(again.x.reshape(n, 2))
        change = (rms_again - rms) / rms if rms > 0 else 0.0
        if rms_again < rms:
            rms, poses, commands = rms_again, poses_again, again.x.reshape(n, 2)
        if change > -converged:
            break
    model_poses, _ = model.simulate(commands)
    rms_model = float(np.sqrt(np.mean((model_poses[:, 0] - ref_x) ** 2 +
                                      (model_poses[:, 1] - ref_y) ** 2)))
    return LimitResult(rms, rms_model, commands, times, poses, int(solution.status),
                       str(solution.message), int(evaluations), float(change),
                       _time.perf_counter() - started)


def window_rms(run, trajectory, hold_time=5.0, period=0.1):
    """RMS position error [m] of a closed-loop run over the limit's window (the reference's
    duration plus ``hold_time``, at the control samples); a run that ended earlier is held at its
    last pose, where its zero command leaves the robot."""
    t0 = float(trajectory.t[0])
    n = int(math.ceil((trajectory.duration + hold_time) / period)) + 1
    times = t0 + period * np.arange(n)
    index = np.clip(np.searchsorted(run.times, times - 1e-9), 0, len(run.times) - 1)
    poses = run.poses[index]
    ref_x, ref_y, _, _, _ = trajectory.sample(times)
    return float(np.sqrt(np.mean((poses[:, 0] - ref_x) ** 2 + (poses[:, 1] - ref_y) ** 2)))


def _replay(limits, commands, pose0, times, ref_x, ref_y, period, substeps, lag, delay,
            v_scale, w_scale):
    """RMS position error [m] and true poses of ``commands`` replayed in the real simulator."""
    import dataclasses
    plant = dataclasses.replace(limits, velocity_time_constant=lag, command_delay=delay)
    simulator = PioneerSimulator(plant, pose=pose0, v_scale=v_scale, w_scale=w_scale)
    poses = np.empty((len(times), 3))
    dt = period / substeps
    for k, (v, w) in enumerate(commands):
        poses[k] = simulator.pose
        simulator.command(float(v), float(w), simulator.time)
        for _ in range(substeps):
            simulator.step(dt)
    error = np.hypot(poses[:, 0] - ref_x, poses[:, 1] - ref_y)
    return float(np.sqrt(np.mean(error ** 2))), poses
