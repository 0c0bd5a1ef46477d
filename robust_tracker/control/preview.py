"""Preview feed-forward: the command sequence the base can execute over a receding horizon.

Every control period the tracker hands :class:`PreviewPlanner` the reference positions of the
next N samples (a horizon of N T0 seconds of the timed path). The planner chooses the commands
u_0 .. u_{N-1} (V, W) that bring the *nominal* base, started from the planner's own nominal
state, closest to those positions, and returns the first command (the feed-forward) and the
nominal pose now (the reference the H-infinity loop of Fig. 9 holds the robot to). The H-infinity
loop then rejects what the plan did not foresee (a different lag, gain, slip, the odometry): the
plan is never re-anchored to the measured pose, so it is a feasible reference and feedback and
feed-forward stay two degrees of freedom.

The nominal base is the simulator's plant with the robot file's figures:

* V and W each follow ``gain x command`` delayed by ``command_delay`` through the first-order lag
  ``1 / (tau s + 1)`` (``velocity_time_constant``); commands are held over a period (ZOH), so the
  mean velocity over each of S substeps is a linear map of the base's velocity now, the commands
  still in flight (issued less than the delay ago) and the planned commands, computed once in
  closed form (:func:`robust_tracker.sim.simulator.velocity_lag_response`);
* the pose follows eq. (1) with those mean velocities (midpoint heading per substep);
* the speed limits bound the commands (box), the base's acceleration limit is a penalty on a
  command further than gain x a_max x T0 / (1 - exp(-T0/tau)) from the base's velocity when it
  takes effect (:func:`robust_tracker.sim.simulator.band_time`: the most the base can gain in a
  period; inside the band it may ramp for part of the period, which the nominal base's own step
  (:meth:`PreviewPlanner.advance`) integrates exactly, the plan's linear model not), and a small
  penalty on the command change keeps the plan smooth. A braking plan
  (:meth:`PreviewPlanner.allow_reverse`: an untimed path's timing) may command V below
  ``min_speed`` while the base's V, when each command takes effect, stays at or above it
  (penalty rows as the band's): a base lagging its commands coasts on, at a zero command, by
  V tau past a stop it has not braked for. Where the reference has ended, the heading the
  caller holds (``plan(hold=)``) is a residual too, weighted against the positions. While
  :meth:`PreviewPlanner.limit_changes` bounds them (the approach after a relocalisation), the
  command changes are band rows of their own, as the acceleration band.

It is a linear time-varying least-squares problem around the warm start (the previous plan,
shifted one period): ``iterations`` Gauss-Newton steps of the condensed problem per period, each
a 2M x 2M Cholesky solve (M unknowns per channel after move blocking), the box enforced by
projection. Positions are complex numbers x + i y, so eq. (1) and its Jacobian are a few
vector operations; the cost is computed for several command sequences at once where the plan
compares warm starts. Pure numpy and LAPACK (scipy), no rclpy.

Reversing (V < 0) is a matter of the V bounds (``min_speed``, :meth:`PreviewPlanner.allow_reverse`)
and nothing else in the model: the kinematics and the velocity filter are signed. The tracker
plans forward motion, and through a cusp of a navigation path (:mod:`.navigation`) the reversal
after it.
"""
import math

import numpy as np
from scipy.linalg.lapack import dposv

from ..sim.simulator import band_time, lag_substeps, velocity_lag_response


def _solve_positive(matrix, vector):
    """x with ``matrix`` x = ``vector`` for a symmetric positive definite ``matrix`` (Cholesky,
    LAPACK's dposv, called directly: less overhead than numpy.linalg.solve at this size)."""
    _, solution, info = dposv(matrix, vector)
    return solution if info == 0 else np.linalg.solve(matrix, vector)


class PreviewError(ValueError):
    """A planner setting or input is unusable (non-finite reference, horizon < 1 sample)."""


