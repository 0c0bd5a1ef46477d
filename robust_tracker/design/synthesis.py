"""Offline mixed-sensitivity H-infinity design of the tracking controller (paper §2-5).

Pipeline, each step citing the paper:

1. linearise eq. (1) at the operating point (eq. 3) and build the family of eqs. (10), (22)-(23);
2. compute the multiplicative bound L_m(omega) of eq. (32) and check the chosen L_m(s) weight
   against it, offering a fitted weight that does bound the family;
3. build the generalised plant of eqs. (43)-(44) with the rho u channel (eq. 49) and the extra
   exogenous inputs of eq. (53), and check assumptions 1-4 of §5;
4. synthesise with ``control.hinfsyn`` (SLICOT SB10AD) in a child process with a time limit, and
   verify ||[H S; L_m T]||_inf (eq. 38) from the closed loop itself;
5. Hankel singular values (SLICOT AB09AD, square-root method) and balanced truncation to K_r(s),
   with the frequency-response error against its bound; zero-order-hold discretisation K_rd;
6. check the discrete loop for every lambda on a grid over [-1, 1] and refuse to write a
   controller that fails it;
7. write the ROS 2 parameter file ``config/controller.yaml`` atomically and deterministically
   (:mod:`.output`).

Run as ``design_controller`` or ``python -m robust_tracker.design`` (:mod:`.cli`).
"""
import itertools
import math
import multiprocessing
import os
import time
from dataclasses import dataclass, field

import control
import numpy as np

from ..config import ConfigError, config_path, load_yaml, require, require_list, require_section
from .loop import spectral_radius, zoh_discretize
from .model import (UncertaintyFamily, controllability_matrix, frequency_response,
                    multiplicative_bound)

PAPER_HANKEL_SINGULAR_VALUES = (4.7136, 3.0157, 0.4951, 0.1554, 0.0891, 0.0173, 0.0075, 0.0053,
                                0.0011)
N_OUTPUTS = 3   # e = [ex, ey, etheta]
N_INPUTS = 2    # u = [V, W]


class DesignError(RuntimeError):
    """The design cannot produce a controller; the message is one sentence saying why."""


# ---------------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------------

@dataclass
class DesignConfig:
    """Everything ``config/design.yaml`` specifies, validated (SI units, angles in rad)."""

    linear_velocity: float
    heading: float
    velocity_spread: float
    b1: np.ndarray
    c1_diagonal: float
    h_gains: list
    h_time_constants: list
    lm_numerator: list
    lm_denominator: list
    control_weight: float
    extra_input_gain: float
    omega_min: float
    omega_max: float
    omega_points: int
    time_limit: float
    order: int
    sample_time: float
    lambda_points: int
    source: str = '<dict>'
    # First-order velocity lag 1/(tau s + 1) on V and W added to G11 [s]; 0 = the paper's
    # pure-kinematics design (optional key design.actuator_time_constant).
    actuator_time_constant: float = 0.0
    # H(s) per error channel as (n1 s + n0) / (d1 s + d0): eq. (45)'s gain / (tau s + 1) is
    # n = (0, gain), d = (tau, 1); the 'bandwidth' form (s / M + wb) / (s + wb A) of
    # weights.performance gives the weight a near-integral low-frequency gain 1 / A.
    # Pure command delay on V and W added to G11 (Pade of pade_order) [s]; 0 = none
    # (optional keys design.command_delay, design.pade_order).
    command_delay: float = 0.0
    pade_order: int = 1
    h_numerators: list = None
    h_denominators: list = None
    # The plant family the sampled loop must be stable over before a controller is written
    # (optional section plant_family): lag, delay, gain ranges and grid points.
    plant_family: dict = None
    # The robot file the design was made for (design_controller --robot): a RobotModel, or None
    # for a design YAML alone.
    robot: object = None

    def __post_init__(self):
        if self.h_numerators is None:
            self.h_numerators = [[0.0, g] for g in self.h_gains]
            self.h_denominators = [[t, 1.0] for t in self.h_time_constants]

    @property
    def omegas(self):
        """Logarithmic frequency grid [rad/s]."""
        return np.logspace(math.log10(self.omega_min), math.log10(self.omega_max),
                           self.omega_points)


