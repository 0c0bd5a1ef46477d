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
    it, so "static at time t" is ``max over the 3 x 3 neighbourhood of k >= ln(min_time) + t / tau``.
    The own cell is looked up first; only the points whose own cell does not decide it (a
    scan's foreground and the ragged edge of the walls) look at their 8 neighbours.

    Points are given as cells (:meth:`cells`: row and column of each point, float arrays), so a
    scan's points are binned once for the look-up and the credit.

    The cells that have become static are also kept in a register (:meth:`stale_static`), so
    that a scan can forget every static cell it sees through (:meth:`clear_flat`), however long
    ago it was last hit: an object that stood still long enough to be learnt (a robot waiting at
    the start) and then drove off leaves no masking evidence behind for whatever passes there
    later (the next robot of a convoy, whose returns it would hide).
    """

    def __init__(self, cfg):
        self.cfg = cfg
        n = cfg.grid_cells
        # keys of the n x n torus stored with a one-cell border that repeats the opposite edge, so
        # that the 8 neighbours of every cell are fixed offsets in the flat array
        self._stride = n + 2
        self.key = np.full(self._stride * self._stride, -np.inf)
        self._around = np.array([di * self._stride + dj for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj],
                                np.intp)[:, None]      # a column: (8, points) gathers, reduced along axis 0
        self._block = np.concatenate((self._around, [[0]]))   # ... and with the cell itself
        self._log_min_time = math.log(cfg.min_time)
        self._inverse_cell = 1.0 / cfg.cell_size
        self._half = float(n // 2)
        self._offset_i = self._offset_j = self._half   # the torus's seams half a grid from the origin
        self._register = np.zeros(0, np.intp)         # flat indices of cells that became static
        self._registered = np.zeros(self._stride * self._stride, bool)   # ... as a membership table
        self._prune_at = 256                          # register size at which cells no longer static leave
        rows = np.arange(self._stride * self._stride) // self._stride
        cols = np.arange(self._stride * self._stride) % self._stride
        self._on_edge = (rows == 1) | (rows == n) | (cols == 1) | (cols == n)   # the torus's edge cells
        self._hit = np.zeros(self._stride * self._stride, complex)  # odom x + i y of each cell's last return
        self._hit_time = np.full(self._stride * self._stride, -np.inf)  # ... and its stamp

    def cells(self, x, y, centre=None, radius=None):
        """Grid cells ``(i, j, flat)`` of the odom points ``x, y`` (arrays): row and column on the
        torus (floats in ``[0, grid_cells)``; the odometry origin, or the point given to
        :meth:`centre_on`, in the middle) and the flat index into :attr:`key`. With ``centre`` and
        ``radius`` [m] (every point lies within ``radius`` of ``centre``: a scan's sensor and
        ``range_max``) and that disc clear of the torus's seams, no point needs wrapping: ``i`` and
        ``j`` are then None (and :meth:`_mirror` has nothing to do)."""
        n = self.cfg.grid_cells
        inv = self._inverse_cell
        stride = self._stride
        if centre is not None:
            ci, cj, reach = centre[0] * inv + self._offset_i, centre[1] * inv + self._offset_j, radius * inv
            if 1.0 <= ci - reach and ci + reach < n - 1 and 1.0 <= cj - reach and cj + reach < n - 1:
                fi = x * inv
                fi += self._offset_i
                np.floor(fi, out=fi)
                fj = y * inv
                fj += self._offset_j
                np.floor(fj, out=fj)
                fi *= stride
                fi += fj
                fi += stride + 1
                return None, None, fi.astype(np.intp)
        i = np.floor(x * inv + self._offset_i)
        i %= n
        j = np.floor(y * inv + self._offset_j)
        j %= n
        flat = i + 1.0
        flat *= stride
        flat += j
        return i, j, flat.astype(np.intp) + 1

    def point_cells(self, z, centre, radius):
        """:meth:`cells` of the odom points ``z`` (complex, x + i y) within ``radius`` of ``centre``."""
        n = self.cfg.grid_cells
        inv = self._inverse_cell
        ci, cj, reach = centre[0] * inv + self._offset_i, centre[1] * inv + self._offset_j, radius * inv
        if 1.0 <= ci - reach and ci + reach < n - 1 and 1.0 <= cj - reach and cj + reach < n - 1:
            # x * inv and y * inv at once (times inv + 0i: exactly the real products), shifted by the
            # offsets plus the border cell; every coordinate is >= 1 there, so truncation is the floor
            w = z * inv
            w += complex(self._offset_i + 1.0, self._offset_j + 1.0)
            ij = w.view(float).astype(np.intp)
            flat = ij[0::2] * self._stride
            flat += ij[1::2]
            return None, None, flat
        return self.cells(z.real, z.imag, centre, radius)

    @staticmethod
    def take(cells, index):
        """The cells (:meth:`cells`) of the points ``index`` (an index array or mask)."""
        i, j, flat = cells
        return (None if i is None else i[index]), (None if j is None else j[index]), flat[index]

    def _threshold(self, stamp):
        return self._log_min_time + stamp / self.cfg.time_constant

    def _static_key(self, flat, threshold):
        """Per point of the flat cell indices ``flat``: a key that is at least ``threshold`` exactly
        when the point's cell or a neighbouring one holds a key that high (the maximum over the
        3 x 3 block; where the own cell decides, its own key)."""
        key = self.key
        if flat.shape[0] <= 128:            # a few points: the whole 3 x 3 block of each in one gather
            return np.maximum.reduce(key[self._block + flat], axis=0)
        keys = key[flat]                    # else the own cell first, the neighbours of the rest
        undecided = (keys < threshold).nonzero()[0]
        if undecided.shape[0]:
            keys[undecided] = np.maximum.reduce(key[self._around + flat[undecided]], axis=0)
        return keys

    def static_cells(self, cells, stamp):
        """Per point given by its cells (:meth:`cells`): does its cell or a neighbouring one hold
        at least ``min_time`` seconds of (decayed) evidence at ``stamp``?"""
        threshold = self._threshold(stamp)
        return self._static_key(cells[2], threshold) >= threshold

    def foreground(self, cells, stamp):
        """Per point given by its cells (:meth:`cells`): is it not static at ``stamp``
        (:meth:`static_cells`; keys are never NaN: below the threshold is not static)?"""
        threshold = self._threshold(stamp)
        return self._static_key(cells[2], threshold) < threshold

    def _mirror(self, cells):
        """Copy the keys of the cells on the torus's edge rows/columns to the border."""
        i, j, flat = cells
        if i is None:
            return
        n = self.cfg.grid_cells
        low_i, high_i, low_j, high_j = i == 0.0, i == n - 1, j == 0.0, j == n - 1
        edge = (low_i | high_i | low_j | high_j).nonzero()[0]
        if edge.shape[0] == 0:
            return
        values = self.key[flat[edge]]
        row, col = i[edge] + 1.0, j[edge] + 1.0
        row_alt = np.where(low_i[edge], n + 1.0, np.where(high_i[edge], 0.0, -1.0))
        col_alt = np.where(low_j[edge], n + 1.0, np.where(high_j[edge], 0.0, -1.0))
        for rows, cols in ((row_alt, col), (row, col_alt), (row_alt, col_alt)):
            ok = (rows >= 0.0) & (cols >= 0.0)
            self.key[(rows[ok] * self._stride + cols[ok]).astype(np.intp)] = values[ok]

    def centre_on(self, x, y):
        """Put the middle of the torus (farthest from its seams) at the odom point ``x, y``; only
        while the map is empty (the tracker's first scan)."""
        if np.isfinite(self.key).any():
            raise ValueError('centre_on needs an empty map')
        self._offset_i = self._half - math.floor(x * self._inverse_cell)    # whole cells: the same cell
        self._offset_j = self._half - math.floor(y * self._inverse_cell)    # boundaries in the odom frame

    def is_static(self, xy, stamp):
        """Per point (rows of ``xy``, odom frame): does its cell or a neighbouring one hold at
        least ``min_time`` seconds of (decayed) evidence at ``stamp``?"""
        if xy.shape[0] == 0:
            return np.zeros(0, bool)
        return self.static_cells(self.cells(xy[:, 0], xy[:, 1]), stamp)

    def evidence(self, xy, stamp):
        """Decayed evidence [s] of the cells of the points ``xy`` at ``stamp`` (own cell only)."""
        if xy.shape[0] == 0:
            return np.zeros(0)
        return np.exp(self.key[self.cells(xy[:, 0], xy[:, 1])[2]] - stamp / self.cfg.time_constant)

    def clear_cells(self, cells):
        """Forget the evidence of the cells ``cells`` (:meth:`cells`; they have been seen free)."""
        self.key[cells[2]] = -np.inf
        self._mirror(cells)

    def clear_static(self, cells, index, stamp):
        """Forget the evidence of the own cells of the points ``index`` (an index array or mask) of
        the cells ``cells`` (:meth:`cells`) that are static at ``stamp`` (:meth:`static_cells`; they
        have been seen free)."""
        seen = self.take(cells, index)
        if seen[2].shape[0] == 0:
            return
        static = self.static_cells(seen, stamp)
        if seen[0] is None:                 # no point on the torus's edge (no border to mirror to)
            self.key[seen[2][static]] = -np.inf
        else:
            self.clear_cells(self.take(seen, static))

    def clear_flat(self, flat):
        """Forget the evidence of the cells of flat indices ``flat`` (from :meth:`stale_static`)."""
        if flat.shape[0]:
            self.key[flat] = -np.inf
            if self._on_edge[flat].any():
                i, j = np.divmod(flat, self._stride)
                self._mirror(((i - 1).astype(float), (j - 1).astype(float), flat))

    def stale_static(self, stamp, before, since):
        """The cells of the register static at ``stamp`` whose last return came at or after
        ``since`` and before ``before``: ``(flat, z)``, their flat indices and the odometry position ``x + i y`` of that
        last return (a point on the object's surface: a cell's centre may lie off it, and a beam
        grazing a wall passes beside the centre of a wall cell). Cells no longer static leave the
        register once it has doubled in size."""
        register = self._register
        if register.shape[0] == 0:
            return register, self._hit[register]
        threshold = self._threshold(stamp)
        if register.shape[0] > self._prune_at:
            # the register keeps cells that have stopped being static until it has grown (the
            # result is the same: only those static now are returned)
            keep = self.key[register] >= threshold
            self._registered[register[~keep]] = False
            register = self._register = register[keep]
            self._prune_at = 2 * register.shape[0] + 256
        hit = self._hit_time[register]
        stale = register[(hit < before) & (hit >= since)]
        if stale.shape[0]:
            stale = stale[self.key[stale] >= threshold]
            if stale.shape[0]:
                return stale, self._hit[stale]
        return stale, self._hit[:0]

    def clear(self, xy):
        """Forget the evidence of the cells of the points ``xy`` (they have been seen free)."""
        if xy.shape[0]:
            self.clear_cells(self.cells(xy[:, 0], xy[:, 1]))

    def add_cells(self, cells, stamp, seconds, points=None):
        """Credit ``seconds`` of presence to the cells ``cells`` (:meth:`cells`; once per cell: a
        cell hit twice gets the same new key twice); ``points``: the returns (odom ``x + i y``)
        in them, remembered as each cell's last return."""
        flat = cells[2]
        if flat.shape[0] == 0 or seconds <= 0.0:
            return
        if points is not None:
            self._hit[flat] = points
            self._hit_time[flat] = stamp
        # ln(exp(k - t / tau) + seconds) + t / tau
        new = self.key[flat]
        np.logaddexp(new, stamp / self.cfg.time_constant + math.log(seconds), out=new)
        self.key[flat] = new
        # the cells that have just become static: those static now and not in the register (a cell
        # outside it holds a key below the threshold of some earlier time, and the threshold grows
        # with the stamps, which never decrease: LeaderTracker.update refuses an earlier one)
        fresh = flat[np.greater(new >= self._threshold(stamp), self._registered[flat])]
        if fresh.shape[0]:
            # each cell once (a cell hit by several returns appears several times; a few cells: as a list)
            fresh = list(dict.fromkeys(fresh.tolist()))
            self._registered[fresh] = True
            self._register = np.concatenate((self._register, np.array(fresh, np.intp)))
        if cells[0] is not None:
            self._mirror(cells)

    def add(self, xy, stamp, seconds):
        """Credit ``seconds`` of presence to the cells of the points ``xy`` (once per cell)."""
        if xy.shape[0]:
            self.add_cells(self.cells(xy[:, 0], xy[:, 1]), stamp, seconds, xy[:, 0] + 1j * xy[:, 1])
