"""Kinetic theory against the stored event-driven references: errors and their standard
errors (:func:`compare`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .cases import DEFAULT_DIR, MASK_FRACTION, SEARCH_FRACTION, reference_bed
from .measurement import _case_of, load

__all__ = ["compare", "profile_errors", "l2_error"]


def l2_error(q, qk, q_se=None):
    """Relative L2 error sqrt(sum (qk - q)^2 / sum q^2) and its linearly propagated standard
    error from the independent per-bin errors ``q_se`` of the reference q (NaN without)."""
    q, qk = np.asarray(q, float), np.asarray(qk, float)
    diff = np.linalg.norm(qk - q)
    norm = np.linalg.norm(q)
    err = diff / norm
    if q_se is None:
        return float(err), np.nan
    se = np.asarray(q_se, float)
    grad = -((qk - q) / diff if diff > 0 else 0.0) / norm - err * q / norm ** 2
    return float(err), float(np.sqrt(np.sum((grad * se) ** 2)))


def _kinetic_on(z_ed, kin, radius):
    """Kinetic n and T interpolated to ED's heights (kinetic heights shifted up by R)."""
    zk = kin["z"].to_numpy(float) + radius
    o = np.argsort(zk)
    zk = zk[o]
    n = np.interp(z_ed, zk, kin["n"].to_numpy(float)[o], left=0.0, right=0.0)
    T = np.interp(z_ed, zk, kin["T"].to_numpy(float)[o])
    return n, T


def profile_errors(prof, kin, radius, groups=None, n_boot=200, seed=0):
    """Errors of a kinetic profile ``kin`` (columns z from the floor, n [m^-3], T [J]) against
    an ED reference ``prof``: dict of err_T, err_n, their linear SEs and (with ``groups``)
    standard errors (``err_*_se``: resampling ED's groups when ``groups`` are given, which keeps
    the correlation between bins, else the linear propagation; ``err_*_se_indep``: linear,
    bins independent), and the kinetic T minimum over the heights where ED's n exceeds 1% of
    its maximum (NaN when the lowest kinetic T there is at the top)."""
    z = prof["z"].to_numpy(float)
    n = prof["n"].to_numpy(float)
    mask = (n > MASK_FRACTION * np.nanmax(n)) & np.isfinite(prof["T"].to_numpy(float))
    nk, Tk = _kinetic_on(z[mask], kin, radius)
    out = {}
    for q, qk in (("T", Tk), ("n", nk)):
        e, se = l2_error(prof[q].to_numpy(float)[mask], qk, prof[q + "_se"].to_numpy(float)[mask])
        out[f"err_{q}"], out[f"err_{q}_se_indep"], out[f"err_{q}_se"] = e, se, se
        if groups is not None:
            G = groups.pivot(index="group", columns="z", values=q).to_numpy(float)[:, mask]
            rng = np.random.default_rng(seed)
            errs = [l2_error(np.nanmean(G[rng.integers(0, len(G), len(G))], axis=0), qk)[0]
                    for _ in range(n_boot)]
            out[f"err_{q}_se"] = float(np.nanstd(errs, ddof=1))
    # n averaged over one diameter (running mean of both profiles on ED's bins): the layering
    # of the spheres over a flat floor modulates ED's n within a diameter, which no
    # hydrodynamic density resolves
    dz = float(np.median(np.diff(z)))
    w = max(1, int(round(2 * radius / dz)))
    nk_all, _ = _kinetic_on(z, kin, radius)
    smooth = lambda a: np.convolve(np.nan_to_num(a), np.ones(w) / w, mode="same")  # noqa: E731
    nd, nkd = smooth(n)[mask], smooth(nk_all)[mask]
    out["err_n_d"] = l2_error(nd, nkd)[0]
    out["err_n_d_se"] = np.nan
    if groups is not None:
        G = groups.pivot(index="group", columns="z", values="n").to_numpy(float)
        rng = np.random.default_rng(seed)
        errs = [l2_error(smooth(np.nanmean(G[rng.integers(0, len(G), len(G))], axis=0))[mask],
                         nkd)[0] for _ in range(n_boot)]
        out["err_n_d_se"] = float(np.nanstd(errs, ddof=1))
    # the kinetic minimum of T over ED's searched range, on a fine grid
    wide = (n > SEARCH_FRACTION * np.nanmax(n)) & prof["T_se"].notna().to_numpy()
    zf = np.linspace(z[mask].min(), z[wide].max(), 400)
    _, Tf = _kinetic_on(zf, kin, radius)
    i = int(np.argmin(Tf))
    top = zf[-1] - 0.25 * (prof["z"].diff().median() if len(prof) > 1 else 0.0)
    out["z_Tmin_kin"] = float(zf[i]) if 0 < i and zf[i] < top else np.nan
    return out