def load_design_config(path=None):
    """Read and validate ``design.yaml``; raises :class:`ConfigError` with one clear reason."""
    path = path or config_path('design.yaml')
    d = require_section(load_yaml(path), 'design', path)
    b1 = d.get('uncertainty', {}).get('b1') if isinstance(d.get('uncertainty'), dict) else None
    if b1 is None:
        raise ConfigError("%s: missing key 'uncertainty.b1'" % path)
    try:
        b1 = np.array(b1, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError('%s: uncertainty.b1 must be a 3x2 matrix of numbers' % path) from None
    if b1.shape != (3, 2) or not np.all(np.isfinite(b1)):
        raise ConfigError('%s: uncertainty.b1 must be a finite 3x2 matrix, got shape %s'
                          % (path, b1.shape))
    config = DesignConfig(
        linear_velocity=require(d, 'operating_point.linear_velocity', path, positive=True),
        heading=math.radians(require(d, 'operating_point.heading_deg', path,
                                     minimum=-180.0, maximum=180.0)),
        velocity_spread=require(d, 'uncertainty.velocity_spread', path, minimum=0.0),
        b1=b1,
        c1_diagonal=require(d, 'uncertainty.c1_diagonal', path),
        h_gains=require_list(d, 'weights.performance.gains', path, length=3),
        h_time_constants=require_list(d, 'weights.performance.time_constants', path, length=3),
        lm_numerator=require_list(d, 'weights.robustness.numerator', path, length=2),
        lm_denominator=require_list(d, 'weights.robustness.denominator', path, length=2),
        control_weight=require(d, 'weights.control_weight', path, minimum=0.0),
        extra_input_gain=require(d, 'weights.extra_input_gain', path, minimum=0.0),
        omega_min=require(d, 'frequency_grid.min', path, positive=True),
        omega_max=require(d, 'frequency_grid.max', path, positive=True),
        omega_points=require(d, 'frequency_grid.points', path, kind=int, minimum=10,
                             maximum=100000),
        time_limit=require(d, 'synthesis.time_limit', path, positive=True),
        order=require(d, 'reduction.order', path, kind=int, minimum=1),
        sample_time=require(d, 'discretization.sample_time', path, positive=True),
        lambda_points=require(d, 'robust_stability.lambda_points', path, kind=int, minimum=3,
                              maximum=100001),
        source=path)
    if 'actuator_time_constant' in d:
        config.actuator_time_constant = require(d, 'actuator_time_constant', path, minimum=0.0)
    if 'command_delay' in d:
        config.command_delay = require(d, 'command_delay', path, minimum=0.0, maximum=1.0)
        config.pade_order = require(d, 'pade_order', path, kind=int, minimum=1, maximum=10)
    form = d['weights']['performance'].get('form', 'first_order')
    if form == 'bandwidth':
        # (s / M + wb) / (s + wb A) on the channels listed; the others keep gain / (tau s + 1)
        bandwidth = require_list(d, 'weights.performance.bandwidth', path, length=3)
        peak = require_list(d, 'weights.performance.peak', path, length=3)
        low = require_list(d, 'weights.performance.low_frequency', path, length=3)
        for i in range(3):
            if bandwidth[i] > 0.0:
                if not (peak[i] > 0.0 and low[i] > 0.0):
                    raise ConfigError('%s: weights.performance peak and low_frequency must be > 0 '
                                      'where bandwidth > 0' % path)
                config.h_numerators[i] = [1.0 / peak[i], bandwidth[i]]
                config.h_denominators[i] = [1.0, bandwidth[i] * low[i]]
    elif form != 'first_order':
        raise ConfigError("%s: weights.performance.form must be 'first_order' or 'bandwidth', "
                          "got %r" % (path, form))
    if 'plant_family' in d:
        config.plant_family = _load_plant_family(d, path)
    if config.velocity_spread >= config.linear_velocity:
        raise ConfigError('%s: uncertainty.velocity_spread (%g m/s) must be smaller than the '
                          'operating linear_velocity (%g m/s): the family must not reach V = 0, '
                          'where eq. (6) loses rank' % (path, config.velocity_spread,
                                                         config.linear_velocity))
    if any(g <= 0 for g in config.h_gains) or any(t <= 0 for t in config.h_time_constants):
        raise ConfigError('%s: weights.performance gains and time_constants must be > 0' % path)
    if config.lm_denominator[0] <= 0 or config.lm_denominator[1] <= 0:
        raise ConfigError('%s: weights.robustness.denominator must have positive coefficients '
                          '(a stable weight)' % path)
    if config.omega_max <= config.omega_min:
        raise ConfigError('%s: frequency_grid.max must exceed frequency_grid.min' % path)
    return config


def _load_plant_family(d, path):
    """``design.plant_family``: the ranges [low, high] the sampled loop must be stable over."""
    family = {}
    for key, minimum in (('velocity', 1e-6), ('velocity_time_constant', 0.0), ('command_delay', 0.0),
                         ('linear_gain', 1e-6), ('angular_gain', 1e-6)):
        values = require_list(d, 'plant_family.' + key, path, length=2)
        if not (minimum <= values[0] <= values[1]):
            raise ConfigError('%s: plant_family.%s must be [low, high] with %g <= low <= high, '
                              'got %r' % (path, key, minimum, values))
        family[key] = values
    family['points'] = require(d, 'plant_family.points', path, kind=int, minimum=2, maximum=21)
    family['pade_order'] = require(d, 'plant_family.pade_order', path, kind=int, minimum=1,
                                   maximum=10)
    return family


# ---------------------------------------------------------------------------------------------
# Weights and the generalised plant
# ---------------------------------------------------------------------------------------------

def lm_weight_magnitude(numerator, denominator, omegas):
    """|L_m(j omega)| of the first-order weight (n1 s + n0) / (d1 s + d0), eq. (46)."""
    s = 1j * np.asarray(omegas)
    return np.abs((numerator[0] * s + numerator[1]) / (denominator[0] * s + denominator[1]))


def fit_lm_weight(omegas, bound, denominator, margin=1.02):
    """A weight (n1 s + n0) / (d1 s + d0) with the given denominator that bounds ``bound``.

    |n1 j w + n0|^2 >= l(w)^2 |d1 j w + d0|^2 is linear in (n1^2, n0^2): n0 takes the bound at the
    lowest frequency, n1 the smallest value that satisfies the inequality on the whole grid; both
    are then scaled by ``margin``.
    """
    omegas = np.asarray(omegas)
    target = bound ** 2 * (denominator[0] ** 2 * omegas ** 2 + denominator[1] ** 2)
    n0_sq = target[0]
    n1_sq = max(0.0, float(np.max((target - n0_sq) / omegas ** 2)))
    return [margin * math.sqrt(n1_sq), margin * math.sqrt(n0_sq)]


@dataclass
class GeneralizedPlant:
    """State-space data of P(s), eqs. (43)-(44) and (47), with the scaled control input.

    States: [plant x, y, theta (3) | H filter states (3) | L_m filter states (3)].
    Exogenous inputs v: the reference r (3) and the extra inputs of eq. (53) (0 or 2).
    Objective z = [H e (3); L_m G11 u (3); u' (2)], u' = rho u so that D12 = [0; 0; I] (eq. 49).
    Measured y = e = r + G11 u, D21 = [I3, 0] (eq. 50). Positive feedback u = K y (hinfsyn's
    convention), so the physical controller is -K / rho.
    """

    a: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    d11: np.ndarray
    d12: np.ndarray
    d21: np.ndarray
    d22: np.ndarray
    control_weight: float

    @property
    def n(self):
        return self.a.shape[0]

    def as_statespace(self):
        """The whole plant as one ``control.StateSpace`` with inputs [v, u'], outputs [z, y]."""
        return control.ss(self.a, np.hstack([self.b1, self.b2]),
                          np.vstack([self.c1, self.c2]),
                          np.block([[self.d11, self.d12], [self.d21, self.d22]]))


def build_generalized_plant(config, family):
    """P(s) of eqs. (43)-(44) for G11 = {A, B, I, 0}, H of eq. (45), L_m of eq. (46).

    With ``config.actuator_time_constant`` > 0, G11 is the unicycle behind the velocity lag
    1/(tau s + 1) on V and W (``model.with_actuator_lag``): G11 = {A, B, C, 0} with two more
    states, C = [I3, 0]; the extra inputs of eq. (53) still enter the kinematic y, theta states.
    """
    a_g, b_g, c_g = family.a, family.b, family.c
    n_g = a_g.shape[0]
    eye3, zero3 = np.eye(3), np.zeros((3, 3))
    zg3 = np.zeros((n_g, 3))
    # H_i(s) = (n1 s + n0) / (d1 s + d0) = n1/d1 + (n0 - n1 d0 / d1) / (d1 s + d0)
    h_pole = np.array([den[1] / den[0] for den in config.h_denominators])
    h_feedthrough = np.array([num[0] / den[0] for num, den in
                              zip(config.h_numerators, config.h_denominators)])
    h_out = np.array([(num[1] - num[0] * den[1] / den[0]) / den[0] for num, den in
                      zip(config.h_numerators, config.h_denominators)])
    n1, n0 = config.lm_numerator
    d1, d0 = config.lm_denominator
    lm_pole = d0 / d1
    lm_feedthrough = n1 / d1
    lm_out = n0 / d1 - lm_feedthrough * lm_pole
    a = np.block([[a_g, zg3, zg3],
                  [c_g, -np.diag(h_pole), zero3],
                  [c_g, zero3, -lm_pole * eye3]])
    n_extra = 2 if config.extra_input_gain > 0 else 0
    extra = np.zeros((n_g, 2))
    extra[:3] = config.extra_input_gain * np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    b1 = np.block([[np.zeros((n_g, 3)), extra[:, :n_extra]],
                   [eye3, np.zeros((3, n_extra))],
                   [zero3, np.zeros((3, n_extra))]])
    rho = config.control_weight
    input_scale = 1.0 / rho if rho > 0 else 1.0
    b2 = np.vstack([b_g * input_scale, np.zeros((6, 2))])
    c1 = np.block([[np.diag(h_feedthrough) @ c_g, np.diag(h_out), zero3],
                   [lm_feedthrough * c_g, zero3, lm_out * eye3],
                   [np.zeros((2, n_g + 6))]])
    d12 = np.vstack([np.zeros((6, 2)), np.eye(2) if rho > 0 else np.zeros((2, 2))])
    c2 = np.hstack([c_g, zero3, zero3])
    d21 = np.hstack([eye3, np.zeros((3, n_extra))])
    d11 = np.zeros((8, 3 + n_extra))
    d11[:3, :3] = np.diag(h_feedthrough)
    return GeneralizedPlant(a=a, b1=b1, b2=b2, c1=c1, c2=c2,
                            d11=d11, d12=d12, d21=d21,
                            d22=np.zeros((3, 2)), control_weight=rho)


# ---------------------------------------------------------------------------------------------
# Assumptions of §5
# ---------------------------------------------------------------------------------------------

def _rank(matrix, rel_tol=1e-10):
    singular = np.linalg.svd(matrix, compute_uv=False)
    if singular.size == 0 or singular[0] == 0:
        return 0
    return int(np.sum(singular > rel_tol * singular[0]))


def _distinct_eigenvalues(a_matrix, tolerance=1e-6):
    """Eigenvalues of A grouped into clusters closer than ``tolerance``: (mean, multiplicity)."""
    remaining = list(np.linalg.eigvals(a_matrix))
    distinct = []
    while remaining:
        cluster = [v for v in remaining if abs(v - remaining[0]) < tolerance]
        remaining = [v for v in remaining if abs(v - remaining[0]) >= tolerance]
        distinct.append((complex(np.mean(cluster)), len(cluster)))
    return distinct


def pbh_modes(a_matrix, other, controllability=True):
    """Split the eigenvalues of A into (reachable, unreachable) lists by the PBH rank test.

    For controllability ``other`` is B and the test is rank [A - lambda I, B]; for observability
    it is C and rank [A - lambda I; C]. A repeated eigenvalue contributes as many unreachable
    copies as the rank falls short of n.
    """
    n = a_matrix.shape[0]
    reached, missed = [], []
    for value, multiplicity in _distinct_eigenvalues(a_matrix):
        shifted = a_matrix - value * np.eye(n)
        test = np.hstack([shifted, other]) if controllability else np.vstack([shifted, other])
        deficiency = min(multiplicity, n - _rank(test, rel_tol=1e-8))
        missed += [value] * deficiency
        reached += [value] * (multiplicity - deficiency)
    return reached, missed


def _real_list(values):
    return sorted(float(np.real(v)) for v in values)


@dataclass
class AssumptionReport:
    """Assumptions 1-4 of §5: which hold, one sentence for each that fails, and condition 1."""

    holds: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    controllable_modes: list = field(default_factory=list)
    uncontrollable_modes: list = field(default_factory=list)
    observable_modes: list = field(default_factory=list)
    unobservable_modes: list = field(default_factory=list)

    @property
    def ok(self):
        return not self.failures


def check_assumptions(plant, omegas):
    """Test assumptions 1-4 of §5 on the generalised plant (eq. 47) over ``omegas`` and omega=0."""
    report = AssumptionReport()
    n, m, q = plant.n, plant.b2.shape[1], plant.c2.shape[0]
    # Assumption 1: (A, B2) stabilisable, (A, C2) detectable (condition 1 lists the modes).
    ctrl, unctrl = pbh_modes(plant.a, plant.b2, controllability=True)
    obs, unobs = pbh_modes(plant.a, plant.c2, controllability=False)
    report.controllable_modes, report.uncontrollable_modes = _real_list(ctrl), _real_list(unctrl)
    report.observable_modes, report.unobservable_modes = _real_list(obs), _real_list(unobs)
    bad_c = [v for v in unctrl if np.real(v) >= -1e-9]
    bad_o = [v for v in unobs if np.real(v) >= -1e-9]
    report.holds[1] = not bad_c and not bad_o
    if bad_c:
        report.failures.append('assumption 1 fails: (A, B2) is not stabilisable, the mode at %s '
                               'cannot be moved by u' % _format_mode(bad_c[0]))
    elif bad_o:
        report.failures.append('assumption 1 fails: (A, C2) is not detectable, the mode at %s is '
                               'invisible in y' % _format_mode(bad_o[0]))
    # Assumption 2: D12 full column rank, D21 full row rank (normalised to eq. (48)).
    rank12, rank21 = _rank(plant.d12), _rank(plant.d21)
    report.holds[2] = rank12 == m and rank21 == q
    if rank12 < m:
        report.failures.append(
            'assumption 2 fails: D12 has rank %d < %d because control_weight (rho) is 0, so the '
            'control effort is not weighted in z (eq. 49) and the H-infinity problem is singular '
            '(SB10AD would not return); set control_weight > 0' % (rank12, m))
    if rank21 < q:
        report.failures.append('assumption 2 fails: D21 has rank %d < %d, some measurement is '
                               'noise-free (eq. 50 needs D21 = I)' % (rank21, q))
    grid = np.concatenate([[0.0], np.asarray(omegas)])
    # Assumption 3: no invariant zero of (A, B2, C1, D12) on the imaginary axis.
    bad3 = _first_rank_drop(plant.a, plant.b2, plant.c1, plant.d12, grid, n + m)
    report.holds[3] = bad3 is None and rank12 == m
    if bad3 is not None and rank12 == m:
        report.failures.append('assumption 3 fails at omega = %g rad/s: rank [A - jwI, B2; C1, '
                               'D12] = %d < %d, the objective z does not see every control '
                               'direction there' % (bad3[0], bad3[1], n + m))
    # Assumption 4: no invariant zero of (A, B1, C2, D21) on the imaginary axis.
    bad4 = _first_rank_drop(plant.a, plant.b1, plant.c2, plant.d21, grid, n + q)
    report.holds[4] = bad4 is None
    if bad4 is not None:
        report.failures.append(
            'assumption 4 fails at omega = %g rad/s: rank [A - jwI, B1; C2, D21] = %d < %d, the '
            "plant's integrators are not excited by any exogenous input; add the extra inputs of "
            'eq. (53) (extra_input_gain > 0)' % (bad4[0], bad4[1], n + q))
    return report


def _format_mode(value):
    return '%g' % np.real(value) if abs(np.imag(value)) < 1e-12 else '%g%+gj' % (
        np.real(value), np.imag(value))


def _first_rank_drop(a, b, c, d, grid, needed):
    n = a.shape[0]
    for omega in grid:
        test = np.block([[a - 1j * omega * np.eye(n), b], [c, d]])
        rank = _rank(test)
        if rank < needed:
            return float(omega), rank
    return None


# ---------------------------------------------------------------------------------------------
# Synthesis (eq. 39) and its independent check (eq. 38)
# ---------------------------------------------------------------------------------------------

def _hinfsyn_child(matrices, nmeas, ncon, connection):
    try:
        plant = control.ss(*matrices)
        controller, _, gamma, _ = control.hinfsyn(plant, nmeas, ncon)
        connection.send(('ok', (controller.A, controller.B, controller.C, controller.D,
                                float(gamma))))
    except Exception as error:  # noqa: BLE001 - reported to the parent as one sentence
        connection.send(('error', '%s: %s' % (type(error).__name__, error)))
    finally:
        connection.close()


def synthesize(plant, time_limit):
    """Optimal H-infinity controller of eq. (39) by SB10AD, run in a child process.

    SB10AD cannot be interrupted from Python; a child process that exceeds ``time_limit`` seconds
    is terminated and reported. Returns (A, B, C, D, gamma) of the physical controller, i.e.
    -K / rho for hinfsyn's K (positive feedback, scaled input u' = rho u).
    """
    statespace = plant.as_statespace()
    matrices = (statespace.A, statespace.B, statespace.C, statespace.D)
    context = multiprocessing.get_context('fork')
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_hinfsyn_child,
                            args=(matrices, plant.c2.shape[0], plant.b2.shape[1], sender),
                            daemon=True)
    child.start()
    sender.close()
    try:
        if not receiver.poll(time_limit):
            raise DesignError('H-infinity synthesis (SB10AD) did not finish within the %g s time '
                              'limit (synthesis.time_limit) and was stopped' % time_limit)
        try:
            status, payload = receiver.recv()
        except EOFError:
            raise DesignError('H-infinity synthesis (SB10AD) crashed without a result') from None
    finally:
        if child.is_alive():
            child.terminate()
        child.join(1.0)
        receiver.close()
    if status != 'ok':
        raise DesignError('H-infinity synthesis (SB10AD) failed: %s' % payload)
    a_k, b_k, c_k, d_k, gamma = payload
    rho = plant.control_weight
    return a_k, b_k, -c_k / rho, -d_k / rho, gamma


