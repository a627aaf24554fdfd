"""Where kinetic theory breaks down: event-driven hard spheres against every closure set over
restitution e, depth N_L and drive.

Axes (``MAP``): e in {0.99, 0.95, 0.9, 0.8, 0.7, 0.5, 0.25}; depth N_L = N d^2 / (Lx Ly) in
{0.5, 1, 2, 4, 8, 16, 32.4} (32.4: the paper's 1440 spheres); drives A = 1 mm at 50 and 100 Hz
and at 22.3 Hz (Gamma = 2, the bed thrown as a whole). Spheres, box and floor are the paper's
(``PaperBed(n=..., restitution=...)``), smooth and frictionless, elastic floor.

Each case (``measure_case``, cached by ``studies.lab.cache``) starts from a loose lattice gas
(``PaperBed.gas_state``; a monolayer poured at rest bounces for ever without a pair collision), runs a
transient, then extends its statistics window until it holds ``groups_target`` groups of
``tau_factor`` integrated autocorrelation times of the bed's kinetic energy (period means,
``studies.lab.autocorrelation``), or until ``max_duration`` or the wall cap (``capped`` in
the row). t_c of the TC rule (Luding & McNamara, Granular Matter 1, 113 (1998)): the first of
``TC_LADDER`` (1e-6 s first, as the event-driven references of the kinetic check) at which the
bed runs without an event storm; the fraction of collisions it made elastic is reported.

Per case and closure set (``case_rows``): relative L2 errors of T(z) and n(z) (bins where ED's
n exceeds 5% of its maximum; kinetic heights shifted up by R) with their SE from a bootstrap
over the groups; T/Ek and T_local/Ek; the Knudsen number lambda / (T / m g) (Enskog mean free
path 1 / (sqrt 2 pi d^2 n g0)) at the floor and at mid-bed; ``dense_fraction``, the share of
the spheres where eta averaged over one diameter exceeds 0.6 (near random close packing,
where the closures' g0 diverge); the pair collision frequency times
the Hertz contact time at the mean relative thermal speed 4 sqrt(T / (pi m)); the local tests
of the constitutive relations at the measured n, T: equation of state (``err_eos``: P_zz
against n T Z of the closure; P_zz from the momentum balance, the weight above less the
phase-locked momentum flux, and from the engine's stress booking when present), heat flux
(``err_q``: the energy flux through each height, from the dissipation above it, against
-kappa dT/dz - mu dn/dz), cooling (``err_gamma``). ``boundaries``: the depth N_L*(e) where
each error first crosses 10% and 20%, interpolated in log N_L, with its SE.
"""
from __future__ import annotations

import dataclasses
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from ...bed import PaperBed
from ...cli import executor_from, study_parser
from ...compare import closure_sets
from ...lab.autocorrelation import integrated_autocorrelation_time, period_means
from ...lab.cache import CaseCache, code_hash, sweep, versions
from ...lab.driver import run as drive
from ...lab.fields import ProfileObserver
from ...lab.storage import write_json, write_table
from ...lab.stress import StressObserver
from .heatflux import PhaseBookingObserver, heat_flux_columns

__all__ = ["MAP", "QUICK", "DEM_SUBSET", "DRIVES", "TC_LADDER", "layers_to_n", "map_bed",
           "case_config", "measure_case", "case_rows", "crossing", "boundaries", "first_broken",
           "agreement", "breakdown", "main"]

#: drives: name -> (A [m], f [Hz]); Gamma = A (2 pi f)^2 / g = 10.1, 40.2, 2.00
DRIVES = {"A1mm_f50": (0.001, 50.0), "A1mm_f100": (0.001, 100.0), "A1mm_f22.3": (0.001, 22.3)}
RESTITUTIONS = (0.99, 0.95, 0.9, 0.8, 0.7, 0.5, 0.25)
DEPTHS = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.4)
MAP = {"restitution": RESTITUTIONS, "layers": DEPTHS, "drives": tuple(DRIVES)}
QUICK = {"restitution": (0.95, 0.5), "layers": (1.0, 4.0), "drives": ("A1mm_f50",)}
#: ED against DEM (frictionless softdem against smooth ED) at one drive
DEM_SUBSET = {"restitution": (0.95, 0.8, 0.5, 0.25), "layers": (1.0, 4.0, 16.0, 32.4),
              "drives": ("A1mm_f50",)}
#: t_c of the TC rule tried in turn [s] (None: the Hertz duration, ed_bed's default)
TC_LADDER = (1e-6, 1e-5, 1e-4, None)
PAPER_POINT = (0.25, 32.4)         # the paper's e and depth
MASK_FRACTION = 0.05
#: shortest statistics window [s] of a case that enters the boundaries (a capped deep bed whose
#: transient used up the wall cap has a window of a few periods)
MIN_WINDOW = 2.0
#: the raw profiles written beside the table (``profiles.parquet``), per case
PROFILE_COLUMNS = ("z", "n_density", "n_density_se", "eta", "T", "T_se", "Tz", "Tz_se", "T_local",
                   "Ek", "Ekz", "gamma", "gamma_se", "P_zz_kin", "P_zz_kin_se", "q_z_kin",
                   "q_z_kin_se", "P_zz", "q_z", "q_z_pec", "q_z_pec_se", "J_z_lab", "q_z_drive",
                "q_z_coll")


def layers_to_n(layers, bed=PaperBed()) -> int:
    """N = round(N_L Lx Ly / d^2), at least 1."""
    if not layers > 0:
        raise ValueError(f"layers: must be > 0, got {layers}")
    return max(1, int(round(layers * bed.area / bed.diameter ** 2)))


def map_bed(e, layers, drive, youngs_modulus=None) -> PaperBed:
    """The paper's spheres, box and elastic floor; N from the depth, restitution e, smooth.
    ``youngs_modulus`` [Pa] (default the paper's 1e8) sets E and G together (G = E as the
    paper's table prints), the stiffness axis of the soft spheres."""
    if drive not in DRIVES:
        raise ValueError(f"drive: must be one of {sorted(DRIVES)}, got {drive!r}")
    A, f = DRIVES[drive]
    stiff = {}
    if youngs_modulus is not None:
        E = float(youngs_modulus)
        if not (math.isfinite(E) and E > 0):
            raise ValueError(f"youngs_modulus: must be a finite number > 0 Pa, got {youngs_modulus}")
        stiff = {"youngs_modulus": E, "shear_modulus": E}
    return PaperBed(amplitude=A, frequency=f, n=layers_to_n(layers), restitution=float(e),
                    friction=0.0, floor_restitution=1.0, floor_friction=0.0, **stiff)


