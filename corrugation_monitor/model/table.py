"""A precomputed evaluator: unit-creepage growth spectra tabulated over speed and wheel load.

The growth rate is exactly ``xi0^2`` times a unit-creepage spectrum ``S(lambda; V, P0)`` (see
:mod:`.system`), so a table of ``S`` over a grid of speeds and wheel loads answers any creepage.
A query interpolates the spectrum bilinearly (in ``V`` and ``log P0``) on the model's own
wavelength grid, takes its maximum, refines it with a parabola in ``log lambda``, and evaluates
the growth rate there exactly. Contact
quantities (``a0``, ``k_H``, width, ``I_ad``) are closed forms and evaluated exactly. States
outside the table's range fall back to the direct model. The accuracy against the direct
evaluation is measured by the tests (see ``test/test_table.py``).

Finding the maximum of the interpolated spectrum does not need the whole interpolated
spectrum of every state (that costs ``len(grid)`` interpolations per state, most of a batch's
time). Within one table cell the interpolation is a convex combination of the cell's four
corner spectra, so a wavelength whose largest corner value falls short of some other
wavelength's smallest corner value cannot be the maximum anywhere in the cell.
:meth:`TabulatedModel.critical` keeps, per cell, the wavelengths that can (a dozen or two of
the 256, found once), and interpolates each state only at those, with the interpolation
formula itself. The maximum, its neighbours and so every output are the same numbers, bit
for bit, as the full interpolation gives (``test/test_table.py``):
one state alone (the node) or in a batch of thousands (the replay) gets the same answer.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .growth import CriticalSearch, parabolic_critical
from .system import BatchPrediction, CorrugationModel, Prediction, _as_states

FloatArray = NDArray[np.float64]


class TabulatedModel:
    """Same interface as :class:`CorrugationModel` for predictions, at a fraction of the cost.

    Args:
        model: the direct model (its configuration and wavelength grid are used).
        speed_range: (min, max) speeds of the table, m/s.
        load_range: (min, max) wheel loads of the table, N.
        speed_step: speed spacing, m/s.
        load_points: number of log-spaced wheel loads.
    """

    def __init__(
        self,
        model: CorrugationModel,
        speed_range: tuple[float, float] = (1.0, 120.0),
        load_range: tuple[float, float] = (10e3, 200e3),
        speed_step: float = 0.25,
        load_points: int = 13,
    ) -> None:
        self.model = model
        self.config = model.config
        self.grid = model.grid
        lo, hi = speed_range
        n_v = max(2, int(np.ceil((hi - lo) / speed_step)) + 1)
        self.speeds: FloatArray = np.linspace(lo, hi, n_v)
        self.log_loads: FloatArray = np.linspace(
            np.log(load_range[0]), np.log(load_range[1]), max(2, load_points)
        )
        loads = np.exp(self.log_loads)
        v, p = np.meshgrid(self.speeds, loads, indexing="ij")
        spectra = np.empty((n_v, loads.size, self.grid.size))
        for j in range(loads.size):  # one batch per load keeps memory modest
            spectra[:, j, :] = model.unit_rate(v[:, j, None], p[:, j, None], self.grid[None, :])
        self.spectra: FloatArray = spectra
        # Constants of the single-state path (_predict_single), as the batch path computes
        # them: numpy float64 scalars, so that every operation is the same IEEE operation.
        self._v_lo, self._v_hi = self.speeds[0], self.speeds[-1]
        self._v_step = self.speeds[1] - self.speeds[0]
        self._p_lo, self._p_hi = self.log_loads[0], self.log_loads[-1]
        self._p_step = self.log_loads[1] - self.log_loads[0]
        self._log_grid: FloatArray = np.log(self.grid)

    def covers(self, speed: FloatArray, load: FloatArray) -> NDArray[np.bool_]:
        """True where a state lies inside the table."""
        logp = np.log(load)
        return np.asarray(
            (speed >= self.speeds[0])
            & (speed <= self.speeds[-1])
            & (logp >= self.log_loads[0])
            & (logp <= self.log_loads[-1]),
            dtype=bool,
        )

    def unit_spectrum(self, speed: FloatArray, load: FloatArray) -> FloatArray:
        """Bilinearly interpolated unit-creepage spectra, shape (n, len(grid)); states must be
        inside the table."""
        fv = (speed - self.speeds[0]) / (self.speeds[1] - self.speeds[0])
        fp = (np.log(load) - self.log_loads[0]) / (self.log_loads[1] - self.log_loads[0])
        iv = np.clip(np.floor(fv).astype(np.intp), 0, self.speeds.size - 2)
        ip = np.clip(np.floor(fp).astype(np.intp), 0, self.log_loads.size - 2)
        tv = (fv - iv)[:, None]
        tp = (fp - ip)[:, None]
        s = self.spectra
        return np.asarray(
            (1 - tv) * ((1 - tp) * s[iv, ip] + tp * s[iv, ip + 1])
            + tv * ((1 - tp) * s[iv + 1, ip] + tp * s[iv + 1, ip + 1]),
            np.float64,
        )

    def _cells(
        self, speed: FloatArray, load: FloatArray
    ) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]:
        """Cell indices and in-cell coordinates, exactly as :meth:`unit_spectrum` uses them."""
        fv = (speed - self.speeds[0]) / (self.speeds[1] - self.speeds[0])
        fp = (np.log(load) - self.log_loads[0]) / (self.log_loads[1] - self.log_loads[0])
        iv = np.clip(np.floor(fv).astype(np.intp), 0, self.speeds.size - 2)
        ip = np.clip(np.floor(fp).astype(np.intp), 0, self.log_loads.size - 2)
        return iv, ip, fv - iv, fp - ip

    def _interpolate(
        self,
        iv: NDArray[np.intp],
        ip: NDArray[np.intp],
        tv: FloatArray,
        tp: FloatArray,
        j: NDArray[np.intp],
    ) -> FloatArray:
        """The interpolated unit spectrum of states (iv, ip, tv, tp) at grid indices ``j``
        (same shapes), computed with :meth:`unit_spectrum`'s expression, operation for
        operation, so the numbers are identical."""
        s = self.spectra
        return np.asarray(
            (1 - tv) * ((1 - tp) * s[iv, ip, j] + tp * s[iv, ip + 1, j])
            + tv * ((1 - tp) * s[iv + 1, ip, j] + tp * s[iv + 1, ip + 1, j]),
            np.float64,
        )

    def _candidates(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """Per table cell, the grid indices that can hold the maximum of the interpolated
        spectrum somewhere in the cell, ascending (padded with the last one), and how many.

        Inside a cell the interpolation is a convex combination of the four corner spectra,
        so at every point ``min_corners S_j <= S_j <= max_corners S_j``: index ``j`` can be
        the maximum only if its largest corner value reaches the largest smallest-corner
        value of any index. The margin covers the interpolation formula's rounding."""
        cached = getattr(self, "_candidate_cache", None)
        if cached is not None:
            return cached  # type: ignore[no-any-return]
        s = self.spectra
        m = self.grid.size
        c00, c01, c10, c11 = s[:-1, :-1], s[:-1, 1:], s[1:, :-1], s[1:, 1:]
        upper = np.maximum(np.maximum(c00, c01), np.maximum(c10, c11)).reshape(-1, m)
        least = np.minimum(np.minimum(c00, c01), np.minimum(c10, c11)).reshape(-1, m)
        lower = least.max(axis=1, keepdims=True)
        scale = np.maximum(np.abs(upper), np.abs(least)).max(axis=1)
        mask = upper >= lower - 1e-11 * scale[:, None]
        counts = mask.sum(axis=1).astype(np.intp)
        first = np.argsort(~mask, axis=1, kind="stable")[:, : int(counts.max())]
        slot = np.arange(first.shape[1])[None, :]
        last = first[np.arange(first.shape[0]), counts - 1][:, None]
        candidates = np.where(slot < counts[:, None], first, last).astype(np.intp)
        self._candidate_cache = (candidates, counts)
        return candidates, counts

    def critical(self, speed: FloatArray, load: FloatArray) -> CriticalSearch:
        """``find_critical(grid, unit_spectrum(speed, load), None)``, interpolating each
        state's spectrum only at its cell's candidate indices (see :meth:`_candidates`):
        the same maximum, neighbours and numbers, bit for bit; states must be inside the
        table."""
        n, m = speed.size, self.grid.size
        iv, ip, tv, tp = self._cells(speed, load)
        cell = iv * (self.log_loads.size - 1) + ip
        candidates, counts = self._candidates()
        k = counts[cell]
        order = np.argsort(k, kind="stable")
        k_sorted = k[order]
        idx = np.empty(n, dtype=np.intp)
        best = np.empty(n)
        # states in buckets of similar candidate counts, each padded to its largest
        width = 8
        start = 0
        while start < n:
            while width < k_sorted[start]:
                width *= 2
            stop = int(np.searchsorted(k_sorted, width, side="right"))
            rows = order[start:stop]
            cols = candidates[cell[rows], : min(width, candidates.shape[1])]
            values = self._interpolate(
                iv[rows, None], ip[rows, None], tv[rows, None], tp[rows, None], cols
            )
            pick = np.argmax(values, axis=1)  # first maximum: the lowest index, as np.argmax
            r = np.arange(rows.size)
            idx[rows] = cols[r, pick]
            best[rows] = values[r, pick]
            start = stop
        lo, hi = np.maximum(idx - 1, 0), np.minimum(idx + 1, m - 1)
        return parabolic_critical(
            self.grid,
            idx,
            self._interpolate(iv, ip, tv, tp, lo),
            best,
            self._interpolate(iv, ip, tv, tp, hi),
        )

    def predict(self, speed: float, load: float, creepage: float) -> Prediction:
        return self.predict_batch(speed, load, creepage).row(0)

    def predict_batch(
        self, speed: ArrayLike, load: ArrayLike, creepage: ArrayLike
    ) -> BatchPrediction:
        """As :meth:`CorrugationModel.predict_batch`, from the table where it covers the
        state, from the direct model elsewhere."""
        single = self._predict_single(speed, load, creepage)
        if single is not None:
            return single
        v, p, xi = _as_states(speed, load, creepage)
        n = v.size
        lam = np.empty(n)
        rate = np.empty(n)
        edge = np.zeros(n, dtype=bool)
        inside = self.covers(v, p)
        if inside.any():
            vi, pi = v[inside], p[inside]
            found = self.critical(vi, pi)
            # The rate is re-evaluated exactly at the tabulated maximum: at a maximum the
            # wavelength error enters only to second order.
            ok = found.grows
            exact = found.rate.copy()
            exact[ok] = self.model.unit_rate(vi[ok], pi[ok], found.wavelength[ok])
            lam[inside], rate[inside], edge[inside] = (
                found.wavelength,
                exact,
                found.at_window_edge,
            )
        outside = ~inside
        if outside.any():
            lam[outside], rate[outside], edge[outside] = self.model.unit_critical(
                v[outside], p[outside]
            )
        return self.model._assemble(v, p, xi, lam, rate, edge)

    def _predict_single(
        self, speed: ArrayLike, load: ArrayLike, creepage: ArrayLike
    ) -> BatchPrediction | None:
        """One valid state inside the table (the live node's case), else None.

        The same numbers as the batch path, bit for bit (``test/test_table_single.py``): the
        same interpolation expression over the same spectrum rows, the maximum by
        ``np.argmax`` over the fully interpolated row (the batch path's reference, see the
        module docstring), the parabola of :func:`.growth.parabolic_critical` written for one
        state with numpy float64 scalars, and the same exact re-evaluation and assembly.
        What it saves is numpy's per-call overhead on one-element arrays, which dominates a
        single state in the batch path.
        """
        v, p, xi = _scalar(speed), _scalar(load), _scalar(creepage)
        if v is None or p is None or xi is None:
            return None
        # What _as_states refuses (and NaN speed or load) takes the general path, which raises.
        if not (0.0 < v < math.inf and 0.0 < p < math.inf):
            return None
        if xi == math.inf or xi == -math.inf or abs(xi) >= 1.0:
            return None
        logp = np.log(p)
        if not (self._v_lo <= v <= self._v_hi and self._p_lo <= logp <= self._p_hi):
            return None
        fv = (v - self._v_lo) / self._v_step
        fp = (logp - self._p_lo) / self._p_step
        iv = min(max(int(math.floor(fv)), 0), self.speeds.size - 2)
        ip = min(max(int(math.floor(fp)), 0), self.log_loads.size - 2)
        tv = fv - iv
        tp = fp - ip
        s = self.spectra
        row = (1 - tv) * ((1 - tp) * s[iv, ip] + tp * s[iv, ip + 1]) + tv * (
            (1 - tp) * s[iv + 1, ip] + tp * s[iv + 1, ip + 1]
        )
        m = row.size
        idx = int(np.argmax(row))
        a, b, c = row[max(idx - 1, 0)], row[idx], row[min(idx + 1, m - 1)]
        if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
            return None
        edge = idx == 0 or idx == m - 1
        lam, rate = self.grid[idx], b
        if not edge:
            x_lo, x_mid = self._log_grid[idx - 1], self._log_grid[idx]
            denom = a - 2.0 * b + c
            h = x_mid - x_lo
            shift = 0.5 * h * (a - c) / denom if denom < 0.0 else 0.0
            shift = min(max(shift, -h), h)
            lam = np.exp(x_mid + shift)
            rate = b - 0.25 * (a - c) * shift / h
        grows = bool(rate > 0.0)
        v_a = np.array([v])
        p_a = np.array([p])
        if grows:
            # the exact rate at the tabulated maximum, as the batch path re-evaluates it
            rate_a = self.model.unit_rate(v_a, p_a, np.array([lam]))
            lam_a = np.array([lam])
        else:
            rate_a = np.array([rate])
            lam_a = np.array([math.nan])
        return self.model._assemble(
            v_a, p_a, np.array([xi]), lam_a, rate_a, np.array([edge and grows])
        )

    # Direct-model methods the adapters also need.
    def creepage_from_force(self, force: ArrayLike, load: ArrayLike) -> FloatArray:
        return self.model.creepage_from_force(force, load)

    def creepage_from_deceleration(self, deceleration: ArrayLike, load: ArrayLike) -> FloatArray:
        return self.model.creepage_from_deceleration(deceleration, load)


def _scalar(x: ArrayLike) -> float | None:
    """A Python float, numpy float64 scalar or one-element 1-D float64 array as a float."""
    if x.__class__ is float:
        return x
    if isinstance(x, np.ndarray):
        if x.shape == (1,) and x.dtype == np.float64:
            return float(x[0])
        return None
    if isinstance(x, (np.floating, int)) and not isinstance(x, bool):
        return float(x)
    return None
