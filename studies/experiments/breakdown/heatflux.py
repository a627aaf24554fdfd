"""The heat flux of a vibrated bed separated from the drive-locked transport of energy.

The energy a bed carries upward through a height z, averaged over the drive's phase phi, is in
a steady state the dissipation above z (``q_balance`` of the local tests). It is not the heat
flux of kinetic theory: with the mean velocity U(z, phi) of the height and phase cell (the
bed's phase-locked motion; U_x = U_y = 0 in a box periodic in x and y), the lab-frame flux
splits per cell as (Irving & Kirkwood, J. Chem. Phys. 18, 817 (1950))

    J_z = q_z + U_z P_zz + (rho |U|^2 / 2 + 3 n T / 2) U_z,

where q_z = q_z^kin + q_z^coll is the flux of the peculiar energy (velocities c = u - U). The
kinetic part q_z^kin = sum (1/2) m |c|^2 c_z / V is ``StressObserver``'s; the engines book the
collisional part in the lab frame, r_z (dE_i - dE_j) / 2 per pair (``Sample.stress`` row
heat_z), and with dE_i = U . J + dE_i^pec for a pair sharing the cell's U (J the impulse on
i, r_z J_z the pair's booking in row stress_zz) the lab booking exceeds the peculiar one by
U_z times the collisional P_zz booking: q_z^coll = q_z^coll,lab - <U_z P_zz^coll>_phi.

``PhaseBookingObserver`` books the engine's collisional increments per interval between two
samples, by the interval's starting phase bin, so that <U_z P_zz^coll>_phi can be formed with
U_z at the interval's middle (the mean of the two phase bins' U_z; samples sit at the bins'
centres). ``heat_flux_columns`` returns per height bin the peculiar heat flux q_z, the
lab-frame total J_z (kinetic moments plus booking), the drive-locked part J_z - q_z, and
their standard errors over groups of blocks.
"""
from __future__ import annotations

import numpy as np

from ...lab.observers import BinnedObserver
from ...lab.stress import STRESS_MOMENTS, _central

__all__ = ["PhaseBookingObserver", "heat_flux_columns"]

_I = {k: i for i, k in enumerate(STRESS_MOMENTS)}


class PhaseBookingObserver(BinnedObserver):
    """Collisional booking increments (rows stress_zz [J s], stress_xx [J s], heat_z [J m])
    per block, phase bin of the interval's start and height bin of ``Sample.stress_edges``
    (which must equal ``edges``). Blocks hold ``block_samples`` intervals, as
    ``StressObserver``'s blocks hold samples, so the two group alike."""

    def __init__(self, edges, area, n_phase=8, block_samples=20, n_blocks=10):
        super().__init__(edges, area, n_phase, block_samples, n_blocks)
        self._blocks: list = []
        self._nint: list = []
        self._span: list = []      # summed interval durations of each block [s]
        self._prev = None          # (t, phase bin, booking) of the last sample

    def observe(self, sample):
        s = getattr(sample, "stress", None)
        if s is None:
            raise ValueError("PhaseBookingObserver: the engine books no stress (set "
                             "Options.stress_edges)")
        se = np.asarray(sample.stress_edges)
        if se.shape != self.edges.shape or not np.allclose(se, self.edges, rtol=0, atol=1e-12):
            raise ValueError("stress_edges of the engine differ from the observer's edges")
        s = np.array(s, dtype=float)
        p = min(int(float(sample.phase) * self.n_phase), self.n_phase - 1)
        if self._prev is not None:
            t0, p0, s0 = self._prev
            if not self._blocks or self._nint[-1] >= self.block_samples:
                self._blocks.append(np.zeros((self.n_phase,) + s.shape))
                self._nint.append(0)
                self._span.append(0.0)
            self._blocks[-1][p0] += s - s0
            self._nint[-1] += 1
            self._span[-1] += float(sample.t) - t0
        self._prev = (float(sample.t), p, s)

    def state_dict(self) -> dict:
        nz = self.edges.size - 1
        t, p, s = self._prev if self._prev is not None else (np.nan, -1, np.zeros((3, nz)))
        return {"edges": self.edges, "blocks": np.array(self._blocks).reshape(
                    (len(self._blocks), self.n_phase, 3, nz)),
                "nint": np.array(self._nint, dtype=np.int64), "span": np.array(self._span),
                "prev_t": np.array(t),
                "prev_p": np.array(p), "prev_s": np.asarray(s)}

    def load_state_dict(self, d) -> None:
        if not np.array_equal(np.asarray(d["edges"]), self.edges):
            raise ValueError("load_state_dict: the saved observer has other edges")
        self._blocks = [np.array(b) for b in d["blocks"]]
        self._nint = [int(k) for k in d["nint"]]
        self._span = [float(k) for k in d["span"]]
        self._prev = (None if int(d["prev_p"]) < 0 else
                      (float(d["prev_t"]), int(d["prev_p"]), np.array(d["prev_s"])))

    def blocks(self):
        """(booking increments (blocks, phase, 3, height), block durations [s])."""
        nz = self.edges.size - 1
        return (np.array(self._blocks).reshape((len(self._blocks), self.n_phase, 3, nz)),
                np.array(self._span))


