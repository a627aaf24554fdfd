"""The breakdown map's figures: maps over (e, N_L) of each error with the 10% and 20% contours,
the boundary curves N_L*(e) with error bars, and ED profiles against every closure set."""
from __future__ import annotations

import numpy as np

from .study import PAPER_POINT, _kinetic_tables, map_bed

__all__ = ["plot_maps", "plot_boundaries", "plot_profiles"]


def _panel(ax, t, col, title, vmax=1.0, contours=True):
    es = sorted(set(t["restitution"]))
    Ls = sorted(set(t["layers"]))
    grid = np.full((len(es), len(Ls)), np.nan)
    for _, r in t.iterrows():
        grid[es.index(r["restitution"]), Ls.index(r["layers"])] = r[col]
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=0, vmax=vmax,
                   extent=(-0.5, len(Ls) - 0.5, -0.5, len(es) - 0.5))
    if contours and np.isfinite(grid).sum() >= 4 and len(es) >= 2 and len(Ls) >= 2:
        try:
            cs = ax.contour(np.arange(len(Ls)), np.arange(len(es)), grid, levels=[0.1, 0.2],
                            colors=["w", "r"], linewidths=1.5)
            ax.clabel(cs, fmt={0.1: "10%", 0.2: "20%"}, fontsize=7)
        except (ValueError, TypeError):
            pass
    if PAPER_POINT[0] in es and PAPER_POINT[1] in Ls:
        ax.plot(Ls.index(PAPER_POINT[1]), es.index(PAPER_POINT[0]), "r*", ms=12,
                label="paper's bed")
    ax.set_xticks(range(len(Ls)), [f"{L:g}" for L in Ls])
    ax.set_yticks(range(len(es)), [f"{e:g}" for e in es])
    ax.set_xlabel("depth N_L")
    ax.set_ylabel("restitution e")
    ax.set_title(title, fontsize=8)
    return im


def plot_maps(table, path, drive=None):
    """Maps over (e, N_L) at one drive (default the first): a row per closure set with err_T,
    err_n, err_eos, err_q, err_gamma (colour clipped at 1; 10% white and 20% red contours),
    and a row of the case's own figures (T/Ek, T_local/Ek, Kn at mid-bed, nu t_contact,
    TC-elastic fraction); the paper's bed starred."""
    from ...figures import save_figure, subplots
    t = table[(table["engine"] == "ed_bed") & table["closure"].notna()]
    if len(t) == 0:
        raise ValueError("no ED rows to map")
    drive = drive or list(dict.fromkeys(t["drive"]))[0]
    t = t[t["drive"] == drive]
    closures = list(dict.fromkeys(t["closure"]))
    errs = [q for q in ("err_T", "err_n", "err_eos", "err_q", "err_gamma") if q in t]
    own = [("T/Ek", 1.0), ("T_local/Ek", 1.0), ("Kn_mid", 1.0), ("nu_tcontact", 1.0),
           ("tc_fraction", 0.05)]
    ncol = max(len(errs), len(own))
    fig, axes = subplots(len(closures) + 1, ncol, figsize=(2.9 * ncol, 2.5 * (len(closures) + 1)),
                         squeeze=False, constrained_layout=True)
    im = None
    for i, c in enumerate(closures):
        for j, q in enumerate(errs):
            im = _panel(axes[i][j], t[t["closure"] == c], q, f"{c}: {q}")
    one = t.drop_duplicates(["restitution", "layers"])
    for j, (q, vmax) in enumerate(own):
        if q in one:
            _panel(axes[-1][j], one, q, f"{q} (0..{vmax:g})", vmax=vmax, contours=False)
    if im is not None:
        fig.colorbar(im, ax=axes[:-1], label="relative L2 error (clipped at 1)")
    fig.suptitle(f"{drive}: kinetic theory against event-driven hard spheres")
    return save_figure(fig, path)


def plot_boundaries(bounds, path):
    """Deep-side N_L*(e) with error bars, per drive and closure set, for err_T and err_n at 10%
    (solid) and 20% (dashed); open markers where the error stays below the level to the
    deepest bed measured (a lower bound)."""
    from ...figures import save_figure, subplots
    b = bounds[bounds["error"].isin(["err_T", "err_n"]) & (bounds["side"] == "deep")]
    if len(b) == 0:
        raise ValueError("no boundaries to draw")
    drives = list(dict.fromkeys(b["drive"]))
    fig, axes = subplots(1, len(drives), figsize=(5 * len(drives), 4), squeeze=False,
                         constrained_layout=True)
    for ax, d in zip(axes[0], drives):
        for (c, q, lev), g in b[b["drive"] == d].groupby(["closure", "error", "level"]):
            g = g.sort_values("restitution")
            crossed = g["kind"] == "crossed"
            line = ax.errorbar(g["restitution"][crossed], g["layers_star"][crossed],
                               yerr=g["layers_star_se"][crossed].fillna(0), marker="o", ms=3,
                               ls="-" if lev == 0.1 else "--", label=f"{c} {q} {lev:.0%}")
            beyond = g["kind"] == "beyond"
            ax.plot(g["restitution"][beyond], g["layers_star"][beyond], "^", mfc="none",
                    color=line[0].get_color(), ms=5)
        ax.plot(*PAPER_POINT, "r*", ms=12, label="paper's bed")
        ax.set_yscale("log")
        ax.set_xlabel("restitution e")
        ax.set_ylabel("N_L* (error crosses the level)")
        ax.set_title(d, fontsize=9)
        ax.legend(fontsize=5, ncol=2)
    return save_figure(fig, path)


def plot_profiles(cases, path):
    """ED profiles n(z), T(z) (bands: 2 SE) against every closure set's, one column per case;
    ``cases``: list of (config, profile table)."""
    from ...figures import save_figure, subplots
    if not cases:
        raise ValueError("no profiles to draw")
    fig, axes = subplots(2, len(cases), figsize=(3.4 * len(cases), 6), squeeze=False,
                         constrained_layout=True)
    for j, (c, prof) in enumerate(cases):
        bed = map_bed(c["restitution"], c["layers"], c["drive"])
        z = prof["z"].to_numpy(float) / bed.diameter
        for i, (q, se) in enumerate((("n_density", None), ("T", "T_se"))):
            ax = axes[i][j]
            y = prof[q].to_numpy(float)
            ax.plot(z, y, "k-", lw=1.5, label="ED")
            if se:
                e2 = 2 * prof[se].to_numpy(float)
                ax.fill_between(z, y - e2, y + e2, color="0.7")
            for name, kin in _kinetic_tables(bed).items():
                if len(kin) < 2 or "T" not in kin:
                    continue
                zk = (kin["z"].to_numpy(float) + bed.radius) / bed.diameter
                yk = (kin["T"] if q == "T" else 6 * kin["eta"] / (np.pi * bed.diameter ** 3))
                ax.plot(zk, yk.to_numpy(float), lw=1, label=name)
            top = z[np.nonzero(prof["n_density"].to_numpy(float) > 0.01 * np.nanmax(prof["n_density"]))[0][-1]]
            ax.set_xlim(0, top)
            # a closure's runaway T in the rarefied top would squash the ED profile
            ax.set_ylim(0, 1.6 * np.nanmax(y))
            ax.set_xlabel("z / d")
            ax.set_ylabel("n [1/m^3]" if i == 0 else "T [J]")
            ax.set_title(f"e={c['restitution']:g}, N_L={c['layers']:g}", fontsize=9)
        axes[0][j].legend(fontsize=6)
    return save_figure(fig, path)