def _config_bed(config) -> PaperBed:
    return map_bed(config["restitution"], config["layers"], config["drive"],
                   config.get("youngs_modulus"))


@dataclasses.dataclass(frozen=True)
class Statistics:
    """How long a case is measured: simulated seconds [s] and the wall cap [s]."""
    transient: float = 3.0
    min_duration: float = 20.0
    max_duration: float = 200.0
    wall_cap: float = 600.0
    tau_factor: float = 5.0
    groups_target: int = 20
    groups_min: int = 10
    max_groups: int = 40
    block_seconds: float = 0.2
    n_phase: int = 8
    bin_width_d: float = 0.25       # height bins in diameters
    z_max: float = 0.6              # [m]

    def __post_init__(self):
        for name in ("transient", "min_duration", "max_duration", "wall_cap", "tau_factor",
                     "block_seconds", "bin_width_d", "z_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0 and (v > 0 or name == "transient")):
                raise ValueError(f"Statistics.{name}: must be a finite number > 0, got {v}")
        if self.max_duration < self.min_duration:
            raise ValueError(f"Statistics.max_duration: must be >= min_duration "
                             f"{self.min_duration}, got {self.max_duration}")
        if not 2 <= self.groups_min <= self.groups_target <= self.max_groups:
            raise ValueError("Statistics.groups_min/groups_target/max_groups: need 2 <= min <= "
                             f"target <= max, got {self.groups_min}, {self.groups_target}, "
                             f"{self.max_groups}")


QUICK_STATISTICS = Statistics(transient=1.0, min_duration=4.0, max_duration=8.0, wall_cap=40.0,
                              groups_target=10, groups_min=5, max_groups=20)


def case_config(e, layers, drive, engine="ed_bed", stats=Statistics(), seed=0, tc=None,
                youngs_modulus=None) -> dict:
    """The JSON-able configuration of one case (the key of the case cache). ``tc`` [s] fixes
    the TC rule's t_c of a hard-sphere engine (no ladder: an event storm fails the case);
    ``youngs_modulus`` [Pa] stiffens the spheres (``map_bed``), and softdem's time step then
    follows the Hertz contact time, dt = dt_paper (E / 1e8 Pa)^(-2/5) (``_dem_time_step``)."""
    map_bed(e, layers, drive, youngs_modulus)
    c = {"kind": "breakdown", "restitution": float(e), "layers": float(layers),
         "drive": drive, "engine": engine, "seed": int(seed),
         "statistics": dataclasses.asdict(stats)}
    if tc is not None:
        if not (isinstance(tc, (int, float)) and math.isfinite(tc) and tc > 0):
            raise ValueError(f"tc: must be a finite number > 0 s, got {tc!r}")
        c["tc"] = float(tc)
    if youngs_modulus is not None:
        c["youngs_modulus"] = float(youngs_modulus)
    return c


def _has_option(engine, name) -> bool:
    """Whether the engine's Options carry the field ``name`` (``tc``: the TC rule of the
    hard-sphere engines; ``dt``: a time step, the soft-sphere engines)."""
    from ...lab.protocol import engine as registered
    return name in {f.name for f in dataclasses.fields(registered(engine).module.Options)}


def _has_tc_rule(engine) -> bool:
    """Whether the engine's Options carry the TC rule's t_c (the hard-sphere engines)."""
    return _has_option(engine, "tc")


def _dem_time_step(bed: PaperBed) -> float:
    """softdem's step [s] for ``bed``: its default step for the paper's stiffness (E = 1e8 Pa),
    scaled by the Hertz contact time's E^(-2/5) (Johnson, Contact Mechanics, eq. 11.47), so
    that every stiffness resolves a contact with the same number of steps."""
    import softdem
    paper = dataclasses.replace(bed, youngs_modulus=PaperBed.youngs_modulus,
                                shear_modulus=PaperBed.shear_modulus)
    scene = paper.softdem_scene()
    # softdem.Options.dt's default: 0.2 Rayleigh times, or the contact damping's bound
    dt = min(0.2 * scene.rayleigh_time(), softdem.contact.damping_time_step(scene))
    return dt * (bed.youngs_modulus / PaperBed.youngs_modulus) ** -0.4


def _engine_options(engine, edges, tc, dt=None):
    """The engine's Options booking dissipation (and stress, when it can) on ``edges``."""
    from ...lab.protocol import engine as registered
    mod = registered(engine).module
    names = {f.name for f in dataclasses.fields(mod.Options)}
    kw = {"dissipation_edges": tuple(map(float, edges))}
    if "stress_edges" in names:
        kw["stress_edges"] = tuple(map(float, edges))
    if "tc" in names:                # a hard-sphere engine's TC rule
        kw["tc"] = tc
    if "overlap_bound" in names:     # a soft-sphere engine: the sweeps' bound (studies.lab.measurement)
        kw["overlap_bound"] = 0.25
    if dt is not None and "dt" in names:
        kw["dt"] = float(dt)
    return mod.Options(**kw)


def _measure_once(bed, engine, st: Statistics, tc, seed, wall0, dt=None):
    edges = bed.edges(st.bin_width_d * bed.diameter, st.z_max)
    scene, state = bed.gas_state(engine, seed)
    from ...lab.protocol import engine as registered
    options = _engine_options(engine, edges, tc, dt)
    with warnings.catch_warnings():
        # softdem warns on a step above its Rayleigh bound, which the stiffness axis sets on
        # purpose (the contact time, not the Rayleigh time, limits a frictionless contact)
        warnings.filterwarnings("ignore", message=".*dt.*", category=RuntimeWarning)
        sim = registered(engine).simulation(scene, state, options)
    books = getattr(options, "stress_edges", None) is not None
    period, nph = bed.period, st.n_phase
    interval = period / nph
    shift = 0.5 / nph - (bed.phase / (2 * np.pi)) % 1.0
    first = (np.ceil(st.transient * bed.frequency - shift) + shift) * period
    bp = max(1, int(round(st.block_seconds * bed.frequency)))
    obs = ProfileObserver(edges, bed.area, n_phase=nph, block_samples=nph * bp, n_blocks=st.groups_min)
    sobs = StressObserver(edges, bed.area, n_phase=nph, block_samples=nph * bp, n_blocks=st.groups_min)
    observers = [obs, sobs]
    if books:
        observers.append(PhaseBookingObserver(edges, bed.area, n_phase=nph,
                                              block_samples=nph * bp, n_blocks=st.groups_min))
    # the transient under the wall cap too (a deep bed of low e can spend hours in it)
    res = drive(sim, first, sample_interval=period, first_sample=period, observers=[],
                progress=False, wall_limit=st.wall_cap, description="transient")
    sim = res.simulation
    transient_done = res.status == 0
    wall_transient = time.perf_counter() - wall0
    start = sim.ledger.to_dict()
    ledgers, t_now = [], first
    target = int(np.ceil(st.min_duration * bed.frequency / bp)) * bp
    capped = False
    while True:
        left = st.wall_cap - (time.perf_counter() - wall0)
        res = drive(sim, first + target * period, sample_interval=interval, first_sample=t_now,
                    observers=observers, progress=False, wall_limit=max(left, 1.0),
                    description=f"{engine} e={bed.restitution} N={bed.n}")
        sim = res.simulation
        ledgers.append(res.ledger)
        led = pd.concat(ledgers, ignore_index=True)
        t_now = first + len(led) * interval
        if res.status != 0:
            capped = True
            break
        ke = period_means(led["kinetic_translational"].to_numpy(), nph)
        tau, _ = integrated_autocorrelation_time(ke, period)
        need = min(st.max_duration, max(st.min_duration, st.groups_target * st.tau_factor * tau))
        if target * period >= 0.999 * need:
            break
        target = int(np.ceil(min(st.max_duration, 1.1 * need) * bed.frequency / bp)) * bp
    return sim, observers, led, start, first, (wall_transient, transient_done), capped, edges


def measure_case(config: dict) -> pd.DataFrame:
    """Run one case (module level: picklable for executors): the profile table (``z``, the
    ``ProfileObserver`` columns, ``Tz``, the ``StressObserver`` columns) with ``attrs`` holding
    the run summary and the per-group profiles (``groups``: n [m^-3], T, Tz [J], gamma).
    With ``config['tc']`` only that t_c is run; with ``config['youngs_modulus']`` softdem's
    step follows the contact time (``_dem_time_step``)."""
    st = Statistics(**config["statistics"])
    bed = _config_bed(config)
    engine = config["engine"]
    dt = (_dem_time_step(bed) if "youngs_modulus" in config and _has_option(engine, "dt")
          else None)
    from ...lab.protocol import engine as registered
    failures = registered(engine).failures
    wall0 = time.perf_counter()
    storms = []
    ladder = ((config["tc"],) if "tc" in config else TC_LADDER) if _has_tc_rule(engine) else (None,)
    for tc in ladder:
        try:
            out = _measure_once(bed, engine, st, tc, config.get("seed", 0), time.perf_counter(), dt)
            break
        except failures as exc:
            storms.append(f"tc={tc}: {type(exc).__name__}: {str(exc)[:200]}")
    else:
        t = pd.DataFrame({"z": []})
        t.attrs.update({"status": "FAILED", "message": " | ".join(storms), "config": config,
                        "wall": time.perf_counter() - wall0})
        return t
    sim, observers, led, start, first, (wall_transient, transient_done), capped, edges = out
    prof = _case_table(bed, engine, st, tc, storms, sim, observers, led, start, first,
                       wall_transient, capped, time.perf_counter() - wall0)
    prof.attrs["transient_done"] = bool(transient_done)
    return prof


def _tz_and_groups(obs, groups, area, dz):
    """Per bin T_z (the vertical temperature, same cell means removed as T), and per group n,
    T, Tz: from the observer's raw moments."""
    mom = obs.moments()
    nsamp = np.asarray(obs.state_dict()["nsamp"], float)

    def cols(sel):
        c = mom["count"][sel].sum(0)
        ok = c >= 2
        M = np.where(ok, mom["mass"][sel].sum(0), 1.0)
        k = np.where(ok, c / np.where(ok, c - 1, 1), 0.0)
        dev = [(mom["s" + a][sel].sum(0) - mom["p" + a][sel].sum(0) ** 2 / M) * k for a in "xyz"]
        cnt = np.where(ok, c, 0).sum(-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return (c.sum(-1) / (nsamp[sel].sum() * area * dz),
                    sum(dev).sum(-1) / (3 * cnt), dev[2].sum(-1) / cnt)
    whole = cols(slice(None))
    per = [cols(g) for g in groups]
    return whole, per


def _case_table(bed, engine, st, tc, storms, sim, observers, led, start, first, wall_transient,
                capped, wall):
    obs, sobs = observers[:2]
    nph = st.n_phase
    ke = period_means(led["kinetic_translational"].to_numpy(), nph)
    tau, window = integrated_autocorrelation_time(ke, bed.period) if ke.size >= 4 else (np.nan, np.nan)
    duration = float(led["t"].iloc[-1] - first + bed.period / nph)
    nb = len(obs.state_dict()["nsamp"])
    ng = int(max(2, min(st.max_groups, nb, math.floor(duration / (st.tau_factor * tau))
                        if tau > 0 else nb)))
    obs.n_blocks = ng
    prof = obs.table()
    stress = sobs.table(groups=ng)
    nz = len(prof)
    edges = obs.edges[:nz + 1]
    dz = np.diff(edges)
    groups = np.array_split(np.arange(nb), ng)
    (n_all, T_all, Tz_all), per = _tz_and_groups(obs, groups, bed.area, np.diff(obs.edges))
    prof["n_density"] = n_all[:nz]
    prof["Tz"] = Tz_all[:nz]
    g_Tz = np.array([p[2][:nz] for p in per])
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # bins empty in some groups
        prof["Tz_se"] = np.nanstd(g_Tz, axis=0, ddof=1) / np.sqrt(np.isfinite(g_Tz).sum(0))
    for c in stress.columns:
        if c != "z":
            prof[c] = stress[c].to_numpy()[:nz]
    if len(observers) > 2:
        for c, v in heat_flux_columns(sobs, observers[2], groups=ng).items():
            prof[c] = v[:nz]
    end = sim.ledger.to_dict()
    coll = end.get("collisions", 0) - start.get("collisions", 0)
    tce = end.get("tc_elastic", 0) - start.get("tc_elastic", 0)
    bulk = obs.bulk()
    summary = {
        "engine": engine, "restitution": bed.restitution, "N": bed.n, "A": bed.amplitude,
        "f": bed.frequency, "Gamma": bed.Gamma, "tc": tc, "tc_failed": storms,
        "youngs_modulus": bed.youngs_modulus, "dt": float(getattr(sim, "dt", np.nan) or np.nan),
        "status": "CAPPED" if capped else "FINISHED", "capped": bool(capped),
        "transient": float(first), "duration": duration, "tau_KE": float(tau),
        "tau_window": float(window), "n_groups": ng, "group_seconds": duration / ng,
        "groups_over_tau": duration / ng / tau if tau > 0 else np.nan,
        "statistics_ok": bool(ng >= st.groups_min and duration / ng >= 0.999 * st.tau_factor * tau),
        "collisions": int(coll), "tc_elastic": int(tce),
        "tc_fraction": float(tce / coll) if coll else (0.0 if _has_tc_rule(engine) else np.nan),
        "collision_frequency": float(2 * coll / (bed.n * duration)) if coll else np.nan,
        "floor_power": float((end["floor_work"] - start["floor_work"]) / duration / bed.area),
        "dissipation": float((end["dissipated"] - start["dissipated"]) / duration / bed.area),
        "ledger_residual_rel": float(end.get("residual_rel", np.nan)),
        "bulk": {k: float(v) for k, v in bulk.items()},
        "wall": float(wall), "wall_transient": float(wall_transient),
        "collisional": stress.attrs["collisional"], "bin_width": float(dz.mean()),
        "measured_by": code_hash(),
        "groups": {"n": [p[0][:nz].tolist() for p in per], "T": [p[1][:nz].tolist() for p in per]},
    }
    prof.attrs.update(summary)
    return prof


# ----------------------------------------------------------------------------- comparison
def _kinetic_tables(bed):
    """{closure name: kinetic table} for every set (failures: an empty table with the status)."""
    import kinetic
    out = {}
    for name in closure_sets():
        try:
            out[name] = kinetic.solve(**bed.kinetic_inputs(), closure=name)
        except (RuntimeError, ValueError, ArithmeticError) as exc:
            t = pd.DataFrame(columns=["z", "eta", "T", "gamma"])
            t.attrs.update({"status": type(exc).__name__, "message": str(exc)})
            out[name] = t
    return out


def _rel_l2(q, ref):
    q, ref = np.asarray(q, float), np.asarray(ref, float)
    ok = np.isfinite(q) & np.isfinite(ref)
    if ok.sum() == 0 or not np.any(ref[ok]):
        return np.nan
    return float(np.linalg.norm(q[ok] - ref[ok]) / np.linalg.norm(ref[ok]))


def _on_ed(z, kin, radius, col):
    zk = kin["z"].to_numpy(float) + radius
    o = np.argsort(zk)
    v = kin[col].to_numpy(float)[o]
    if col == "n":
        return np.interp(z, zk[o], v, left=0.0, right=0.0)
    return np.interp(z, zk[o], v)


def _g0_cs(eta):
    eta = np.asarray(eta, float)
    return (1 - eta / 2) / (1 - eta) ** 3


def _local(closure, bed, n, T):
    """The closure's P [Pa], kappa [1/(m s)], mu [W m^2] and gamma [W/m^3] at n, T."""
    d, m, e = bed.diameter, bed.mass, bed.restitution
    P = closure.pressure_of(n, T, d, e)
    try:
        kappa = closure.conductivity_of(n, T, d, m, e)
    except TypeError:
        kappa = closure.conductivity_of(n, T, d, m)
    mu = closure.mu_of(n, T, d, m, e) if hasattr(closure, "mu_of") else np.zeros_like(n)
    gamma = closure.dissipation_of(n, T, d, m, e)
    return P, kappa, mu, gamma


def _window(w):
    """Centred running-mean weights spanning ``w`` bins: w taps for odd w, and for even w
    w + 1 taps with half weights at the ends (an even-length 'same' convolution would shift
    the mean by half a bin)."""
    if w % 2:
        return np.ones(w) / w
    k = np.ones(w + 1)
    k[0] = k[-1] = 0.5
    return k / w


def _smooth(a, w):
    """Centred running mean over ``w`` bins of the finite values (normalised convolution)."""
    a = np.asarray(a, float)
    ok = np.isfinite(a)
    if w <= 1:
        return a
    k = _window(w)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.convolve(np.where(ok, a, 0.0), k, mode="same") / np.convolve(ok * 1.0, k, mode="same")
    return np.where(ok, s, np.nan)


def _constitutive(prof, bed, mask, closure, detail=False):
    """Relative L2 errors of the closure's local relations against the measured profiles.

    Every profile is first averaged over one diameter (running mean of the bins within d): at
    d/4 resolution a dense bed's n carries the layering over the flat floor, where a local
    equation of state at the peak density means nothing. The half diameter at each end of the
    occupied range, where the running mean is biased, is left out."""
    z = prof["z"].to_numpy(float)
    dz = np.gradient(z)
    w = max(1, int(round(bed.diameter / np.median(dz))))
    n_raw = prof["n_density"].to_numpy(float)
    n = np.convolve(np.nan_to_num(n_raw), _window(w), mode="same")
    T = _smooth(np.where(n_raw > 0, prof["T"].to_numpy(float), np.nan), w)
    occ = np.nonzero(n_raw > 0)[0]
    interior = np.zeros(z.size, bool)
    if occ.size:
        interior[occ[0] + w // 2: occ[-1] - w // 2 + 1] = True
    good = mask & interior & np.isfinite(T) & (n > 0)
    P, kappa, mu, gamma = _local(closure, bed, np.where(good, n, 1.0), np.where(good, T, 1.0))
    out = {}
    # momentum balance: the weight of the centres above each height less the phase-locked flux
    count = n_raw * bed.area * dz
    above = np.cumsum(count[::-1])[::-1] - 0.5 * count
    flow = n_raw * (prof["Ekz"].to_numpy(float) - prof["Tz"].to_numpy(float))
    P_mom = _smooth(bed.mass * bed.gravity * above / bed.area - np.nan_to_num(flow), w)
    out["err_eos"] = _rel_l2(np.where(good, P, np.nan), np.where(good, P_mom, np.nan))
    if prof.attrs.get("collisional") == "booked":
        out["err_eos_booked"] = _rel_l2(np.where(good, P, np.nan),
                                        np.where(good, _smooth(prof["P_zz"], w), np.nan))
    # energy balance: the flux through a height is the dissipation above it (steady state),
    # above the floor's reach only (the floor's impulses act at centre heights up to A + R: the
    # energy they inject lies partly above a lower height), one running mean (d / 2) higher
    g = np.nan_to_num(prof["gamma"].to_numpy(float))
    q_bal = np.cumsum((g * dz)[::-1])[::-1] - 0.5 * g * dz
    q_law = -kappa * np.gradient(T, z) - mu * np.gradient(n, z)
    flux_ok = good & (z > bed.amplitude + bed.radius + 0.5 * bed.diameter)
    out["err_q"] = _rel_l2(np.where(flux_ok, q_law, np.nan), np.where(flux_ok, q_bal, np.nan))
    if "q_z_pec" in prof and np.isfinite(prof["q_z_pec"].to_numpy(float)).any():
        # the measured heat flux, the drive-locked transport removed (``heatflux``)
        q_meas = _smooth(prof["q_z_pec"], w)
        out["err_q_meas"] = _rel_l2(np.where(flux_ok, q_law, np.nan),
                                    np.where(flux_ok, q_meas, np.nan))
        # the law's form apart from its coefficients' size: the best factor s on q_law
        # (least squares) and the error left after it
        ok = flux_ok & np.isfinite(q_law) & np.isfinite(q_meas)
        if ok.sum() >= 2 and np.dot(q_law[ok], q_law[ok]) > 0:
            sc = float(np.dot(q_law[ok], q_meas[ok]) / np.dot(q_law[ok], q_law[ok]))
            out["q_scale"] = sc
            out["err_q_shape"] = _rel_l2(sc * q_law[ok], q_meas[ok])
        J = _smooth(prof["J_z_lab"], w)
        # the booking against the energy balance (closure-free: equal in a steady state)
        out["J_balance"] = _rel_l2(np.where(flux_ok, J, np.nan),
                                   np.where(flux_ok, _smooth(q_bal, w), np.nan))
        drv = _smooth(prof["q_z_drive"], w)
        out["drive_share"] = _rel_l2(np.where(flux_ok, J - drv, np.nan),
                                     np.where(flux_ok, J, np.nan))
    gs = _smooth(g, w)
    out["err_gamma"] = _rel_l2(np.where(good, gamma, np.nan), np.where(good, gs, np.nan))
    if detail:
        return out, pd.DataFrame({"z": z, "n": n, "T": T, "P_closure": P, "P_momentum": P_mom,
                                  "q_closure": q_law, "q_balance": q_bal, "q_kin": prof["q_z_kin"],
                                  "gamma_closure": gamma, "gamma": gs, "mask": good})
    return out


def _bootstrap(G, qk, mask, n_boot, rng):
    G = np.asarray(G, float)[:, :mask.size][:, mask]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # a bin empty in every drawn group
        errs = [_rel_l2(qk, np.nanmean(G[rng.integers(0, len(G), len(G))], axis=0))
                for _ in range(n_boot)]
    return float(np.nanstd(errs, ddof=1)) if np.isfinite(errs).sum() >= 2 else np.nan


def _case_scalars(prof, bed):
    at = prof.attrs
    m, d = bed.mass, bed.diameter
    z = prof["z"].to_numpy(float)
    n = prof["n_density"].to_numpy(float)
    T = prof["T"].to_numpy(float)
    eta = prof["eta"].to_numpy(float)
    bulk = at.get("bulk", {})
    row = {"T/Ek": bulk.get("T", np.nan) / bulk.get("Ek", np.nan),
           "T_local/Ek": bulk.get("T_local", np.nan) / bulk.get("Ek", np.nan),
           "T_time/Ek": bulk.get("T_time", np.nan) / bulk.get("Ek", np.nan)}
    cnt = np.nan_to_num(n)
    cum = np.cumsum(cnt) / max(cnt.sum(), 1e-300)
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = 1.0 / (np.sqrt(2) * np.pi * d * d * n * _g0_cs(np.minimum(eta, 0.6)))
        kn = lam / (T / (m * bed.gravity))
    low = (z < d) & np.isfinite(kn) & (n > 0)
    row["Kn_floor"] = float(np.average(kn[low], weights=n[low])) if low.any() else np.nan
    imid = int(np.searchsorted(cum, 0.5))
    row["Kn_mid"] = float(kn[min(imid, kn.size - 1)])
    row["z_mid"] = float(z[min(imid, z.size - 1)])
    T_bed = bulk.get("T", np.nan)
    speed = 4.0 * math.sqrt(T_bed / (math.pi * m)) if T_bed > 0 else np.nan
    import ed_bed
    tcon = (ed_bed.hertz_contact_time(bed.radius, bed.density, bed.youngs_modulus,
                                      bed.poisson_ratio, speed) if speed > 0 else np.nan)
    row["t_contact"] = float(tcon)
    row["nu_tcontact"] = float(at.get("collision_frequency", np.nan) * tcon)
    row["eta_max"] = float(np.nanmax(eta)) if eta.size else np.nan
    # beyond random close packing (0.64) no closure set applies: the share of the spheres in
    # bins whose one-diameter running mean of eta exceeds 0.6 (a crystal or a plug)
    w = max(1, int(round(d / np.median(np.diff(z))))) if z.size > 1 else 1
    eta_d = np.convolve(np.nan_to_num(eta), _window(w), mode="same")
    row["dense_fraction"] = float(cnt[eta_d > 0.6].sum() / max(cnt.sum(), 1e-300))
    return row


def case_rows(config: dict, prof: pd.DataFrame, n_boot=200, seed=0) -> list:
    """One row per closure set for a measured case (the module docstring's columns)."""
    bed = _config_bed(config)
    at = dict(prof.attrs)
    groups = at.pop("groups", {})
    # pandas deep-copies attrs at every column access: keep the group profiles out of them
    prof = prof.copy()
    prof.attrs = at
    base = {"restitution": bed.restitution, "layers": float(config["layers"]),
            "drive": config["drive"], "A": bed.amplitude, "f": bed.frequency,
            "Gamma": bed.Gamma, "N": bed.n, "engine": config["engine"],
            **{k: at.get(k, np.nan) for k in (
                "status", "tc", "tc_fraction", "collisions", "collision_frequency", "duration",
                "tau_KE", "n_groups", "groups_over_tau", "statistics_ok", "capped", "wall",
                "floor_power", "dissipation", "ledger_residual_rel", "collisional")}}
    base["tc_failed"] = "; ".join(at.get("tc_failed", []) or [])
    base["transient_done"] = bool(at.get("transient_done", True))
    base["usable"] = bool(at.get("duration", 0) >= MIN_WINDOW and at.get("n_groups", 0) >= 2
                          and base["transient_done"])
    if len(prof) == 0 or "T" not in prof:
        return [{**base, "closure": None, "message": at.get("message", "")}]
    base.update(_case_scalars(prof, bed))
    n = prof["n_density"].to_numpy(float)
    T = prof["T"].to_numpy(float)
    mask = (n > MASK_FRACTION * np.nanmax(n)) & np.isfinite(T)
    z = prof["z"].to_numpy(float)
    rng = np.random.default_rng(seed)
    import kinetic
    rows = []
    for name, kin in _kinetic_tables(bed).items():
        row = dict(base, closure=name)
        stt = kin.attrs.get("status", "?")
        row["kin_status"] = getattr(stt, "name", str(stt))
        if len(kin) >= 2 and "T" in kin and np.all(np.isfinite(kin["T"].to_numpy(float))):
            kin = kin.copy()
            if "n" not in kin:
                kin["n"] = 6 * kin["eta"] / (np.pi * bed.diameter ** 3)
            Tk, nk = _on_ed(z[mask], kin, bed.radius, "T"), _on_ed(z[mask], kin, bed.radius, "n")
            row["err_T"], row["err_n"] = _rel_l2(Tk, T[mask]), _rel_l2(nk, n[mask])
            if groups:
                row["err_T_se"] = _bootstrap(groups["T"], Tk, mask, n_boot, rng)
                row["err_n_se"] = _bootstrap(groups["n"], nk, mask, n_boot, rng)
        closure = kinetic.get_closure(name)
        local = _constitutive(prof, bed, mask, closure)
        row.update(local)
        if groups and n_boot >= 8:
            # the measured n and T resampled over the groups: the noise of the local tests
            # (mostly of the gradients in the heat law)
            Gn, GT = np.asarray(groups["n"], float), np.asarray(groups["T"], float)
            draws = {k: [] for k in local}
            b = prof.copy()
            b.attrs = dict(prof.attrs)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                for _ in range(max(8, n_boot // 8)):
                    pick = rng.integers(0, len(Gn), len(Gn))
                    b["n_density"] = np.nanmean(Gn[pick], axis=0)[:len(b)]
                    b["T"] = np.nanmean(GT[pick], axis=0)[:len(b)]
                    for k, v in _constitutive(b, bed, mask, closure).items():
                        draws[k].append(v)
            for k, v in draws.items():
                row[k + "_se"] = float(np.nanstd(v, ddof=1)) if np.isfinite(v).sum() >= 2 else np.nan
        rows.append(row)
    return rows


# ----------------------------------------------------------------------------- boundaries
def _interp_crossing(x, a, s, i, j, level):
    """log-depth where the line through (x_i, a_i), (x_j, a_j) meets ``level``, and its SE."""
    dx, da = x[j] - x[i], a[j] - a[i]
    xs = x[i] + (level - a[i]) / da * dx
    sx = math.hypot(dx * (level - a[j]) / da ** 2 * s[i], dx * (level - a[i]) / da ** 2 * s[j])
    return float(np.exp(xs)), float(np.exp(xs) * sx)


def crossing(layers, err, se, level, side="deep"):
    """Depth where ``err`` (over increasing ``layers``) leaves the window around its minimum in
    which it is below ``level``: on the deep side (``side='deep'``: the first rise through
    ``level`` above the minimum) or the dilute side (``'dilute'``: the first rise below it,
    going shallower), interpolated linearly in log N_L, with its SE from the two errors' SEs
    (linear propagation). Returns (N_L*, se, kind): kind 'crossed'; 'beyond' (still below
    ``level`` at the end of the axis: the depth returned is that end); 'never' (the error is
    nowhere below ``level``); 'no data'."""
    x = np.log(np.asarray(layers, float))
    a = np.asarray(err, float)
    s = np.nan_to_num(np.asarray(se, float))
    ok = np.isfinite(a)
    x, a, s = x[ok], a[ok], s[ok]
    if a.size == 0:
        return np.nan, np.nan, "no data"
    i0 = int(np.argmin(a))
    if a[i0] >= level:
        return np.nan, np.nan, "never"
    step = 1 if side == "deep" else -1
    i = i0
    while 0 <= i + step < a.size:
        if a[i + step] >= level:
            return (*_interp_crossing(x, a, s, i, i + step, level), "crossed")
        i += step
    return float(np.exp(x[i])), np.nan, "beyond"


def boundaries(table, levels=(0.1, 0.2)) -> pd.DataFrame:
    """N_L*(e) on the deep and dilute sides per drive, closure set, error column and level
    (``crossing``), over the usable cases only (``usable``: at least ``MIN_WINDOW`` of
    statistics in two or more groups)."""
    rows = []
    cols = [c for c in ("err_T", "err_n", "err_eos", "err_q", "err_q_meas", "err_gamma")
            if c in table]
    t = table[table["closure"].notna()]
    if "usable" in t:
        t = t[t["usable"].astype(bool)]
    for (drive, closure, e), g in t.groupby(["drive", "closure", "restitution"]):
        g = g.sort_values("layers")
        for c in cols:
            se = g[c + "_se"] if c + "_se" in g else np.zeros(len(g))
            for level in levels:
                for side in ("deep", "dilute"):
                    L, s, kind = crossing(g["layers"], g[c], se, level, side)
                    rows.append({"drive": drive, "closure": closure, "restitution": e,
                                 "error": c, "level": level, "side": side, "layers_star": L,
                                 "layers_star_se": s, "kind": kind})
    return pd.DataFrame(rows)


def first_broken(bounds, level=0.1) -> pd.DataFrame:
    """Per drive, closure set and e: which local relation (equation of state, heat flux (the
    measured ``err_q_meas`` where booked, else the balance's ``err_q``), cooling) crosses ``level`` at the shallowest depth on the deep side, from ``boundaries``;
    'never' (nowhere within ``level``) counts as depth 0, 'beyond' as infinitely deep."""
    b = bounds[(bounds["level"] == level) & (bounds["side"] == "deep")
               & bounds["error"].isin(["err_eos", "err_q", "err_q_meas", "err_gamma"])]
    # the measured heat flux replaces the balance's (which carries the drive-locked transport)
    # where the engine booked it
    measured = b["error"].eq("err_q_meas") & b["kind"].ne("no data")
    b = b[~b["error"].eq("err_q_meas") | measured]
    if measured.any():
        b = b[b["error"] != "err_q"]
    rows = []
    for (drive, closure, e), g in b.groupby(["drive", "closure", "restitution"]):
        depth = np.select([g["kind"] == "beyond", g["kind"] == "never"], [np.inf, 0.0],
                          g["layers_star"].astype(float))
        order = np.argsort(depth, kind="stable")
        names = g["error"].to_numpy()[order]
        rows.append({"drive": drive, "closure": closure, "restitution": e, "level": level,
                     "first": (" = ".join(names[depth[order] == depth[order[0]]])
                               if np.isfinite(depth[order[0]]) else "none"),
                     "order": " < ".join(f"{n}@{d:.3g}" for n, d in zip(names, depth[order]))})
    return pd.DataFrame(rows)


def agreement(profiles: dict) -> pd.DataFrame:
    """ED against DEM on the cases both ran ({(e, layers, drive): {engine: profile}}): relative
    L2 difference of Ek, T, T_local, eta where both hold the bed (eta >= 10% of its maximum)
    and the fraction of those bins agreeing within 2 combined standard errors."""
    rows = []
    for (e, layers, drive), by in profiles.items():
        a, b = by.get("softdem"), by.get("ed_bed")
        if a is None or b is None or len(a) == 0 or len(b) == 0:
            continue
        nb = min(len(a), len(b))
        a, b = a.iloc[:nb], b.iloc[:nb]
        mask = ((a["eta"].to_numpy(float) >= 0.1 * np.nanmax(a["eta"]))
                & (b["eta"].to_numpy(float) >= 0.1 * np.nanmax(b["eta"])))
        row = {"restitution": e, "layers": layers, "drive": drive}
        for q in ("Ek", "T", "T_local", "eta"):
            x, y = a[q].to_numpy(float), b[q].to_numpy(float)
            ok = mask & np.isfinite(x) & np.isfinite(y)
            row[f"diff_{q}"] = float(np.linalg.norm(y[ok] - x[ok]) / np.linalg.norm(x[ok]))
            se = np.hypot(a[q + "_se"].to_numpy(float)[ok], b[q + "_se"].to_numpy(float)[ok])
            row[f"within_2se_{q}"] = float(np.mean(np.abs(y[ok] - x[ok]) <= 2 * se))
        rows.append(row)
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- the study
def _grid(axes):
    """The points, drive by drive, shallow beds first (cheap; a run cut short keeps whole
    depth columns, which the boundaries need)."""
    return [(e, L, d) for d in axes["drives"] for L in sorted(axes["layers"])
            for e in axes["restitution"]]


def breakdown(axes=MAP, engines=("ed_bed",), stats=Statistics(), out="studies_out/breakdown",
              cache=None, executor=None, max_workers=None, progress=True, dem_axes=DEM_SUBSET,
              n_boot=200, only_cached=False):
    """Run the map; returns (table, boundaries, agreement). ED at every point of ``axes``;
    softdem (when in ``engines``) on the points of ``dem_axes`` that are also in ``axes``.

    A case already measured with the same configuration is read from the cache folder whatever
    code version measured it (its ``versions`` and ``measured_by`` travel with it): the
    comparison with kinetic theory is redone from the stored profiles, so a change in the
    analysis or in ``kinetic`` does not re-run the particles. ``only_cached``: analyse the
    measured cases only (the others are left out of the table)."""
    out = Path(out)
    cache = CaseCache(out / "cases" if cache is None else cache)
    configs = [case_config(e, L, d, "ed_bed", stats) for e, L, d in _grid(axes)]
    if "softdem" in engines:
        wanted = set(_grid(axes))
        configs += [case_config(e, L, d, "softdem", stats) for e, L, d in _grid(dem_axes)
                    if (e, L, d) in wanted]
    wall0 = time.perf_counter()
    found = _measured(cache.folder)
    tables = [found.get(_canon(c)) for c in configs]
    todo = [i for i, t in enumerate(tables) if t is None]
    if only_cached:
        # any statistics settings: the case measured with the longest window
        by_point = {}
        for t in found.values():
            c = t.attrs["config"]
            key = (c["restitution"], c["layers"], c["drive"], c["engine"], c.get("seed", 0))
            if key not in by_point or t.attrs.get("duration", 0) > by_point[key].attrs.get("duration", 0):
                by_point[key] = t
        picked = [by_point.get((c["restitution"], c["layers"], c["drive"], c["engine"],
                                c.get("seed", 0))) for c in configs]
        configs = [t.attrs["config"] for t in picked if t is not None]
        tables = [t for t in picked if t is not None]
    elif todo:
        done = sweep(measure_case, [configs[i] for i in todo], cache, executor=executor,
                     max_workers=max_workers, progress=progress, description="breakdown")
        for i, t in zip(todo, done):
            tables[i] = t
    wall = time.perf_counter() - wall0
    rows, profiles = [], {}
    for c, prof in zip(configs, tables):
        rows += case_rows(c, prof, n_boot=n_boot)
        profiles.setdefault((c["restitution"], c["layers"], c["drive"]), {})[c["engine"]] = prof
    table = pd.DataFrame(rows)
    bounds = boundaries(table[table["engine"] == "ed_bed"]) if len(table) else pd.DataFrame()
    agree = agreement(profiles)
    meta = {"axes": {k: list(v) for k, v in axes.items()}, "engines": list(engines),
            "statistics": dataclasses.asdict(stats), "wall_seconds": wall, "versions": versions()}
    table.attrs.update(meta)
    out.mkdir(parents=True, exist_ok=True)
    write_table(table, out / "breakdown")
    write_table(bounds, out / "boundaries")
    write_table(agree, out / "agreement")
    if len(bounds):
        write_table(pd.concat([first_broken(bounds, lev) for lev in (0.1, 0.2)],
                              ignore_index=True), out / "first_broken")
    raw = []
    for c, prof in zip(configs, tables):
        if len(prof):
            p = prof.assign(n_density_se=prof["n_se"] / (map_bed(c["restitution"], c["layers"],
                                                                  c["drive"]).area
                                                          * prof.attrs.get("bin_width", np.nan)))
            raw.append(p[[k for k in PROFILE_COLUMNS if k in p]].assign(
                engine=c["engine"], drive=c["drive"], restitution=c["restitution"],
                layers=c["layers"]))
    if raw:
        write_table(pd.concat(raw, ignore_index=True), out / "profiles")
    write_json(out / "config.json", meta)
    from .figures import plot_boundaries, plot_maps, plot_profiles
    figures = [(plot_boundaries, bounds, "boundaries.png", {})]
    shown = [(c, p) for c, p in zip(configs, tables) if len(p) and c["engine"] == "ed_bed"
             and c["drive"] == axes["drives"][0] and c["layers"] in (1.0, 4.0, 16.0)
             and c["restitution"] in (0.95, 0.5)]
    figures.append((plot_profiles, shown, "profiles.png", {}))
    figures += [(plot_maps, table, f"maps_{d}.png", {"drive": d}) for d in axes["drives"]]
    for fn, data, name, kw in figures:
        try:
            fn(data, out / name, **kw)
        except (ValueError, KeyError) as exc:
            print(f"{name} skipped: {exc}")
    return table, bounds, agree


def _canon(config) -> str:
    import json
    return json.dumps(config, sort_keys=True, default=str)


def _measured(folder) -> dict:
    """{canonical configuration: table} of every finished breakdown case in a cache folder."""
    import json
    from ...lab.storage import read_table
    out = {}
    for meta in Path(folder).glob("*.json"):
        try:
            cfg = json.loads(meta.read_text()).get("config")
        except (OSError, ValueError):
            continue
        if isinstance(cfg, dict) and cfg.get("kind") == "breakdown" and \
                meta.with_suffix(".parquet").exists():
            out[_canon(cfg)] = read_table(meta.with_suffix(""))
    return out


def main(argv=None) -> int:
    p = study_parser("breakdown", __doc__, engines=False)
    p.add_argument("--quick", action="store_true",
                   help="e 0.95, 0.5 x N_L 1, 4 at 50 Hz, 4-8 s of statistics, 40 s wall per case")
    p.add_argument("--engines", default="ed_bed", help="ed_bed, or ed_bed,softdem (the DEM subset)")
    p.add_argument("--restitution", default=None, help="comma-separated e (default: the map's)")
    p.add_argument("--layers", default=None, help="comma-separated N_L (default: the map's)")
    p.add_argument("--drives", default=None, help=f"comma-separated of {sorted(DRIVES)}")
    p.add_argument("--min-duration", type=float, default=None)
    p.add_argument("--max-duration", type=float, default=None)
    p.add_argument("--wall-cap", type=float, default=None, help="wall seconds per case")
    p.add_argument("--n-boot", type=int, default=200)
    p.add_argument("--from-cache", action="store_true",
                   help="analyse the cases already measured only, under any statistics "
                        "settings (run nothing)")
    a = p.parse_args(argv)
    axes = dict(QUICK if a.quick else MAP)
    stats = QUICK_STATISTICS if a.quick else Statistics()
    if a.restitution:
        axes["restitution"] = tuple(float(x) for x in a.restitution.split(","))
    if a.layers:
        axes["layers"] = tuple(float(x) for x in a.layers.split(","))
    if a.drives:
        axes["drives"] = tuple(a.drives.split(","))
    over = {k: v for k, v in (("min_duration", a.min_duration), ("max_duration", a.max_duration),
                              ("wall_cap", a.wall_cap)) if v is not None}
    if over:
        stats = dataclasses.replace(stats, **over)
    dem = dict(DEM_SUBSET, drives=axes["drives"][:1]) if a.quick else DEM_SUBSET
    wall0 = time.perf_counter()
    table, bounds, agree = breakdown(axes, engines=tuple(a.engines.split(",")), stats=stats,
                                     out=a.out, cache=a.cache, executor=executor_from(a),
                                     max_workers=a.workers, dem_axes=dem, n_boot=a.n_boot,
                                     only_cached=a.from_cache)
    cols = ["drive", "restitution", "layers", "closure", "err_T", "err_T_se", "err_n", "err_n_se",
            "err_eos", "err_q", "err_gamma", "T/Ek", "Kn_floor", "Kn_mid", "nu_tcontact",
            "tc", "tc_fraction", "tau_KE", "n_groups", "capped"]
    with pd.option_context("display.max_columns", 40, "display.width", 250,
                           "display.float_format", "{:.3g}".format):
        print(table[[c for c in cols if c in table]])
        if len(agree):
            print(agree)
    print(f"written to {a.out}/ in {time.perf_counter() - wall0:.0f} s")
    return 0