def _flux(moments, booking, vol, duration, nsamp):
    """(q_z, J_z) [W/m^2] per height from summed stress moments (height, phase, moment) and
    booking increments (phase, 3, height) over ``duration`` [s] and ``nsamp`` samples."""
    c = moments[..., _I["count"]]
    M = moments[..., _I["mass"]]
    with np.errstate(invalid="ignore", divide="ignore"):
        Uz = np.where(c >= 2, moments[..., _I["pz"]] / np.where(M > 0, M, 1.0), 0.0)
    q_kin = _central(moments)[2].sum(axis=1) / (nsamp * vol)
    J_kin = 0.5 * moments[..., _I["s3z"]].sum(axis=1) / (nsamp * vol)
    # U_z at the middle of each booking interval (phase bins p and p + 1, cyclic)
    Um = 0.5 * (Uz + np.roll(Uz, -1, axis=1))                       # (height, phase)
    heat_lab = booking[:, 2, :].sum(axis=0) / (vol * duration)
    work = (booking[:, 0, :].T * Um).sum(axis=1) / (vol * duration)
    q = q_kin + heat_lab - work
    return q, J_kin + heat_lab


def heat_flux_columns(stress_obs, booking_obs, groups=None) -> dict:
    """Per height bin of the observers' edges: ``q_z_pec`` (the peculiar heat flux),
    ``J_z_lab`` (the lab-frame energy flux), ``q_z_drive`` (J_z_lab - q_z_pec, the
    drive-locked transport) [W/m^2], each with ``_se`` over ``groups`` groups of blocks
    (default the stress observer's ``n_blocks``). The two observers must have been fed the
    same samples with the same edges, phase bins and block size."""
    sd = stress_obs.state_dict()
    mom = np.asarray(sd["blocks"], float)                  # (blocks, height, phase, moments)
    nsamp = np.asarray(sd["nsamp"], float)
    book, span = booking_obs.blocks()
    if len(mom) == 0 or len(book) == 0:
        raise RuntimeError("heat_flux_columns: no block observed yet")
    vol = stress_obs.area * np.diff(stress_obs.edges)

    def one(sm, sb):
        return _flux(mom[sm].sum(0), book[sb].sum(0), vol, span[sb].sum(), nsamp[sm].sum())

    q, J = one(slice(None), slice(None))
    out = {"q_z_pec": q, "J_z_lab": J, "q_z_drive": J - q}
    # groups: consecutive blocks of both observers (the booking's block k ends one sample
    # after the stress observer's block k: the same stretch of the run to one interval)
    nb = min(len(mom), len(book))
    ng = min(int(groups or stress_obs.n_blocks), nb)
    if ng >= 2:
        per = [one(g, g) for g in np.array_split(np.arange(nb), ng)]
        for k, a in (("q_z_pec", [p[0] for p in per]), ("J_z_lab", [p[1] for p in per]),
                     ("q_z_drive", [p[1] - p[0] for p in per])):
            out[k + "_se"] = np.std(np.array(a), axis=0, ddof=1) / np.sqrt(ng)
    else:
        for k in ("q_z_pec", "J_z_lab", "q_z_drive"):
            out[k + "_se"] = np.full(vol.size, np.nan)
    return out