def tracking_loop(family_member, controller):
    """Closed loop of Fig. 3 (negative feedback e = r - y) from r to [e, y, u].

    Returns the state-space matrices (A, B, C, D) with outputs stacked [e (3); y (3); u (2)].
    """
    a_g, b_g, c_g, d_g = family_member
    a_k, b_k, c_k, d_k = controller
    n_k = a_k.shape[0]
    # u = Ck xk + Dk e, e = r - Cg xg (Dg = 0 for the unicycle family)
    a = np.block([[a_g - b_g @ d_k @ c_g, b_g @ c_k], [-b_k @ c_g, a_k]])
    b = np.vstack([b_g @ d_k, b_k])
    c_e = np.hstack([-c_g, np.zeros((3, n_k))])
    c_y = np.hstack([c_g, np.zeros((3, n_k))])
    c_u = np.hstack([-d_k @ c_g, c_k])
    c = np.vstack([c_e, c_y, c_u])
    d = np.vstack([np.eye(3), np.zeros((3, 3)), d_k])
    return a, b, c, d


def closed_loop_mixed_sensitivity(config, family, controller):
    """||[H S; L_m T]||_inf of eq. (38), computed from the nominal closed loop itself.

    The loop gives S (r -> e) and T (r -> y); the weights of eqs. (45)-(46) are applied as
    state-space filters and the peak is taken with SLICOT AB13DD (``control.norm``).
    Returns (norm, stable).
    """
    a, b, c, d = tracking_loop(family.member(0.0), controller)
    stable = bool(np.all(np.linalg.eigvals(a).real < 0))
    loop = control.ss(a, b, c[:6], d[:6])
    weights = []
    for numerator, denominator in zip(config.h_numerators, config.h_denominators):
        weights.append(control.tf(numerator, denominator))
    lm = control.tf(config.lm_numerator, config.lm_denominator)
    weights += [lm, lm, lm]
    weight = control.ss(control.append(*[control.ss(w) for w in weights]))
    weighted = weight * loop
    return float(control.norm(weighted, p='inf')), stable


