"""Linearised unicycle model and its uncertainty family (paper §2).

All functions are plain numpy: the kinematic model of eq. (1), its Jacobians at an operating
point (eq. 3), the controllability matrix (eqs. 4-6), the one-parameter family of eqs. (10), (22)
and (23), and the multiplicative-uncertainty bound of eq. (32).
"""
import math

import numpy as np


def unicycle_derivative(state, inputs):
    """Right-hand side of eq. (1): d/dt [x, y, theta] for inputs [V, W]."""
    _, _, theta = state
    linear, angular = inputs
    return np.array([linear * np.cos(theta), linear * np.sin(theta), angular])


def linearize(linear_velocity, heading):
    """Jacobians A = df/dx and B = df/du of eq. (1) at (V, theta), eq. (3).

    ``heading`` in rad. Returns (A, B) with C = I3 and D = 0 as in eq. (8).
    """
    sin_h, cos_h = np.sin(heading), np.cos(heading)
    a_matrix = np.array([[0.0, 0.0, -linear_velocity * sin_h],
                         [0.0, 0.0, linear_velocity * cos_h],
                         [0.0, 0.0, 0.0]])
    b_matrix = np.array([[cos_h, 0.0],
                         [sin_h, 0.0],
                         [0.0, 1.0]])
    return a_matrix, b_matrix


def controllability_matrix(a_matrix, b_matrix):
    """[B, AB, A^2 B, ...], the controllability matrix of eq. (4) (written out in eq. (5))."""
    blocks = [b_matrix]
    for _ in range(a_matrix.shape[0] - 1):
        blocks.append(a_matrix @ blocks[-1])
    return np.hstack(blocks)


class UncertaintyFamily:
    """The family G(lambda) = {A + lambda A1, B + lambda B1, C + lambda C1, D}, lambda in [-1, 1].

    Eq. (22): one uncertain parameter, the linear velocity V0 +/- dV. A1 is the change of A per
    unit lambda (eq. 23: dV times dA/dV); B1 and C1 are the small perturbations eq. (23) adds so
    that every member is controllable and observable.
    """

    def __init__(self, linear_velocity, heading, velocity_spread, b1, c1,
                 actuator_time_constant=0.0, command_delay=0.0, pade_order=1):
        self.linear_velocity = float(linear_velocity)
        self.heading = float(heading)
        self.velocity_spread = float(velocity_spread)
        self.a, self.b = linearize(linear_velocity, heading)
        self.c = np.eye(3)
        self.d = np.zeros((3, 2))
        self.a1 = linearize(velocity_spread, heading)[0]
        self.b1 = np.asarray(b1, dtype=float)
        self.c1 = np.asarray(c1, dtype=float)
        self.actuator_time_constant = float(actuator_time_constant)
        if not self.actuator_time_constant >= 0.0:
            raise ValueError('actuator_time_constant must be >= 0 s, got %r'
                             % (actuator_time_constant,))
        self.command_delay = float(command_delay)
        self.pade_order = int(pade_order)
        if not self.command_delay >= 0.0:
            raise ValueError('command_delay must be >= 0 s, got %r' % (command_delay,))
        self.kinematics = (self.a, self.b, self.c, self.d)
        self.a, self.b, self.c, self.d = self.member(0.0)

    @property
    def kinematic_states(self):
        """Number of states of eq. (1)'s linearisation (x, y, theta): 3."""
        return 3

    def member(self, lam):
        """(A, B, C, D) of the family member for ``lam`` in [-1, 1], eq. (22).

        With an actuator time constant the member is the kinematic member of eq. (22) behind the
        first-order velocity lag 1/(tau s + 1) on V and W (:func:`with_actuator_lag`).
        """
        return self.varied_member(lam, self.actuator_time_constant, self.command_delay)

    def varied_member(self, lam, time_constant, delay, gains=(1.0, 1.0), pade_order=None):
        """The member ``lam`` behind the velocity lag 1/(tau s + 1) (tau = ``time_constant``,
        none for 0), the input gains diag(k_V, k_W) and a pure command delay (Pade of
        ``pade_order``, default the family's; none for 0) on V and W: the plant family of the
        design's own robust-stability check."""
        a, b, c, d = self.kinematics
        system = (a + lam * self.a1, (b + lam * self.b1) @ np.diag(gains), c + lam * self.c1,
                  d.copy())
        if time_constant > 0.0:
            system = with_actuator_lag(system, time_constant)
        if delay > 0.0:
            system = with_input_delay(system, delay, pade_order or self.pade_order)
        return system

    def velocity(self, lam):
        """The linear velocity [m/s] the member ``lam`` stands for: V0 + lam dV."""
        return self.linear_velocity + lam * self.velocity_spread


