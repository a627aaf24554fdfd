"""Error bars of a few runs of a driven bed: correlation time, block jackknife, packings pooled.

A run of the vibrated bed gives a time series per sample (the bed's total kinetic energy,
its centre-of-mass height) and binned moments per block of samples. Its error is sized by
the integrated autocorrelation time of those series (``studies.lab.autocorrelation``:
Sokal's estimator). The drive makes every series periodic in the drive's phase; that
deterministic part carries no sampling error (the samples sweep the phase), but it dominates
the raw autocorrelation and closes Sokal's window before the slow fluctuations do, so the
mean of each phase bin is removed first (``autocorrelation_time``).

Per run, each estimate gets a delete-one-block jackknife standard error over blocks several
times tau_int long (``block_jackknife``; for a mean of equal blocks it is exactly
std(block means) / sqrt(n_blocks)). Several packings (runs from different settled beds) are
pooled (``pool``): their mean, with two standard errors side by side, the one from the
spread of the packings' values, std(x_k, ddof=1) / sqrt(K), which sees both the temporal
noise and what the packing itself changes, and the one from the runs' block errors,
sqrt(sum se_k^2) / K, which sees only the temporal noise. ``Pooled.se`` is the larger of
the two: with a few packings the spread has few degrees of freedom and can come out small by
chance, and the block error cannot see the packing.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..lab.autocorrelation import integrated_autocorrelation_time

__all__ = ["phase_detrended", "autocorrelation_time", "block_samples", "block_groups",
           "block_jackknife", "Pooled", "pool", "z_score"]


def phase_detrended(x, phase, n_phase=32):
    """``x`` less the mean of its drive-phase bin (``n_phase`` equal bins of ``phase`` in
    [0, 1)): the series without its deterministic periodic part."""
    x = np.asarray(x, dtype=float).ravel()
    ph = np.asarray(phase, dtype=float).ravel()
    if ph.shape != x.shape:
        raise ValueError(f"phase: needs one value per sample ({x.size}), got {ph.size}")
    if int(n_phase) < 1:
        raise ValueError(f"n_phase: must be >= 1, got {n_phase}")
    if not np.all((ph >= 0) & (ph < 1)):
        raise ValueError("phase: every value must lie in [0, 1)")
    k = np.minimum((ph * int(n_phase)).astype(np.int64), int(n_phase) - 1)
    cnt = np.bincount(k, minlength=int(n_phase))
    mean = np.bincount(k, weights=x, minlength=int(n_phase)) / np.maximum(cnt, 1)
    return x - mean[k]


def autocorrelation_time(x, phase, dt, n_phase=32, c=5.0) -> float:
    """Integrated autocorrelation time [s] of ``x`` sampled every ``dt`` [s] at drive phases
    ``phase``: Sokal's tau_int (window c tau_int) of ``phase_detrended(x, phase)``. With
    ``n_phase`` = 1 it is the raw series' (only its mean removed)."""
    tau, _ = integrated_autocorrelation_time(phase_detrended(x, phase, n_phase), dt=dt, c=c)
    return tau


def block_samples(tau, dt, factor=5.0) -> int:
    """Samples per block of ``factor`` integrated autocorrelation times ``tau`` [s] at a
    sample every ``dt`` [s]: ceil(factor tau / dt), at least 1."""
    if not (math.isfinite(tau) and tau > 0):
        raise ValueError(f"tau: must be finite and > 0 s, got {tau}")
    if not dt > 0:
        raise ValueError(f"dt: must be > 0 s, got {dt}")
    if not factor > 0:
        raise ValueError(f"factor: must be > 0, got {factor}")
    return max(1, int(math.ceil(factor * tau / dt - 1e-9)))