class PreviewPlanner:
    """Receding-horizon plan of the commands the nominal base can follow (module docstring).

    ``limits``: the robot's :class:`robust_tracker.sim.robot.RobotLimits` (lag, delay, speed and
    acceleration limits; the gains ``linear_gain``/``angular_gain`` when the file has them);
    ``period`` T0 [s]; ``horizon`` [s] (rounded to whole periods); ``substeps`` per period for the
    kinematics; ``smoothness`` [m s / m, m s / rad]: weight of a command change against a metre
    of position error; ``iterations``: Gauss-Newton steps per period; ``min_speed`` [m/s]: lower
    bound of the planned V (0: forward only); ``fine`` [s]: the first stretch of the horizon
    where every period's command is free (default: all of it), beyond which a command is held
    ``block`` [s] (move blocking: fewer unknowns for a long horizon); ``hold_weight`` [m/rad]:
    weight of a held heading's error (:meth:`plan`).
    """

    def __init__(self, limits, period, horizon, substeps=5, smoothness=(0.05, 0.02),
                 iterations=2, min_speed=0.0, acceleration_weight=10.0, cross_weight=0.0,
                 fine=None, block=None, hold_weight=0.2):
        if not (period > 0.0 and math.isfinite(horizon) and horizon >= period):
            raise PreviewError('the preview horizon must be at least one period (%g s), got %r'
                               % (period, horizon))
        self.period = float(period)
        self.steps = n = int(round(horizon / period))
        self.substeps = s = int(substeps)
        self.iterations = int(iterations)
        self.h = h = self.period / s
        self.gains = np.array([float(getattr(limits, 'linear_gain', 1.0)),
                               float(getattr(limits, 'angular_gain', 1.0))])
        lag = float(limits.velocity_time_constant)
        delay = float(getattr(limits, 'command_delay', 0.0))
        # commands issued before now that still act within the horizon (in flight, or the one
        # the base follows now): those issued 1 .. ceil(delay / T0) periods ago
        self.past = past = int(math.ceil(delay / self.period - 1e-9))
        self._min_speed = float(min_speed)
        self.low = np.array([self._min_speed, -limits.max_angular_velocity])
        self.high = np.array([limits.max_linear_velocity, limits.max_angular_velocity])
        # beyond gain x a_max x band_time a command asks for more than the base can gain in a
        # period (as HinfTracker limits its commands)
        self.acceleration = self.gains * np.array([limits.max_linear_acceleration,
                                                   limits.max_angular_acceleration])
        self.band = self.acceleration * band_time(lag, self.period)
        self._lag, self._delay = lag, delay
        self.smooth = np.sqrt(np.asarray(smoothness, dtype=float))
        self.acceleration_weight = float(acceleration_weight)
        # the position error across the reference's heading counts 1 + cross_weight times the
        # error along it (a corner is cut less, at the price of lagging more along the path)
        self.cross_scale = math.sqrt(1.0 + float(cross_weight))
        self._frame = None
        self._reference = None      # the reference positions of the plan (x + i y, (N,))
        self._held = self._hold = None   # the samples whose heading is held, and to what
        self.hold_weight = float(hold_weight)
        self._free_now = None
        self._reverse_mode = None   # (reversing allowed, braking) in force (:meth:`allow_reverse`)
        # columns: [v now, c_-past .. c_-1, u_0 .. u_{N-1}]; rows: the mean velocity of each
        # substep, the velocity when each u_k takes effect
        ends = h * np.arange(1, n * s + 1)
        activations = self.period * np.arange(n) + delay
        columns = 1 + past + n
        mean = np.empty((n * s, columns))
        active = np.empty((n, columns))
        mean[:, 0] = lag * (np.exp(-(ends - h) / lag) - np.exp(-ends / lag)) / h if lag > 0 \
            else 0.0
        active[:, 0] = np.exp(-activations / lag) if lag > 0 else 0.0
        # the substep grid from 0 (velocity_lag_response averages since the previous sample)
        grid = np.concatenate(([0.0], ends))
        for j in range(columns - 1):
            issued = self.period * (j - past)
            start, stop = max(issued + delay, 0.0), max(issued + self.period + delay, 0.0)
            # the last planned command is held beyond the horizon
            times = np.array([start]) if j == columns - 2 else np.array([start, stop])
            values = np.array([1.0]) if j == columns - 2 else np.array([1.0, 0.0])
            if stop <= 0.0:
                mean[:, j + 1] = active[:, j + 1] = 0.0
                continue
            mean[:, j + 1] = velocity_lag_response(times, values, grid, lag)[1:]
            # just before u_k takes effect (its own step not yet)
            active[:, j + 1] = velocity_lag_response(times, values, activations - 1e-12, lag,
                                                     average=False)
        self._mean, self._active = mean, active
        self._mean_u = mean[:, 1 + past:]
        self._active_u = active[:, 1 + past:]
        # both maps of the planned commands, stacked: [mean; active] = free + map @ (gain u)
        self._velocity_map = np.vstack([self._mean_u, self._active_u])
        # a sample k (1..N) sees the substeps before its end
        self._ends = s * np.arange(1, n + 1) - 1
        # the decision vector is [V_0 .. V_{N-1}, W_0 .. W_{N-1}]; command changes
        # u_k - u_{k-1} weighted by smoothness (a constant quadratic form)
        difference = np.eye(n) - np.eye(n, k=-1)
        self._difference = difference
        # move blocking: the unknowns z (M per channel) give the commands u = B z
        fine_steps = n if fine is None else min(n, max(1, int(round(fine / self.period))))
        block_steps = 1 if block is None else max(1, int(round(block / self.period)))
        sizes = [1] * fine_steps
        while sum(sizes) < n:
            sizes.append(min(block_steps, n - sum(sizes)))
        self.blocks = m = len(sizes)
        blocking = np.zeros((n, m))
        blocking[np.arange(n), np.repeat(np.arange(m), sizes)] = 1.0
        self._blocking = blocking
        self._block_mean = blocking.T / blocking.sum(axis=0)[:, None]
        self._mean_z = self._mean_u @ blocking
        self._difference_z = difference @ blocking
        self._smooth_hessian = np.zeros((2 * m, 2 * m))
        for channel in range(2):
            unknowns = slice(channel * m, (channel + 1) * m)
            self._smooth_hessian[unknowns, unknowns] = self.smooth[channel] ** 2 * (
                self._difference_z.T @ self._difference_z)
        # the acceleration band is linear in the commands: gain u_k - v(when u_k acts)
        band_maps = [self.gains[channel] * (np.eye(n) - self._active_u) @ blocking
                     for channel in range(2)]
        self._band_map = np.zeros((2 * n, 2 * m))
        self._band_map[:n, :m], self._band_map[n:, m:] = band_maps
        # the Jacobian of the positions at the samples (complex x + i y) in the unknowns z:
        # the mean velocity map of each substep, and its sum up to each sample's end
        self._mean_z_complex = self._mean_z.astype(complex)
        self._mean_z_summed = np.cumsum(self._mean_z, axis=0)[self._ends]
        self._band_flat = np.concatenate([np.full(n, self.band[0]), np.full(n, self.band[1])])
        # the command changes u_k - u_{k-1} as band rows too, bounded only while
        # :meth:`limit_changes` says so (an approach after a relocalisation)
        change_map = np.zeros((2 * n, 2 * m))
        change_map[:n, :m] = change_map[n:, m:] = self._difference_z
        # a braking plan (:meth:`allow_reverse`) keeps the base's V when each command takes
        # effect at or above min_speed, as band rows |V - min_speed - V_max| <= V_max
        forward_map = np.zeros((n, 2 * m))
        forward_map[:, :m] = self.gains[0] * self._active_u @ blocking
        self._rows_map = np.vstack([self._band_map, change_map, forward_map])
        self._change_rows = np.full(2 * n, np.inf)
        self._forward_rows = np.full(n, np.inf)
        self._change_step = None
        self._high_flat = np.repeat(self.high, m)
        self.reset((0.0, 0.0, 0.0))
        self.allow_reverse(False)       # the V bounds and the band rows in force

    # -- state -------------------------------------------------------------------------------
    def reset(self, pose, velocity=(0.0, 0.0), in_flight=None, commands=None):
        """Start the nominal base at ``pose`` (x, y, theta) with base ``velocity`` (V, W), the
        commands of the last ``past`` periods ``in_flight`` ((past, 2), oldest first; default
        ``velocity`` / gain: the base settled on them) and the warm start ``commands``
        ((N, 2); default: the in-flight command held)."""
        self.pose = tuple(float(value) for value in pose)
        self.velocity = np.array(velocity, dtype=float)
        settled = self.velocity / self.gains
        if in_flight is None:
            in_flight = np.tile(settled, (self.past, 1))
        self.in_flight = np.array(in_flight, dtype=float).reshape(self.past, 2)
        if commands is None:
            commands = np.tile(self.in_flight[-1] if self.past else settled, (self.steps, 1))
        self.commands = np.clip(np.array(commands, dtype=float).reshape(self.steps, 2),
                                self.low, self.high)
        self._issued = self.in_flight[-1] if self.past else settled
        self._damping = 1e-3
        self.poses = None

    def allow_reverse(self, allowed, braking=False):
        """Let the planned V go down to minus the speed limit (a plan through a cusp, where the
        reference reverses) or only to ``min_speed``; with ``braking`` (not reversing) the
        commands may go below it, while the base's V they give stays at or above it (a base
        that lags its commands stops sooner on a braking command than on a zero one), but the
        last, held beyond the horizon."""
        mode = (bool(allowed), bool(braking) and not allowed)
        if self._reverse_mode == mode:
            return                  # every reset of the tracker asks (each scan while following)
        self._reverse_mode = mode
        self.low[0] = -self.high[0] if allowed else self._min_speed
        self._low_flat = np.repeat(self.low, self.blocks)
        self._forward_rows[:] = self.high[0] if mode[1] else np.inf
        if mode[1]:
            self._low_flat[:self.blocks - 1] = -self.high[0]
        self._join_rows()
        self.commands = np.clip(self.commands, self.low, self.high)

    def _join_rows(self):
        """The bounds of every band row: the acceleration band, the command changes (while
        :meth:`limit_changes` bounds them) and the braking rows (:meth:`allow_reverse`)."""
        self._rows_band = np.concatenate([self._band_flat, self._change_rows, self._forward_rows])

    @property
    def change_step(self):
        """The bound of :meth:`limit_changes` in force ((dV, dW) per period), or None."""
        return None if self._change_step is None else tuple(self._change_step)

    def limit_changes(self, step=None):
        """Bound every planned command change u_k - u_{k-1} by ``step`` (dV, dW) per period
        (as the acceleration band: a penalty on the rows it binds, the first command clipped),
        or lift the bound (None)."""
        n = self.steps
        self._change_step = None if step is None else np.array(step, dtype=float)
        self._change_rows = (np.full(2 * n, np.inf) if step is None else
                             np.concatenate([np.full(n, float(step[0])),
                                             np.full(n, float(step[1]))]))
        self._join_rows()

    @property
    def last_issued(self):
        """The last command the plan issued (the reference of the first command change)."""
        return self.in_flight[-1] if self.past else self._issued

    # -- model -------------------------------------------------------------------------------
    def _free(self):
        """The base's response to its velocity now and the commands in flight, stacked: mean
        (V, W) over every substep (N S rows), then (V, W) when each planned command takes effect
        (N rows)."""
        in_flight = self.in_flight * self.gains
        return np.vstack([
            self._mean[:, 0:1] * self.velocity + self._mean[:, 1:1 + self.past] @ in_flight,
            self._active[:, 0:1] * self.velocity + self._active[:, 1:1 + self.past] @ in_flight])

    def _velocities(self, commands, free=None):
        """Mean (V, W) over every substep (..., N S, 2) and (V, W) when each command takes
        effect (..., N, 2) for ``commands`` (..., N, 2); ``free``: :meth:`_free` if already
        computed."""
        velocities = (self._free() if free is None else free) + \
            self._velocity_map @ (commands * self.gains)
        substeps = self.steps * self.substeps
        return velocities[..., :substeps, :], velocities[..., substeps:, :]

    def _poses(self, mean):
        """Poses after every substep for the mean velocities ``mean`` (..., N S, 2): complex
        positions x + i y and headings (each (..., N S)), and the midpoint data of eq. (1): the
        unit vector along each substep's midpoint heading and the substep's displacement."""
        h = self.h
        x0, y0, theta0 = self.pose
        turn = h * mean[..., 1]
        theta = theta0 + turn.cumsum(axis=-1)
        along = np.exp(1j * (theta - 0.5 * turn))
        displacement = h * mean[..., 0] * along
        position = complex(x0, y0) + displacement.cumsum(axis=-1)
        return position, theta, along, displacement

    def _cost(self, commands, jacobian):
        """The plan's cost for ``commands`` (..., N, 2) (position error at the samples against
        :attr:`_reference`, heading error at the held samples, command changes, excess over the
        band rows) and, with ``jacobian`` (one plan), the residuals (2N positions, then the H held
        headings) and their Jacobian (2N + H, 2M) with respect to the flat unknowns z, the
        gradient of the command-change term and the band rows' argument (5N)."""
        applied = commands * self.gains
        mean, active = self._velocities(commands, self._free_now)
        position, theta, along, displacement = self._poses(mean)
        ends = self._ends
        residual = position[..., ends] - self._reference
        frame, scale = self._frame, 1.0
        if frame is not None:
            # along and across the reference heading, the cross-track error weighted
            residual = residual * frame
            scale = self.cross_scale
        residuals = [residual.real, scale * residual.imag]
        held = self._held
        if held is not None:
            residuals.append(self.hold_weight * (theta[..., ends[held]] - self._hold[held]))
        residuals = np.concatenate(residuals, axis=-1)
        change = self._difference @ commands
        change[..., 0, :] -= self.last_issued
        # the band rows: gain u_k - v(when u_k acts), then the command changes, per channel
        excess_value = np.concatenate([np.swapaxes(applied - active, -1, -2),
                                       np.swapaxes(change, -1, -2)], axis=-2)
        batch = residuals.shape[:-1]
        excess_value = np.concatenate([
            excess_value.reshape(batch + (4 * self.steps,)),
            active[..., 0] - self._min_speed - self.high[0]], axis=-1)
        excess = np.maximum(np.abs(excess_value) - self._rows_band, 0.0)
        terms = np.concatenate([residuals, (change * self.smooth).reshape(batch + (-1,)),
                                self.acceleration_weight * excess], axis=-1)
        cost = (terms * terms).sum(-1)
        if not jacobian:
            return cost, None
        # d position_k / d mean velocity of substep i (i up to the end of sample k), eq. (1):
        # h e^(i heading_i) along V, i h (position_k - midpoint_i) along W; summed over the
        # substeps up to each sample's end, times the mean map
        h = self.h
        midpoint = position - 0.5 * displacement
        summed = (np.array([along, midpoint])[:, :, None] *
                  self._mean_z_complex).cumsum(axis=1)[:, ends]
        by_v = (h * self.gains[0]) * summed[0]
        by_w = (1j * h * self.gains[1]) * (position[ends][:, None] * self._mean_z_summed -
                                            summed[1])
        jac = np.concatenate([by_v, by_w], axis=1)
        if frame is not None:
            jac *= frame[:, None]
        jac = [jac.real, scale * jac.imag]
        if held is not None:
            by_heading = np.zeros((int(held.sum()), jac[0].shape[1]))
            by_heading[:, self.blocks:] = (self.hold_weight * h * self.gains[1]) * \
                self._mean_z_summed[held]
            jac.append(by_heading)
        jac = np.concatenate(jac)
        smooth_gradient = ((self._difference_z.T @ change) * self.smooth ** 2).T.ravel()
        return cost, (residuals, jac, smooth_gradient, excess_value)

    def _band_terms(self, excess_value, binding, sides):
        """The Hessian and gradient terms of the band rows that bind (``binding``, on the side
        ``sides``), or None when none does."""
        if not binding.any():
            return None
        weight = self.acceleration_weight ** 2
        band = self._rows_band
        rows = self._rows_map[binding]
        side = sides[binding]
        residual = side * excess_value[binding] - band[binding]
        return weight * (rows.T @ rows), weight * (rows.T @ (side * residual))

    def _normal_equations(self, linear):
        """The damping-free parts of :meth:`_step` for one linearisation (the same for every
        damping tried): J^T J plus the command-change term, its gradient, and the band rows
        binding at the linearisation point with their terms."""
        position, jac, smooth_gradient, excess_value = linear
        binding = np.abs(excess_value) > self._rows_band
        sides = np.sign(excess_value)
        return (jac.T @ jac + self._smooth_hessian, jac.T @ position + smooth_gradient,
                excess_value, binding, sides, self._band_terms(excess_value, binding, sides))

    def _step(self, flat, normal, damping):
        """The Gauss-Newton step of the linearised plan (``normal``: its
        :meth:`_normal_equations`): least squares of the position residuals and the command
        changes, the acceleration band as a penalty on the rows it binds and the speed box held
        by fixing the commands that leave it (active sets refined until they settle; the band is
        linear in the commands, so its rows are exact), with Levenberg-Marquardt ``damping``
        (eq. (1) is far from linear over a large turn)."""
        hessian0, gradient0, excess_value, binding, sides, band_terms = normal
        hessian0 = hessian0.copy()
        diagonal = hessian0.reshape(-1)[::hessian0.shape[0] + 1]
        diagonal *= 1.0 + damping
        diagonal += 1e-12
        band, band_map = self._rows_band, self._rows_map
        low, high = self._low_flat, self._high_flat
        # the side of the band a row binds on (from the step that crossed it)
        sides = sides.copy()
        fixed = np.zeros(flat.size, dtype=bool)
        step = np.zeros(flat.size)
        for _ in range(4):
            hessian, gradient = hessian0, gradient0
            if band_terms is not None:
                hessian = hessian + band_terms[0]
                gradient = gradient + band_terms[1]
            # fixed commands: their rows and columns replaced by the identity, the step = target
            if fixed.any():
                gradient = gradient + hessian[:, fixed] @ step[fixed]
                hessian = hessian.copy()
                hessian[fixed, :] = 0.0
                hessian[:, fixed] = 0.0
                hessian[fixed, fixed] = 1.0
                gradient[fixed] = -step[fixed]
            step = _solve_positive(hessian, -gradient)
            trial = flat + step
            leaving = ~fixed & ((trial < low) | (trial > high))
            new_excess = excess_value + band_map @ step
            new_binding = np.abs(new_excess) > band
            if not leaving.any() and (new_binding == binding).all():
                break
            crossed = new_binding & ~binding
            sides[crossed] = np.sign(new_excess[crossed])
            fixed |= leaving
            step[leaving] = np.minimum(np.maximum(trial[leaving], low[leaving]),
                                       high[leaving]) - flat[leaving]
            binding = new_binding | binding
            band_terms = self._band_terms(excess_value, binding, sides)
        return step

    def _refine(self, commands, damping):
        """``iterations`` Levenberg-Marquardt steps from ``commands`` (first held to the blocks:
        the block means): (commands, cost, damping)."""
        m, blocking = self.blocks, self._blocking
        low, high = self._low_flat, self._high_flat
        flat = np.minimum(np.maximum((self._block_mean @ commands).T.ravel(), low), high)
        commands = blocking @ flat.reshape(2, m).T
        cost, linear = self._cost(commands, True)
        normal = self._normal_equations(linear)
        for iteration in range(self.iterations):
            last = iteration == self.iterations - 1
            # a step that does not lower the cost is retried shorter
            for _ in range(3):
                step = self._step(flat, normal, damping)
                trial_flat = np.minimum(np.maximum(flat + step, low), high)
                trial = blocking @ trial_flat.reshape(2, m).T
                trial_cost, trial_linear = self._cost(trial, not last)
                if trial_cost < cost:
                    damping = max(damping / 3.0, 1e-4)
                    break
                damping = min(damping * 10.0, 1e4)
            else:
                break
            commands, cost, flat = trial, trial_cost, trial_flat
            if not last:
                normal = self._normal_equations(trial_linear)
        return commands, cost, damping

    def _turn_first(self, commands, ref_x, ref_y):
        """(turn [rad], ``commands`` delayed by a turn on the spot at half the W limit that
        faces the reference at the horizon's end; no turn while that lies within one period's
        travel at the speed limit, where its bearing means nothing)."""
        x, y, theta = self.pose
        dx, dy = ref_x[-1] - x, ref_y[-1] - y
        if math.hypot(dx, dy) < self.high[0] * self.period:
            return 0.0, commands
        turn = math.atan2(dy, dx) - theta
        turn = math.atan2(math.sin(turn), math.cos(turn))
        rate = 0.5 * self.high[1]
        steps = min(self.steps, int(math.ceil(abs(turn) / (rate * self.period))))
        seeded = np.vstack([np.zeros((steps, 2)), commands[:self.steps - steps]])
        if steps:
            seeded[:steps, 1] = turn / (steps * self.period)
        return turn, seeded

    # -- plan --------------------------------------------------------------------------------
    def _at_rest(self, commands):
        """Does the plan ``commands`` (N, 2) keep V within 1 % of the speed limit (either way)?"""
        return bool((np.abs(commands[:, 0]) < 0.01 * self.high[0]).all())

    def plan(self, ref_x, ref_y, ref_heading=None, alternative=None, ended=False, hold=None):
        """Plan against the reference positions of the next N samples (``ref_x``, ``ref_y``
        (N,), the k-th one period k after now; ``ref_heading`` their headings, for the
        cross-track weight), refined from the better of the shifted previous plan and
        ``alternative`` ((N, 2) commands); ``ended``: the reference has come to its end (a plan
        at rest there does not turn); ``hold`` (N,): the heading the nominal base should have at
        each sample (NaN: free), weighted ``hold_weight`` [m/rad] against the position error (the
        path's final heading where the reference has ended: the positions alone leave it free
        there); returns the first command (V, W). Afterwards
        :attr:`commands` (N, 2) is the plan and :attr:`poses` (N, 3) its nominal poses at the
        samples 1 .. N."""
        ref_x = np.asarray(ref_x, dtype=float)
        ref_y = np.asarray(ref_y, dtype=float)
        if ref_x.shape != (self.steps,) or ref_y.shape != (self.steps,):
            raise PreviewError('the preview needs %d reference positions, got %s and %s' % (
                self.steps, ref_x.shape, ref_y.shape))
        if not np.isfinite(ref_x + ref_y).all():
            raise PreviewError('the preview reference is not finite')
        self._reference = ref_x + 1j * ref_y
        self._held = None
        if hold is not None:
            hold = np.asarray(hold, dtype=float)
            if hold.shape != (self.steps,):
                raise PreviewError('the preview needs %d held headings, got %s' % (
                    self.steps, hold.shape))
            held = np.isfinite(hold)
            if held.any():
                # each held heading the turn nearest to the plan's own (unwrapped) heading
                theta0 = self.pose[2]
                self._hold = theta0 + np.angle(np.exp(1j * (np.where(held, hold, 0.0) - theta0)))
                self._held = held
        self._frame = None
        if ref_heading is not None and self.cross_scale != 1.0:
            # the error rotated into the frame of each sample's reference heading
            self._frame = np.exp(-1j * np.asarray(ref_heading, dtype=float))
        self._free_now = self._free()
        commands = self.commands
        starts = []
        if alternative is not None:
            # more warm starts: ``alternative`` (e.g. the reference's own velocities), the
            # better of the two refined
            alternative = np.minimum(np.maximum(
                np.asarray(alternative, dtype=float).reshape(self.steps, 2), self.low), self.high)
            costs, _ = self._cost(np.array([alternative, commands]), False)
            if costs[0] < costs[1]:
                commands = alternative
        starts.append(commands)
        if self._at_rest(commands):
            # a plan at rest has no gradient in W (a turn on the spot does not move the robot),
            # so alone it never starts the turn that a stop before a corner needs: refine a
            # turn on the spot towards the reference too (if it has moved off), keep the better
            turn, seeded = self._turn_first(
                alternative if alternative is not None else commands, ref_x, ref_y)
            if turn:
                starts.append(seeded)
        damping = self._damping
        best = None
        for start in starts:
            result = self._refine(start, damping)
            if best is None or result[1] < best[1]:
                best = result
        commands, cost, self._damping = best
        if ended and self._at_rest(commands) and \
                abs(self._reference[-1] - complex(*self.pose[:2])) < self.high[0] * self.period:
            # at rest at the path's end, a turn moves nothing: the positions leave W undetermined
            # and the command-change penalty would hold whatever W it had (a nominal base turning
            # on the spot for ever, as after a plan through a cusp)
            commands = commands.copy()
            commands[:, 1] = 0.0
        # the first command within the band around the base's velocity when it takes effect
        # (as the linear model predicts it), so the nominal base asks for no more than it can
        active = self._free_now[self.steps * self.substeps]
        commands[0] = np.minimum(np.maximum(commands[0] * self.gains, active - self.band),
                                 active + self.band) / self.gains
        if self._change_step is not None:
            commands[0] = np.minimum(np.maximum(commands[0], self.last_issued - self._change_step),
                                     self.last_issued + self._change_step)
        self.commands = commands
        self.cost = cost
        mean, _ = self._velocities(commands, self._free_now)
        position, theta, _, _ = self._poses(mean)
        ends = self._ends
        self.poses = np.array([position[ends].real, position[ends].imag, theta[ends]]).T
        return float(commands[0, 0]), float(commands[0, 1])

    def advance(self):
        """Move the nominal base one period on with the plan's first command, exactly as the
        simulator's rate-limited lag (:func:`robust_tracker.sim.simulator.lag_substeps`: inside
        the band the base may ramp for part of the period, which the plan's linear model does
        not foresee), and shift the plan (its last command held) as the next period's warm
        start."""
        first = self.commands[0].copy()
        issued = np.vstack([self.in_flight, first]) if self.past else first[None, :]
        # the j-th of them (oldest first) acts from delay - (past - j) T0 on
        starts = self._delay - self.period * np.arange(self.past, -1, -1)
        mean = np.empty((self.substeps, 2))
        velocity = np.empty(2)
        for channel in range(2):
            changes = list(zip(starts, issued[:, channel] * self.gains[channel]))
            velocity[channel], mean[:, channel] = lag_substeps(
                self.velocity[channel], changes, self.period, self.substeps, self._lag,
                self.acceleration[channel])
        position, theta, _, _ = self._poses(mean)
        self.pose = (float(position[-1].real), float(position[-1].imag), float(theta[-1]))
        self.velocity = velocity
        if self.past:
            self.in_flight = np.vstack([self.in_flight[1:], first])
        else:
            self._issued = first
        self.commands = np.vstack([self.commands[1:], self.commands[-1:]])
        self.poses = None