# ---------------------------------------------------------------------------------------------
# Reduction (Hankel singular values, balanced truncation) and discretisation
# ---------------------------------------------------------------------------------------------

def balanced_reduction(controller, order):
    """Hankel singular values of K and its balanced truncation K_r of ``order`` states.

    Uses SLICOT AB09AD (square-root balance & truncate): ``control.hsvd`` returns NaN for the
    optimal controller's very fast pole. D is kept. Returns (hsv, (Ar, Br, Cr, Dr)).
    """
    from slycot import ab09ad
    a_k, b_k, c_k, d_k = controller
    if np.any(np.linalg.eigvals(a_k).real >= 0):
        raise DesignError('the full-order controller has a pole in the closed right half-plane; '
                          'balanced truncation needs a stable controller')
    n, m, p = a_k.shape[0], b_k.shape[1], c_k.shape[0]
    nr, a_r, b_r, c_r, hsv = ab09ad('C', 'B', 'N', n, m, p, a_k.copy(), b_k.copy(), c_k.copy(),
                                    nr=order, tol=0.0)
    if nr != order:
        raise DesignError('balanced truncation kept %d states instead of %d: the controller has '
                          'only %d states above numerical noise' % (nr, order, nr))
    return np.asarray(hsv, dtype=float), (a_r[:nr, :nr], b_r[:nr], c_r[:, :nr], d_k.copy())