def block_groups(n_units, units_per_block) -> list:
    """Indices of ``n_units`` consecutive units (samples, or blocks of samples) in
    floor(n_units / units_per_block) consecutive groups of near-equal size (the remainder
    spread over them, none dropped). ValueError when fewer than 2 groups fit."""
    n, k = int(n_units), int(units_per_block)
    if k < 1:
        raise ValueError(f"units_per_block: must be >= 1, got {units_per_block}")
    ng = n // k
    if ng < 2:
        raise ValueError(f"block_groups: {n} units hold {ng} block(s) of {k}; need at least 2 "
                         "(run longer or measure with shorter blocks)")
    return np.array_split(np.arange(n), ng)


def block_jackknife(estimate, n_blocks):
    """(estimate on all blocks, delete-one-block jackknife standard error).

    ``estimate(keep)`` returns a float or an array from the blocks where the boolean mask
    ``keep`` (length ``n_blocks``) is True. se^2 = (n - 1) / n sum_i (theta_(i) - mean)^2
    (Efron & Stein; Kuensch, Ann. Stat. 17, 1217 (1989) for blocks of a correlated series),
    NaN-aware per element."""
    nb = int(n_blocks)
    if nb < 2:
        raise ValueError(f"n_blocks: the jackknife needs at least 2 blocks, got {n_blocks}")
    full = np.asarray(estimate(np.ones(nb, dtype=bool)), dtype=float)
    loo = []
    for i in range(nb):
        keep = np.ones(nb, dtype=bool)
        keep[i] = False
        loo.append(np.asarray(estimate(keep), dtype=float))
    loo = np.array(loo)
    good = np.isfinite(loo)
    cnt = good.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(good, loo, 0.0).sum(axis=0) / cnt
        ss = np.where(good, (loo - mean) ** 2, 0.0).sum(axis=0)
        se = np.where(cnt >= 2, np.sqrt((cnt - 1) / cnt * ss), np.nan)
    if full.ndim == 0:
        return float(full), float(se)
    return full, se


@dataclasses.dataclass(frozen=True)
class Pooled:
    """A value pooled over K packings: the mean of the packings' values, the standard error
    from their spread and the one from their block errors (floats or per-bin arrays)."""
    mean: object
    se_spread: object
    se_block: object
    n: object

    @property
    def se(self):
        """The larger of the two standard errors (module docstring says why)."""
        return np.fmax(self.se_spread, self.se_block)


def pool(values, ses) -> Pooled:
    """Pool per-packing values (axis 0: the K packings) with their block standard errors.

    mean = mean_k x_k; se_spread = std(x_k, ddof=1) / sqrt(K); se_block = sqrt(sum_k se_k^2)
    / K (the standard error of the mean of K independent estimates). NaN entries (a bin
    empty in a run) are left out element by element; fewer than 2 values give NaN errors."""
    x = np.asarray(values, dtype=float)
    s = np.asarray(ses, dtype=float)
    if x.shape != s.shape or x.ndim < 1:
        raise ValueError(f"ses: must have the shape of values {x.shape}, got {s.shape}")
    good = np.isfinite(x) & np.isfinite(s)
    k = good.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(good, x, 0.0).sum(axis=0) / k
        ss = np.where(good, (x - mean) ** 2, 0.0).sum(axis=0)
        spread = np.where(k >= 2, np.sqrt(ss / np.maximum(k - 1, 1) / k), np.nan)
        block = np.where(k >= 1, np.sqrt(np.where(good, s * s, 0.0).sum(axis=0)) / k, np.nan)
    mean = np.where(k >= 1, mean, np.nan)
    if x.ndim == 1:
        return Pooled(float(mean), float(spread), float(block), int(k))
    return Pooled(mean, spread, block, k)


def z_score(a: Pooled, b: Pooled, which="se"):
    """(a - b) / sqrt(se_a^2 + se_b^2) with ``which`` of the two errors: "se" (the larger),
    "se_spread" or "se_block"."""
    if which not in ("se", "se_spread", "se_block"):
        raise ValueError(f"which: must be 'se', 'se_spread' or 'se_block', got {which!r}")
    sa, sb = getattr(a, which), getattr(b, which)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (np.asarray(a.mean) - np.asarray(b.mean)) / np.hypot(sa, sb)
