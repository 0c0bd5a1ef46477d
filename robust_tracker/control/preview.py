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
* the speed limits bound the commands (box), the base's acceleration limit (a command further than
  gain x a_max x tau from the base's velocity when it takes effect makes the base ramp instead of
  lag) is a penalty, and a small penalty on the command change keeps the plan smooth.

It is a linear time-varying least-squares problem around the warm start (the previous plan,
shifted one period): ``iterations`` Gauss-Newton steps of the condensed problem per period, each
a 2N x 2N solve, the box enforced by projection. Pure numpy, no rclpy.

Reversing (V < 0) is a matter of the V bounds (``min_speed``) and nothing else in the model: the
kinematics and the velocity filter are signed. Today the tracker plans forward motion only.
"""
import math

import numpy as np

from ..sim.simulator import velocity_lag_response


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
    ``block`` [s] (move blocking: fewer unknowns for a long horizon).
    """

    def __init__(self, limits, period, horizon, substeps=5, smoothness=(0.05, 0.02),
                 iterations=2, min_speed=0.0, acceleration_weight=10.0, cross_weight=0.0,
                 fine=None, block=None):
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
        self.low = np.array([float(min_speed), -limits.max_angular_velocity])
        self.high = np.array([limits.max_linear_velocity, limits.max_angular_velocity])
        # the base ramps instead of lagging beyond gain x a_max x max(tau, T0) (as HinfTracker
        # limits its commands)
        band = np.array([limits.max_linear_acceleration, limits.max_angular_acceleration]) * \
            max(lag, self.period)
        self.band = band * self.gains
        self.smooth = np.sqrt(np.asarray(smoothness, dtype=float))
        self.acceleration_weight = float(acceleration_weight)
        # the position error across the reference's heading counts 1 + cross_weight times the
        # error along it (a corner is cut less, at the price of lagging more along the path)
        self.cross_scale = math.sqrt(1.0 + float(cross_weight))
        self._frame = None
        self._free_now = None
        # columns: [v now, c_-past .. c_-1, u_0 .. u_{N-1}]; rows: the mean velocity of each
        # substep, the velocity when each u_k takes effect, the velocity after one period
        ends = h * np.arange(1, n * s + 1)
        activations = self.period * np.arange(n) + delay
        columns = 1 + past + n
        mean = np.empty((n * s, columns))
        active = np.empty((n, columns))
        after = np.empty(columns)
        mean[:, 0] = lag * (np.exp(-(ends - h) / lag) - np.exp(-ends / lag)) / h if lag > 0 \
            else 0.0
        active[:, 0] = np.exp(-activations / lag) if lag > 0 else 0.0
        after[0] = math.exp(-self.period / lag) if lag > 0 else 0.0
        # the substep grid from 0 (velocity_lag_response averages since the previous sample)
        grid = np.concatenate(([0.0], ends))
        for j in range(columns - 1):
            issued = self.period * (j - past)
            start, stop = max(issued + delay, 0.0), max(issued + self.period + delay, 0.0)
            # the last planned command is held beyond the horizon
            times = np.array([start]) if j == columns - 2 else np.array([start, stop])
            values = np.array([1.0]) if j == columns - 2 else np.array([1.0, 0.0])
            if stop <= 0.0:
                mean[:, j + 1] = active[:, j + 1] = after[j + 1] = 0.0
                continue
            mean[:, j + 1] = velocity_lag_response(times, values, grid, lag)[1:]
            # just before u_k takes effect (its own step not yet)
            active[:, j + 1] = velocity_lag_response(times, values, activations - 1e-12, lag,
                                                     average=False)
            after[j + 1] = velocity_lag_response(times, values, np.array([self.period]), lag,
                                                 average=False)[0]
        self._mean, self._active, self._after = mean, active, after
        self._mean_u = mean[:, 1 + past:]
        self._active_u = active[:, 1 + past:]
        # a sample k (1..N) sees the substeps before its end
        self._ends = s * np.arange(1, n + 1) - 1
        self._mask = (np.arange(n * s)[None, :] <= self._ends[:, None]).astype(float)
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
        self._band_map = [self.gains[channel] * (np.eye(n) - self._active_u) @ blocking
                          for channel in range(2)]
        self._band_flat = np.concatenate([np.full(n, self.band[0]), np.full(n, self.band[1])])
        self._diagonal = np.diag_indices(2 * m)
        self._low_flat = np.repeat(self.low, m)
        self._high_flat = np.repeat(self.high, m)
        self.reset((0.0, 0.0, 0.0))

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

    @property
    def last_issued(self):
        """The last command the plan issued (the reference of the first command change)."""
        return self.in_flight[-1] if self.past else self._issued

    # -- model -------------------------------------------------------------------------------
    def _free(self):
        """The base's response to its velocity now and the commands in flight: mean (V, W) over
        every substep (N S, 2) and (V, W) when each planned command takes effect (N, 2)."""
        in_flight = self.in_flight * self.gains
        return (self._mean[:, 0:1] * self.velocity + self._mean[:, 1:1 + self.past] @ in_flight,
                self._active[:, 0:1] * self.velocity +
                self._active[:, 1:1 + self.past] @ in_flight)

    def _velocities(self, commands, free=None):
        """Mean (V, W) over every substep (N S, 2) and (V, W) when each command takes effect
        (N, 2) for ``commands`` (N, 2); ``free``: :meth:`_free` if already computed."""
        free_mean, free_active = free or self._free()
        applied = commands * self.gains
        return free_mean + self._mean_u @ applied, free_active + self._active_u @ applied

    def _poses(self, mean):
        """Poses after every substep (x, y, theta each (N S,)) and the midpoint data of eq. (1)."""
        h = self.h
        x0, y0, theta0 = self.pose
        turn = h * mean[:, 1]
        heading = theta0 + np.cumsum(turn) - 0.5 * turn
        dx = h * mean[:, 0] * np.cos(heading)
        dy = h * mean[:, 0] * np.sin(heading)
        x = x0 + np.cumsum(dx)
        y = y0 + np.cumsum(dy)
        return x, y, theta0 + np.cumsum(turn), heading, dx, dy

    def _cost(self, commands, ref_x, ref_y, jacobian):
        """The plan's cost (position error at the samples, command changes, acceleration
        band excess) and, with ``jacobian``, the position residuals (2N,) and their Jacobian
        (2N, 2M) with respect to the flat unknowns z, and the band excess (2N,)."""
        n = self.steps
        mean, active = self._velocities(commands, self._free_now)
        x, y, _, heading, dx, dy = self._poses(mean)
        ends = self._ends
        position = np.concatenate([x[ends] - ref_x, y[ends] - ref_y])
        frame = self._frame
        if frame is not None:
            cos, sin = frame
            position = np.concatenate([cos * position[:n] + sin * position[n:],
                                       self.cross_scale * (cos * position[n:] - sin * position[:n])])
        change = self._difference @ commands
        change[0] -= self.last_issued
        excess_value = (commands * self.gains - active).T.ravel()
        excess = np.maximum(np.abs(excess_value) - self._band_flat, 0.0)
        cost = (position @ position + ((change * self.smooth) ** 2).sum() +
                self.acceleration_weight ** 2 * (excess @ excess))
        if not jacobian:
            return cost, None
        h, mask = self.h, self._mask
        # d position_k / d mean velocity of substep i (i up to the end of sample k): eq. (1)
        xmid, ymid = x - 0.5 * dx, y - 0.5 * dy
        m = self.blocks
        jac = np.empty((2 * n, 2 * m))
        mv = self._mean_z * self.gains[0]
        mw = self._mean_z * self.gains[1]
        jac[:n, :m] = (mask * (h * np.cos(heading))) @ mv
        jac[n:, :m] = (mask * (h * np.sin(heading))) @ mv
        jac[:n, m:] = (mask * (-h * (y[ends][:, None] - ymid))) @ mw
        jac[n:, m:] = (mask * (h * (x[ends][:, None] - xmid))) @ mw
        if frame is not None:
            jac_x, jac_y = jac[:n].copy(), jac[n:].copy()
            jac[:n] = cos[:, None] * jac_x + sin[:, None] * jac_y
            jac[n:] = self.cross_scale * (cos[:, None] * jac_y - sin[:, None] * jac_x)
        smooth_gradient = np.concatenate([
            self.smooth[0] ** 2 * (self._difference_z.T @ change[:, 0]),
            self.smooth[1] ** 2 * (self._difference_z.T @ change[:, 1])])
        return cost, (position, jac, smooth_gradient, excess_value)

    def _step(self, flat, linear, damping):
        """The Gauss-Newton step of the linearised plan: least squares of the position
        residuals and the command changes, the acceleration band as a penalty on the rows it
        binds and the speed box held by fixing the commands that leave it (active sets refined
        until they settle; the band is linear in the commands, so its rows are exact), with
        Levenberg-Marquardt ``damping`` (eq. (1) is far from linear over a large turn)."""
        position, jac, smooth_gradient, excess_value = linear
        n, m = self.steps, self.blocks
        weight = self.acceleration_weight ** 2
        hessian0 = jac.T @ jac + self._smooth_hessian
        hessian0[self._diagonal] *= 1.0 + damping
        gradient0 = jac.T @ position + smooth_gradient
        band, maps = self._band_flat, self._band_map
        binding = np.abs(excess_value) > band
        # the side of the band a row binds on (from the step that crossed it)
        sides = np.sign(excess_value)
        fixed = np.zeros(2 * m, dtype=bool)
        target = np.zeros(2 * m)
        for _ in range(4):
            hessian, gradient = hessian0.copy(), gradient0.copy()
            for channel in range(2):
                rows = binding[channel * n:(channel + 1) * n]
                if rows.any():
                    band_rows = slice(channel * n, (channel + 1) * n)
                    unknowns = slice(channel * m, (channel + 1) * m)
                    a = maps[channel][rows]
                    side = sides[band_rows][rows]
                    residual = side * excess_value[band_rows][rows] - band[band_rows][rows]
                    hessian[unknowns, unknowns] += weight * (a.T @ a)
                    gradient[unknowns] += weight * (a.T @ (side * residual))
            # fixed commands: their rows and columns replaced by the identity, the step = target
            if fixed.any():
                gradient += hessian[:, fixed] @ target[fixed]
                hessian[fixed, :] = 0.0
                hessian[:, fixed] = 0.0
                hessian[fixed, fixed] = 1.0
                gradient[fixed] = -target[fixed]
            hessian[self._diagonal] += 1e-12
            step = np.linalg.solve(hessian, -gradient)
            trial = flat + step
            leaving = ~fixed & ((trial < self._low_flat) | (trial > self._high_flat))
            new_excess = excess_value + np.concatenate([maps[0] @ step[:m], maps[1] @ step[m:]])
            new_binding = np.abs(new_excess) > band
            if not leaving.any() and np.array_equal(new_binding, binding):
                break
            crossed = new_binding & ~binding
            sides[crossed] = np.sign(new_excess[crossed])
            fixed |= leaving
            target[leaving] = np.clip(trial[leaving], self._low_flat[leaving],
                                      self._high_flat[leaving]) - flat[leaving]
            binding = new_binding | binding
        return step

    def _refine(self, commands, ref_x, ref_y, damping):
        """``iterations`` Levenberg-Marquardt steps from ``commands`` (first held to the blocks:
        the block means): (commands, cost, damping)."""
        m, blocking = self.blocks, self._blocking
        flat = np.clip((self._block_mean @ commands).T.ravel(), self._low_flat, self._high_flat)
        commands = np.stack([blocking @ flat[:m], blocking @ flat[m:]], axis=1)
        cost, linear = self._cost(commands, ref_x, ref_y, True)
        for iteration in range(self.iterations):
            last = iteration == self.iterations - 1
            # a step that does not lower the cost is retried shorter
            for _ in range(3):
                step = self._step(flat, linear, damping)
                trial_flat = np.clip(flat + step, self._low_flat, self._high_flat)
                trial = np.stack([blocking @ trial_flat[:m], blocking @ trial_flat[m:]], axis=1)
                trial_cost, trial_linear = self._cost(trial, ref_x, ref_y, not last)
                if trial_cost < cost:
                    damping = max(damping / 3.0, 1e-4)
                    break
                damping = min(damping * 10.0, 1e4)
            else:
                break
            commands, cost, linear, flat = trial, trial_cost, trial_linear, trial_flat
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
    def plan(self, ref_x, ref_y, ref_heading=None, alternative=None):
        """Plan against the reference positions of the next N samples (``ref_x``, ``ref_y``
        (N,), the k-th one period k after now; ``ref_heading`` their headings, for the
        cross-track weight), refined from the better of the shifted previous plan and
        ``alternative`` ((N, 2) commands); returns the first command (V, W). Afterwards
        :attr:`commands` (N, 2) is the plan and :attr:`poses` (N, 3) its nominal poses at the
        samples 1 .. N."""
        ref_x = np.asarray(ref_x, dtype=float)
        self._frame = None
        if ref_heading is not None and self.cross_scale != 1.0:
            ref_heading = np.asarray(ref_heading, dtype=float)
            self._frame = (np.cos(ref_heading), np.sin(ref_heading))
        ref_y = np.asarray(ref_y, dtype=float)
        if ref_x.shape != (self.steps,) or ref_y.shape != (self.steps,):
            raise PreviewError('the preview needs %d reference positions, got %s and %s' % (
                self.steps, ref_x.shape, ref_y.shape))
        if not np.all(np.isfinite(ref_x + ref_y)):
            raise PreviewError('the preview reference is not finite')
        self._free_now = self._free()
        commands = self.commands
        starts = []
        if alternative is not None:
            # more warm starts: ``alternative`` (e.g. the reference's own velocities), the
            # better of the two refined
            alternative = np.clip(np.asarray(alternative, dtype=float).reshape(self.steps, 2),
                                  self.low, self.high)
            if self._cost(alternative, ref_x, ref_y, False)[0] < \
                    self._cost(commands, ref_x, ref_y, False)[0]:
                commands = alternative
        starts.append(commands)
        if np.all(commands[:, 0] < 0.01 * self.high[0]):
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
            result = self._refine(start, ref_x, ref_y, damping)
            if best is None or result[1] < best[1]:
                best = result
        commands, cost, self._damping = best
        # the first command within the band around the base's velocity when it takes effect
        # (exact: the commands in flight were held to it too), so the nominal base never ramps
        # and stays the linear model's
        _, active = self._velocities(commands)
        commands[0] = np.clip(commands[0] * self.gains, active[0] - self.band,
                              active[0] + self.band) / self.gains
        self.commands = commands
        self.cost = cost
        mean, _ = self._velocities(commands)
        x, y, theta, _, _, _ = self._poses(mean)
        ends = self._ends
        self.poses = np.stack([x[ends], y[ends], theta[ends]], axis=1)
        return float(commands[0, 0]), float(commands[0, 1])

    def advance(self):
        """Move the nominal base one period on with the plan's first command, and shift the plan
        (its last command held) as the next period's warm start."""
        first = self.commands[0].copy()
        mean, _ = self._velocities(self.commands)
        x, y, theta, _, _, _ = self._poses(mean[:self.substeps])
        applied = self.commands * self.gains
        self.velocity = (self._after[0] * self.velocity +
                         self._after[1:1 + self.past] @ (self.in_flight * self.gains) +
                         self._after[1 + self.past:] @ applied)
        self.pose = (float(x[-1]), float(y[-1]), float(theta[-1]))
        if self.past:
            self.in_flight = np.vstack([self.in_flight[1:], first])
        else:
            self._issued = first
        self.commands = np.vstack([self.commands[1:], self.commands[-1:]])
        self.poses = None