def peak_gain(system, omegas, discrete_dt=None):
    """max over ``omegas`` of sigma-bar of the system's frequency response."""
    response = frequency_response(*system, np.asarray(omegas), discrete_dt)
    return float(np.max(np.linalg.svd(response, compute_uv=False)[:, 0]))


def robust_stability(config, family, controller_d):
    """Spectral radius of the sampled loop for lambda on a grid over [-1, 1] (eq. 22).

    Each family member is discretised with a zero-order hold at T0 and closed with K_rd.
    Returns (lambdas, radii).
    """
    lambdas = np.linspace(-1.0, 1.0, config.lambda_points)
    radii = np.array([spectral_radius(zoh_discretize(family.member(lam), config.sample_time),
                                      controller_d) for lam in lambdas])
    return lambdas, radii


def plant_family_stability(config, family, controller_d):
    """Spectral radius of the sampled loop over the whole plant family of ``plant_family``.

    A grid of ``points`` values over each range (the velocity V of eq. (22), the velocity-lag
    time constant, the command delay, the linear and angular input gains): each member is
    discretised with a zero-order hold at T0 (the delay by its Pade approximation) and closed
    with K_rd. Returns (members, radii): members as dicts of the varied values.
    """
    spec = config.plant_family
    grid = [np.linspace(low, high, spec['points']) for low, high in
            (spec['velocity_time_constant'], spec['command_delay'], spec['linear_gain'],
             spec['angular_gain'])]
    velocities = np.linspace(spec['velocity'][0], spec['velocity'][1], spec['points'])
    members, radii = [], []
    for velocity, tau, delay, k_v, k_w in itertools.product(velocities, *grid):
        lam = (velocity - family.linear_velocity) / family.velocity_spread \
            if family.velocity_spread > 0 else 0.0
        plant = family.varied_member(lam, float(tau), float(delay), (float(k_v), float(k_w)),
                                     pade_order=spec['pade_order'])
        radii.append(spectral_radius(zoh_discretize(plant, config.sample_time), controller_d))
        members.append({'velocity': float(velocity), 'lag': float(tau), 'delay': float(delay),
                        'linear_gain': float(k_v), 'angular_gain': float(k_w)})
    return members, np.array(radii)


def return_difference_margins(family, controller_d, sample_time, omegas):
    """Guaranteed simultaneous gain and phase margins of the nominal sampled loop.

    alpha = min over the unit circle of sigma_min(I + L) at the plant input (L = K G) and output
    (L = G K). Every channel may then be scaled by any gain in [1/(1+alpha), 1/(1-alpha)] or
    shifted by any phase up to 2 asin(alpha/2) without losing stability.
    """
    plant_d = zoh_discretize(family.member(0.0), sample_time)
    grid = np.asarray([w for w in omegas if w < math.pi / sample_time])
    g = frequency_response(*plant_d, grid, sample_time)
    k = frequency_response(*controller_d, grid, sample_time)
    alpha_out = float(np.min(np.linalg.svd(np.eye(3) + g @ k, compute_uv=False)[:, -1]))
    alpha_in = float(np.min(np.linalg.svd(np.eye(2) + k @ g, compute_uv=False)[:, -1]))

    def margins(alpha):
        gain_db = 20 * math.log10(1.0 / (1.0 - alpha)) if alpha < 1 else math.inf
        phase_deg = math.degrees(2 * math.asin(min(1.0, alpha / 2.0)))
        return gain_db, phase_deg

    return {'input': (alpha_in,) + margins(alpha_in),
            'output': (alpha_out,) + margins(alpha_out)}


