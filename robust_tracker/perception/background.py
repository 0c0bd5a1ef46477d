"""The static background (walls, furniture) learnt from scans in the odometry frame, so that the
leader tracker never takes a static object for the leader."""
import math

import numpy as np


class BackgroundMap:
    """Decaying occupancy evidence on a toroidal grid in the odometry frame.

    Each cell holds roughly "seconds during which a return fell into it", decaying with
    ``time_constant`` tau: a wall or a chair leg that stays put builds evidence, a walking person
    does not. A point is static when its cell or one of the 8 neighbouring cells holds at least
    ``min_time`` of evidence. The grid wraps around every ``cell_size * grid_cells`` metres, farther
    than the laser can see, so it needs no re-centring as the robot drives; old evidence decays away.

    Storage: per cell the key ``k = ln(E(t0)) + t0 / tau`` of evidence ``E(t0)`` last credited at
    ``t0``. Decay leaves the key unchanged (``E(t) = exp(k - t / tau)``) and a credit only raises
    it, so "static at time t" is ``max over the 3 x 3 neighbourhood of k >= ln(min_time) + t / tau``
    and that neighbourhood maximum is kept up to date at each credit: one look-up per point.
    """

    def __init__(self, cfg):
        self.cfg = cfg
        n = cfg.grid_cells
        self.key = np.full(n * n, -np.inf)
        self.neighbourhood_key = np.full(n * n, -np.inf)
        offsets = np.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)])
        self._di, self._dj = offsets[:, 0], offsets[:, 1]
        self._log_min_time = math.log(cfg.min_time)

    def _flat(self, xy):
        n = self.cfg.grid_cells
        ij = np.floor(xy * (1.0 / self.cfg.cell_size)).astype(np.int64) % n
        return ij[:, 0] * n + ij[:, 1]

    def is_static(self, xy, stamp):
        """Per point (rows of ``xy``, odom frame): does its cell or a neighbouring one hold at
        least ``min_time`` seconds of (decayed) evidence at ``stamp``?"""
        if xy.shape[0] == 0:
            return np.zeros(0, bool)
        return self.neighbourhood_key[self._flat(xy)] >= self._log_min_time + stamp / self.cfg.time_constant

    def evidence(self, xy, stamp):
        """Decayed evidence [s] of the cells of the points ``xy`` at ``stamp`` (own cell only)."""
        if xy.shape[0] == 0:
            return np.zeros(0)
        return np.exp(self.key[self._flat(xy)] - stamp / self.cfg.time_constant)

    def clear(self, xy):
        """Forget the evidence of the cells of the points ``xy`` (they have been seen free)."""
        if xy.shape[0] == 0:
            return
        n = self.cfg.grid_cells
        flat = self._flat(xy)
        self.key[flat] = -np.inf
        i, j = flat // n, flat % n
        around = (((i[:, None] + self._di) % n) * n + (j[:, None] + self._dj) % n).ravel()
        ai, aj = around // n, around % n
        self.neighbourhood_key[around] = self.key[
            ((ai[:, None] + self._di) % n) * n + (aj[:, None] + self._dj) % n].max(axis=1)

    def add(self, xy, stamp, seconds):
        """Credit ``seconds`` of presence to the cells of the points ``xy`` (once per cell)."""
        if xy.shape[0] == 0 or seconds <= 0.0:
            return
        n = self.cfg.grid_cells
        tau = self.cfg.time_constant
        flat = self._flat(xy)      # a cell hit twice gets the same new key twice: credited once
        now = stamp / tau
        key = np.log(np.exp(self.key[flat] - now) + seconds) + now
        self.key[flat] = key
        i, j = flat // n, flat % n
        neighbours = (((i[:, None] + self._di) % n) * n + (j[:, None] + self._dj) % n).ravel()
        np.maximum.at(self.neighbourhood_key, neighbours, np.repeat(key, self._di.shape[0]))