def compare(closure="lun", table_dir=DEFAULT_DIR, cases=None, n_boot=200, **solve_options):
    """Kinetic theory with ``closure`` (any name ``kinetic.solve`` takes, or a Closure) against
    every stored ED reference: one row per case.

    Columns: case, e, layers, N, asserted, closure, status (kinetic's outcome, or the name of
    the exception it raised), message, err_T, err_n (relative L2 errors where ED's n > 5% of
    its maximum), err_*_se (group bootstrap), err_*_se_indep (linear, bins independent),
    err_n_d and its SE (n of both averaged over one diameter first: the layering), z_Tmin_ed,
    z_Tmin_ed_se (NaN when ED has no minimum), z_Tmin_kin, dz_Tmin_d (their distance in
    diameters), floor_power_ed, J_kin (kinetic floor flux) [W/m^2], floor_ratio = ED / kinetic,
    T_bed_ed, tc_fraction.

    Comparison (``compare``). The kinetic theory's z = 0 is the floor, where the lowest centres sit
    at z = R: its heights are shifted up by R before comparing (as ``studies.breakdown``), and its
    profile is interpolated linearly to ED's bin centres (outside its range n = 0 and T its
    value at the nearer end). On the heights where ED's n exceeds 5% of its
    maximum, the relative L2 error of q in {T, n} is

        err_q = sqrt(sum (q_kin - q_ED)^2 / sum q_ED^2),

    and its standard error ``err_*_se`` is the spread of err over resamplings of ED's groups (the
    bootstrap keeps the correlation between bins: the bed's temperature fluctuates as a whole, so
    neighbouring bins move together and the independent-bin figure is 2-6x too small);
    ``err_*_se_indep`` is the linear propagation from ED's per-bin standard errors with the bins
    taken as independent:
    d err / d q_i = -((q_kin,i - q_i) / ||q_kin - q|| + err q_i / ||q||) / ||q||.
    A temperature minimum is searched over the heights where ED's n exceeds 1% of its maximum
    (``temperature_minimum``), for ED and for the kinetic profile alike.
    """
    import kinetic
    table_dir = Path(table_dir)
    summary = pd.read_csv(table_dir / "summary.csv")
    names = list(summary["case"]) if cases is None else [
        c if isinstance(c, str) else c.name for c in cases]
    cname = closure if isinstance(closure, str) else getattr(closure, "name", str(closure))
    rows = []
    for name in names:
        prof, groups, s = load(name, table_dir)
        case = _case_of(s)
        bed = reference_bed(case)
        row = {"case": name, "e": case.restitution, "layers": case.layers, "N": int(s["N"]),
               "asserted": case.asserted, "closure": cname}
        try:
            kin = kinetic.solve(**bed.kinetic_inputs(), closure=closure, **solve_options)
            st = kin.attrs.get("status")
            row["status"] = getattr(st, "name", str(st))
            row["message"] = kin.attrs.get("message", "")
        except ValueError:
            raise  # a bad closure name or input is the caller's error, not an outcome
        except Exception as exc:  # noqa: BLE001 - any numerical failure is an outcome here
            kin = None
            row["status"], row["message"] = type(exc).__name__, str(exc)
        if kin is not None and len(kin) >= 2 and np.all(np.isfinite(kin["T"].to_numpy(float))):
            row.update(profile_errors(prof, kin, bed.radius, groups, n_boot=n_boot))
            row["J_kin"] = float(kin.attrs.get("J_bottom", np.nan))
        else:
            row.update({k: np.nan for k in ("err_T", "err_T_se", "err_T_se_indep", "err_n",
                                            "err_n_se", "err_n_se_indep", "err_n_d", "err_n_d_se",
                                            "z_Tmin_kin", "J_kin")})
        row["z_Tmin_ed"], row["z_Tmin_ed_se"] = s["z_Tmin"], s["z_Tmin_se"]
        row["dz_Tmin_d"] = abs(row["z_Tmin_kin"] - s["z_Tmin"]) / bed.diameter
        row["floor_power_ed"], row["floor_power_ed_se"] = s["floor_power"], s["floor_power_se"]
        row["floor_ratio"] = s["floor_power"] / row["J_kin"]
        row["T_bed_ed"], row["tc_fraction"] = s["T_bed"], s["tc_fraction"]
        rows.append(row)
    return pd.DataFrame(rows)