# ---------------------------------------------------------------------------------------------
# The whole design
# ---------------------------------------------------------------------------------------------

@dataclass
class DesignResult:
    """Everything the design computed; ``controller_d`` is what the tracker runs."""

    config: DesignConfig
    family: UncertaintyFamily
    lm_family_bound: np.ndarray
    lm_weight: np.ndarray
    lm_fitted: list
    assumptions: AssumptionReport
    gamma: float
    controller: tuple
    closed_loop_norm: float
    hankel_singular_values: np.ndarray
    controller_r: tuple
    reduction_error: float
    reduction_bound: float
    controller_d: tuple
    lambdas: np.ndarray
    spectral_radii: np.ndarray
    margins: dict
    timings: dict
    family_members: list = field(default_factory=list)
    family_radii: np.ndarray = None
    # design_controller --robot: the free-fit check ({'members': [...], 'radii': array}) and
    # the reduction order chosen for the robot (None for a design YAML alone)
    robot_checks: dict = None

    @property
    def lm_bounds_family(self):
        return bool(np.all(self.lm_weight >= self.lm_family_bound * (1.0 - 1e-3)))


def run_design(config, log=print):
    """Run steps 1-6 of the module docstring; raises :class:`DesignError` with one sentence."""
    timings = {}
    started = time.perf_counter()

    def lap(name):
        timings[name] = time.perf_counter() - started

    family = UncertaintyFamily(config.linear_velocity, config.heading, config.velocity_spread,
                               config.b1, config.c1_diagonal * np.eye(3),
                               actuator_time_constant=config.actuator_time_constant,
                               command_delay=config.command_delay, pade_order=config.pade_order)
    rank = np.linalg.matrix_rank(controllability_matrix(family.a, family.b))
    log('[1/7] linearised eq. (1) at V0 = %.3g m/s, theta0 = %.4g deg (eq. 3); controllability '
        'rank %d (eq. 6); family V in [%.3g, %.3g] m/s (eqs. 22-23)' % (
            config.linear_velocity, math.degrees(config.heading), rank,
            family.velocity(-1), family.velocity(1)))
    lap('model')

    omegas = config.omegas
    bound = multiplicative_bound(family, omegas, np.linspace(-1.0, 1.0, 21))
    weight = lm_weight_magnitude(config.lm_numerator, config.lm_denominator, omegas)
    fitted = fit_lm_weight(omegas, bound, config.lm_denominator)
    covered = weight >= bound * (1.0 - 1e-3)   # 0.1 %: the paper's weight meets the bound at DC
    if np.all(covered):
        verdict = 'the chosen L_m(s) bounds the family on the whole grid'
    else:
        first_bad = omegas[np.argmax(~covered)]
        verdict = ('the chosen L_m(s) does NOT bound the family above %.3g rad/s (family %.4f vs '
                   'weight %.4f at %.3g rad/s); a weight that does: (%.6g s + %.6g)/(%g s + %g)'
                   % (first_bad, bound[-1], weight[-1], omegas[-1], fitted[0], fitted[1],
                      config.lm_denominator[0], config.lm_denominator[1]))
    log('[2/7] L_m(omega) of eq. (32): %.4f at %.3g rad/s, %.4f at %.3g rad/s; %s' % (
        bound[0], omegas[0], bound[-1], omegas[-1], verdict))
    lap('lm_bound')

    plant = build_generalized_plant(config, family)
    if config.order > plant.n:
        raise ConfigError('%s: reduction.order = %d exceeds the full controller order %d' % (
            config.source, config.order, plant.n))
    assumptions = check_assumptions(plant, omegas)
    log('[3/7] generalised plant of eqs. (43)-(44): %d states, %d exogenous inputs, assumptions '
        '1-4: %s; uncontrollable modes %s, observable modes %s' % (
            plant.n, plant.b1.shape[1],
            ', '.join('%d %s' % (k, 'ok' if v else 'FAILS') for k, v in assumptions.holds.items()),
            assumptions.uncontrollable_modes, assumptions.observable_modes))
    if not assumptions.ok:
        raise DesignError(assumptions.failures[0])
    lap('plant')

    a_k, b_k, c_k, d_k, gamma = synthesize(plant, config.time_limit)
    controller = (a_k, b_k, c_k, d_k)
    cl_norm, cl_stable = closed_loop_mixed_sensitivity(config, family, controller)
    log('[4/7] hinfsyn (SB10AD): gamma = %.4f; closed-loop ||[H S; L_m T]||_inf = %.4f (eq. 38), '
        'nominal loop %s' % (gamma, cl_norm, 'stable' if cl_stable else 'UNSTABLE'))
    if not cl_stable:
        raise DesignError('the synthesised controller does not stabilise the nominal plant')
    lap('synthesis')

    hsv, controller_r = balanced_reduction(controller, config.order)
    error = peak_gain(tuple(np.asarray(x) for x in _difference(controller, controller_r)), omegas)
    error_bound = 2.0 * float(np.sum(hsv[config.order:]))
    controller_d = zoh_discretize(controller_r, config.sample_time)
    log('[5/7] Hankel singular values %s; K_r of order %d, ||K - K_r||_inf = %.4g <= bound '
        '2 sum(sigma_i>r) = %.4g; K_rd by zero-order hold at T0 = %g s' % (
            np.array2string(hsv, precision=4), config.order, error, error_bound,
            config.sample_time))
    lap('reduction')

    lambdas, radii = robust_stability(config, family, controller_d)
    worst = int(np.argmax(radii))
    log('[6/7] sampled loop over lambda in [-1, 1] (V %.2g..%.2g m/s, %d points): worst spectral '
        'radius %.4f at V = %.3g m/s' % (family.velocity(-1), family.velocity(1), len(lambdas),
                                          radii[worst], family.velocity(lambdas[worst])))
    if not np.all(radii < 1.0):
        raise DesignError('the discrete controller is not robustly stable: spectral radius %.4f '
                          '>= 1 at V = %.3g m/s (lambda = %.3g); no controller written' % (
                              radii[worst], family.velocity(lambdas[worst]), lambdas[worst]))
    family_members, family_radii = [], np.zeros(0)
    if config.plant_family is not None:
        family_members, family_radii = plant_family_stability(config, family, controller_d)
        worst_member = int(np.argmax(family_radii))
        member = family_members[worst_member]
        log('[6/7] sampled loop over the plant family (lag %s s, delay %s s (Pade %d), V gain %s, '
            'W gain %s, V %.2g..%.2g m/s; %d members): worst spectral radius %.4f at %s' % (
                config.plant_family['velocity_time_constant'],
                config.plant_family['command_delay'], config.plant_family['pade_order'],
                config.plant_family['linear_gain'], config.plant_family['angular_gain'],
                config.plant_family['velocity'][0], config.plant_family['velocity'][1],
                len(family_members),
                family_radii[worst_member], ', '.join('%s %.3g' % kv for kv in member.items())))
        if not np.all(family_radii < 1.0):
            raise DesignError('the discrete controller is not stable over the plant family: '
                              'spectral radius %.4f >= 1 at %s; no controller written' % (
                                  family_radii[worst_member],
                                  ', '.join('%s %.3g' % kv for kv in member.items())))
    margins = return_difference_margins(family, controller_d, config.sample_time, omegas)
    lap('robust_stability')
    timings['total'] = time.perf_counter() - started
    return DesignResult(config=config, family=family, lm_family_bound=bound, lm_weight=weight,
                        lm_fitted=fitted, assumptions=assumptions, gamma=gamma,
                        controller=controller, closed_loop_norm=cl_norm,
                        hankel_singular_values=hsv, controller_r=controller_r,
                        reduction_error=error, reduction_bound=error_bound,
                        controller_d=controller_d, lambdas=lambdas, spectral_radii=radii,
                        margins=margins, timings=timings, family_members=family_members,
                        family_radii=family_radii)