def with_actuator_lag(system, time_constant):
    """(A, B, C, D) of ``system`` in series behind 1/(tau s + 1) on each input.

    States [system states | lagged inputs]: the base's velocity loop as a first-order lag
    (the simulator's and robot YAML's ``velocity_time_constant``) between the commanded and the
    actual (V, W) of eq. (1). Only for D = 0 (the unicycle's eq. (8)).
    """
    a, b, c, d = (np.asarray(m, dtype=float) for m in system)
    if not time_constant > 0.0:
        raise ValueError('actuator time constant must be > 0 s, got %r' % (time_constant,))
    if np.any(d != 0.0):
        raise ValueError('with_actuator_lag needs D = 0')
    n, m = b.shape
    a_aug = np.block([[a, b], [np.zeros((m, n)), -np.eye(m) / time_constant]])
    b_aug = np.vstack([np.zeros((n, m)), np.eye(m) / time_constant])
    c_aug = np.hstack([c, np.zeros((c.shape[0], m))])
    return a_aug, b_aug, c_aug, d.copy()


def pade_delay(delay, order):
    """(A, B, C, D) of the Pade approximant of order ``order`` of e^(-delay s) (one channel):
    numerator and denominator sum_k (2n-k)! n! / ((2n)! k! (n-k)!) (-+ delay s)^k."""
    n = int(order)
    coefficients = [math.factorial(2 * n - k) * math.factorial(n) /
                    (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k)) *
                    delay ** k for k in range(n + 1)]
    numerator = np.array([c * (-1) ** k for k, c in enumerate(coefficients)])   # ascending powers
    denominator = np.array(coefficients)
    numerator, denominator = numerator / denominator[-1], denominator / denominator[-1]
    feedthrough = numerator[-1]
    remainder = numerator[:-1] - feedthrough * denominator[:-1]
    # controllable canonical form of remainder(s) / denominator(s)
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = -denominator[:-1]
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    c = remainder.reshape(1, n)
    return a, b, c, np.array([[feedthrough]])


def with_input_delay(system, delay, order):
    """(A, B, C, D) of ``system`` behind the same Pade delay (:func:`pade_delay`) on each input.
    States [system states | delay states]. Only for D = 0."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in system)
    if np.any(d != 0.0):
        raise ValueError('with_input_delay needs D = 0')
    da, db, dc, dd = pade_delay(delay, order)
    m = b.shape[1]
    a_d, b_d = np.kron(np.eye(m), da), np.kron(np.eye(m), db)
    c_d, d_d = np.kron(np.eye(m), dc), np.kron(np.eye(m), dd)
    n, k = a.shape[0], a_d.shape[0]
    a_all = np.block([[a, b @ c_d], [np.zeros((k, n)), a_d]])
    b_all = np.vstack([b @ d_d, b_d])
    c_all = np.hstack([c, np.zeros((c.shape[0], k))])
    return a_all, b_all, c_all, d.copy()


def frequency_response(a_matrix, b_matrix, c_matrix, d_matrix, omega, discrete_dt=None):
    """C (sI - A)^-1 B + D at s = j omega (or z = exp(j omega dt) when ``discrete_dt`` is set).

    ``omega`` may be a scalar (returns a p x m matrix) or an array (returns N x p x m).
    """
    omega = np.asarray(omega, dtype=float)
    s = np.exp(1j * omega * discrete_dt) if discrete_dt else 1j * omega
    n = a_matrix.shape[0]
    resolvent = s[..., None, None] * np.eye(n) - a_matrix
    return c_matrix @ np.linalg.solve(resolvent, np.broadcast_to(
        b_matrix, resolvent.shape[:-2] + b_matrix.shape)) + d_matrix


def max_singular_value(matrix):
    """Largest singular value sigma-bar of a (complex) matrix."""
    return float(np.linalg.svd(matrix, compute_uv=False)[0])


def multiplicative_bound(family, omegas, lambdas):
    """L_m(omega) = max over lambda of sigma-bar(A_a) / sigma-bar(G11), eqs. (24), (26), (32).

    A_a(j omega) = G(lambda, j omega) - G11(j omega) is the additive perturbation of a family
    member; its ratio to the nominal gain bounds the multiplicative perturbation (eq. 31).
    Returns an array over ``omegas`` [rad/s].
    """
    g11 = frequency_response(*family.member(0.0), omegas)
    gain = np.linalg.svd(g11, compute_uv=False)[:, 0]
    bound = np.zeros(len(omegas))
    for lam in lambdas:
        if lam != 0.0:
            additive = frequency_response(*family.member(lam), omegas) - g11
            bound = np.maximum(bound, np.linalg.svd(additive, compute_uv=False)[:, 0])
    return bound / gain
