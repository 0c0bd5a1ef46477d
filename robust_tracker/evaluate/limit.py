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
- **The acceleration limit** is the base's own, in the model: the lag whose rate the simulator
  limits (:func:`_lag_coefficients`, exact over a sample, derivatives included), so a command
  beyond what the base can follow is allowed and does what it does on the base (it ramps at its
  limit). Before, the model was the lag alone and the commands were held, by a penalty, within
  the band of the H-infinity tracker's own limit (``band_time``): the limit then could do no
  more than the tracker was allowed to, and on the Pioneer 2DX found nothing better than its run.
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

from ..sim.simulator import PioneerSimulator, lag_step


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


def _lag_coefficients(v, u, h, tau, accel):
    """One substep of the rate-limited lag v' = clip((u - v) / tau, -a, a) from ``v`` under the
    target ``u``, :func:`robust_tracker.sim.simulator.lag_step`, with its derivatives: ``(end,
    mean, d end / d v, d end / d u, d mean / d v, d mean / d u)``. Below a tau of error it is the
    lag, end = u + (v - u) E with E = e^(-h / tau). Beyond, the base first ramps at a for ``ramp``
    = (|u - v| - a tau) / a, then lags over the rest: end = u - s a tau E' with E' = e^(-(h -
    ramp) / tau), so d end / d u = 1 - E' and d end / d v = E', and h times the mean has
    d / d u = (h - ramp) - tau (1 - E'), d / d v = ramp + tau (1 - E'); ramping all substep,
    neither depends on u."""
    end, mean = lag_step(v, u, h, tau, accel)
    error = u - v
    if accel == math.inf or abs(error) <= accel * tau:
        if not tau > 0.0:
            return end, mean, 0.0, 1.0, 0.0, 1.0
        decay = math.exp(-h / tau)
        factor = tau * (1.0 - decay) / h
        return end, mean, decay, 1.0 - decay, factor, 1.0 - factor
    ramp = abs(error) / accel - tau
    if h <= ramp:
        return end, mean, 1.0, 0.0, 1.0, 0.0
    decay = math.exp(-(h - ramp) / tau) if tau > 0.0 else 0.0
    lagged = tau * (1.0 - decay)
    return end, mean, decay, 1.0 - decay, (ramp + lagged) / h, (h - ramp - lagged) / h


class _Model:
    """The plant as a differentiable map from the command sequence to the poses at the samples.

    Per substep h = T0 / substeps the base's velocity follows the simulator's rate-limited lag
    (:func:`_lag_coefficients`: the lag of time constant tau, its rate limited to the
    acceleration limits ``accel``, (a_V, a_W); inf: the lag alone), and the mean velocity over the
    substep moves the pose along the exact arc of eq. (1). Commands act ``delay_substeps``
    substeps late, scaled by (k_V, k_W)."""

    def __init__(self, period, substeps, lag, delay, v_scale, w_scale, start_pose,
                 accel=(math.inf, math.inf)):
        self.period, self.substeps = period, substeps
        self.h = period / substeps
        self.lag = lag
        self.accel = tuple(float(a) for a in accel)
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
        v = [0.0, 0.0]
        poses = np.empty((n, 3))
        velocities = np.empty((n, 2))
        if sensitivities:
            # state derivatives with respect to every command component
            dpose = np.zeros((3, 2 * n))
            dvel = np.zeros((2, 2 * n))
            jac_pose = np.empty((n, 3, 2 * n))
            jac_vel = np.empty((n, 2, 2 * n))
        h, lag = self.h, self.lag
        for j in range(n * self.substeps):
            if j % self.substeps == 0:
                k = j // self.substeps
                poses[k] = (x, y, theta)
                velocities[k] = v
                if sensitivities:
                    jac_pose[k] = dpose
                    jac_vel[k] = dvel
            steps = [_lag_coefficients(v[c], float(applied[j, c]), h, lag, self.accel[c])
                     for c in range(2)]
            mean = (steps[0][1], steps[1][1])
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
                dmean = np.empty((2, 2 * n))
                dnew = np.empty((2, 2 * n))
                for channel in range(2):
                    _, _, end_v, end_u, mean_v, mean_u = steps[channel]
                    dmean[channel] = mean_v * dvel[channel]
                    dnew[channel] = end_v * dvel[channel]
                    for column, weight in sources:
                        gain = weight * self.scale[channel]
                        dmean[channel, 2 * column + channel] += gain * mean_u
                        dnew[channel, 2 * column + channel] += gain * end_u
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
                dvel = dnew
            chord = distance * sinc
            x, y, theta = x + chord * c, y + chord * s, theta + rotation
            v = [steps[0][0], steps[1][0]]
        if sensitivities:
            return poses, velocities, jac_pose, jac_vel
        return poses, velocities


def physical_limit(trajectory, limits, warm_starts, variation=None, start_pose=None,
                   hold_time=5.0, period=0.1, substeps=5, model_substeps=1, max_evaluations=200,
                   lsmr_iterations=60, max_restarts=6, converged=0.01):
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
    # the base's acceleration limits scale with the wheels, as in the simulator
    scales = (v_scale * limits.linear_gain, w_scale * limits.angular_gain)
    model = _Model(period, model_substeps, lag, delay, scales[0], scales[1], pose0,
                   accel=(limits.max_linear_acceleration * scales[0],
                          limits.max_angular_acceleration * scales[1]))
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

    def residuals_and_jacobian(flat):
        poses, _, jac_pose, _ = model.simulate(flat.reshape(n, 2), sensitivities=True)
        position = np.concatenate([(poses[:, 0] - ref_x), (poses[:, 1] - ref_y)]) * scale
        return position, np.concatenate([jac_pose[:, 0, :], jac_pose[:, 1, :]]) * scale

    cache = {}

    def fun(flat):
        residuals, jacobian = residuals_and_jacobian(flat)
        # lower-triangular in time: sparse, the trust-region solver's products cost a fraction
        # of the dense ones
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