def _difference(sys1, sys2):
    """State space of sys1 - sys2 (parallel connection)."""
    a1, b1, c1, d1 = sys1
    a2, b2, c2, d2 = sys2
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.block([[a1, np.zeros((n1, n2))], [np.zeros((n2, n1)), a2]])
    return a, np.vstack([b1, b2]), np.hstack([c1, -c2]), d1 - d2


# ---------------------------------------------------------------------------------------------
# A design for a robot file (design_controller --robot)
# ---------------------------------------------------------------------------------------------

def _pair(mapping, key, path):
    values = require_list(mapping, key, path, length=2)
    if not values[0] <= values[1]:
        raise ConfigError('%s: %s must be [low, high], got %r' % (path, key, values))
    return values


@dataclass
class RobotModel:
    """What a design needs of a robot file (``config/pioneer2dx.yaml``'s format): the velocity
    lag and delay of ``robot:``, its top speed, and, from an ``identify_base`` file's
    ``identification:`` section, the gains, the spread across segments and the free fit."""

    source: str
    name: str
    velocity_time_constant: float        # s
    command_delay: float                 # s
    max_linear_velocity: float           # m/s
    identified: bool = False
    fold_delay: bool = False             # velocity_time_constant is the lag-only fit
    gains: tuple = (1.0, 1.0)            # (K_V, K_W) [-] of the model in robot:
    gain_ranges: tuple = None            # ((low, high) V, (low, high) W) across segments
    time_constant_range: tuple = None    # (low, high) [s] across segments, both channels
    delay_range: tuple = None            # (low, high) [s] across segments (free fit)
    free_fit: dict = None                # {'time_constant', 'delay', 'gains'} of the free fit


def load_robot_model(path):
    """Read a robot file into a :class:`RobotModel` (through :mod:`robust_tracker.config`; one
    :class:`ConfigError` line on failure)."""
    data = load_yaml(path)
    robot = require_section(data, 'robot', path)
    model = RobotModel(
        source=path, name=str(robot.get('name', 'robot')),
        velocity_time_constant=require(robot, 'velocity_time_constant', path, positive=True),
        command_delay=(require(robot, 'command_delay', path, minimum=0.0, maximum=1.0)
                       if 'command_delay' in robot else 0.0),
        max_linear_velocity=require(robot, 'max_linear_velocity', path, positive=True))
    identification = data.get('identification')
    if identification is None:
        return model
    if not isinstance(identification, dict):
        raise ConfigError('%s: identification: must be a mapping' % path)
    model.identified = True
    model.fold_delay = require(identification, 'fold_delay', path, kind=bool)
    prefix = 'lag_only_' if model.fold_delay else ''
    model.gains = tuple(require_list(identification, 'joint.%sgains' % prefix, path, length=2))
    ranges = {}
    for key in ('gain_range', 'time_constant_range', 'delay_range'):
        if model.fold_delay and key == 'delay_range':
            continue
        ranges[key] = [_pair(identification, '%s.%s%s' % (channel, prefix, key), path)
                       for channel in ('linear', 'angular')]
    model.gain_ranges = tuple(tuple(r) for r in ranges['gain_range'])
    model.time_constant_range = (min(r[0] for r in ranges['time_constant_range']),
                                 max(r[1] for r in ranges['time_constant_range']))
    if 'delay_range' in ranges:
        model.delay_range = (min(r[0] for r in ranges['delay_range']),
                             max(r[1] for r in ranges['delay_range']))
    model.free_fit = {
        'time_constant': require(identification, 'joint.time_constant', path, minimum=0.0),
        'delay': require(identification, 'joint.delay', path, minimum=0.0, maximum=1.0),
        'gains': tuple(require_list(identification, 'joint.gains', path, length=2))}
    if min(model.gains + model.free_fit['gains']) <= 0.0:
        raise ConfigError('%s: identification gains must be > 0' % path)
    return model


@dataclass
class RobotDesignSettings:
    """``config/design_robot.yaml``: how a robot file becomes a design."""

    base: str
    pade_order: int
    time_constant_margin: float     # -
    delay_margin: float             # s
    linear_gain_margin: float       # -
    angular_gain_margin: float      # -
    velocity: list                  # [low, high] m/s
    reduction_error_bound_max: float
    check_free_fit: bool
    source: str


def load_robot_design_settings(path=None):
    """Read and validate ``config/design_robot.yaml``."""
    path = path or config_path('design_robot.yaml')
    d = require_section(load_yaml(path), 'robot_design', path)
    base = require(d, 'base', path, kind=str)
    settings = RobotDesignSettings(
        base=base if os.sep in base else config_path(base),   # a bare name is one in config/
        pade_order=require(d, 'pade_order', path, kind=int, minimum=1, maximum=10),
        time_constant_margin=require(d, 'margins.time_constant', path, minimum=0.0,
                                     maximum=0.95),
        delay_margin=require(d, 'margins.delay', path, minimum=0.0, maximum=1.0),
        linear_gain_margin=require(d, 'margins.linear_gain', path, minimum=0.0, maximum=0.95),
        angular_gain_margin=require(d, 'margins.angular_gain', path, minimum=0.0, maximum=0.95),
        velocity=_pair(d, 'velocity', path),
        reduction_error_bound_max=require(d, 'reduction_error_bound_max', path, positive=True),
        check_free_fit=require(d, 'check_free_fit', path, kind=bool),
        source=path)
    if not settings.velocity[0] > 0.0:
        raise ConfigError('%s: velocity must be [low, high] with low > 0 m/s' % path)
    return settings


def robot_design_config(robot, settings, base_path=None):
    """The :class:`DesignConfig` for ``robot`` (a :class:`RobotModel`): ``base_path`` (default
    ``settings.base``) with G11 behind the robot's velocity lag (and its command delay, Pade of
    ``settings.pade_order``), and the plant family around that model: lag tau (1 -/+ margin),
    delay [d - margin, d + margin] (from 0), gains K (1 -/+ margin), each widened to the
    identified range across segments, at the speeds ``settings.velocity`` capped at the robot's
    ``max_linear_velocity``."""
    config = load_design_config(base_path or settings.base)
    if config.plant_family is None:
        raise ConfigError('%s: the base design of a robot design needs a plant_family: section '
                          '(its grid points and Pade order)' % config.source)
    tau, delay = robot.velocity_time_constant, robot.command_delay
    config.actuator_time_constant = tau
    config.command_delay = delay
    config.pade_order = settings.pade_order if delay > 0.0 else config.pade_order
    high = min(settings.velocity[1], robot.max_linear_velocity)
    if high <= settings.velocity[0]:
        raise ConfigError('%s: max_linear_velocity %g m/s is not above the lowest speed of the '
                          'design family (%g m/s, %s)' % (robot.source, robot.max_linear_velocity,
                                                          settings.velocity[0], settings.source))
    lag = [tau * (1.0 - settings.time_constant_margin), tau * (1.0 + settings.time_constant_margin)]
    delays = [max(0.0, delay - settings.delay_margin), delay + settings.delay_margin]
    gains = []
    for index, margin in enumerate((settings.linear_gain_margin, settings.angular_gain_margin)):
        gains.append([robot.gains[index] * (1.0 - margin), robot.gains[index] * (1.0 + margin)])
        if robot.gain_ranges is not None:
            low, upper = robot.gain_ranges[index]
            gains[index] = [min(gains[index][0], low), max(gains[index][1], upper)]
    if robot.time_constant_range is not None:
        lag = [min(lag[0], robot.time_constant_range[0]), max(lag[1], robot.time_constant_range[1])]
    if robot.delay_range is not None:
        delays = [min(delays[0], robot.delay_range[0]), max(delays[1], robot.delay_range[1])]
    def tidy(values):   # 6 significant digits: no float noise in the report and the file
        return [float('%.6g' % value) for value in values]

    family = dict(config.plant_family)
    family.update(velocity=tidy([settings.velocity[0], high]), velocity_time_constant=tidy(lag),
                  command_delay=tidy(delays), linear_gain=tidy(gains[0]),
                  angular_gain=tidy(gains[1]))
    config.plant_family = family
    config.robot = robot
    return config


def member_stability(config, family, controller_d, member, pade_order):
    """Spectral radius of the sampled loop with K_rd for one plant ``member`` (a dict of
    'velocity' [m/s], 'lag' [s], 'delay' [s], 'linear_gain', 'angular_gain'; the delay by its
    Pade approximation of ``pade_order``)."""
    lam = ((member['velocity'] - family.linear_velocity) / family.velocity_spread
           if family.velocity_spread > 0 else 0.0)
    plant = family.varied_member(lam, float(member['lag']), float(member['delay']),
                                 (float(member['linear_gain']), float(member['angular_gain'])),
                                 pade_order=pade_order)
    return spectral_radius(zoh_discretize(plant, config.sample_time), controller_d)


def free_fit_members(config, robot):
    """The members of the free-fit check: the identified tau and delay at every family speed
    (``points`` of them) and every corner of the family's gain ranges (the free fit's gains
    among them)."""
    spec = config.plant_family
    fit = robot.free_fit
    members = []
    for velocity in np.linspace(spec['velocity'][0], spec['velocity'][1], spec['points']):
        for k_v in sorted(set(spec['linear_gain'] + [fit['gains'][0]])):
            for k_w in sorted(set(spec['angular_gain'] + [fit['gains'][1]])):
                members.append({'velocity': float(velocity), 'lag': fit['time_constant'],
                                'delay': fit['delay'], 'linear_gain': float(k_v),
                                'angular_gain': float(k_w)})
    return members
