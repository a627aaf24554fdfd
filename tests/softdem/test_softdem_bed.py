"""Pour and settle; the stored settled paper bed; a short vibrated run of it."""
import dataclasses
import math
import os

import numpy as np
import pytest

import softdem


def slab_volume_fraction(x, r, area, z0, z1):
    """Exact volume of the spheres inside the slab z0 < z < z1, over the slab volume."""
    def cap(h, R):          # volume of a sphere of radius R below height h from its bottom
        h = np.clip(h, 0.0, 2 * R)
        return math.pi * h ** 2 * (3 * R - h) / 3
    z = x[:, 2]
    v = cap(z1 - (z - r), r) - cap(z0 - (z - r), r)
    return float(v.sum() / (area * (z1 - z0)))


def max_overlap(x, r, L):
    d = x[:, None, :] - x[None, :, :]
    d[..., :2] -= L * np.round(d[..., :2] / L)
    dist = np.sqrt((d ** 2).sum(-1)) + np.eye(len(r)) * 10
    return float(((r[:, None] + r[None, :]) - dist).max())


def report(x, r, L, label):
    H = float((x[:, 2] + r).max())
    d = 2 * r.mean()
    eta = slab_volume_fraction(x, r, L * L, 2 * d, H - 2 * d)
    print(f"{label}: bed height {H:.4f} m ({H / d:.1f} d), mean volume fraction {eta:.3f} "
          f"(slab 2d .. H - 2d), max overlap {max_overlap(x, r, L) / d:.2e} d")
    return H, eta


def test_pour_200_spheres_settles():
    sc = dataclasses.replace(softdem.paper_scene(), radius=np.full(200, 0.006), density=1000.0,
                             box=softdem.Box(0.04, 0.04, 0.6))
    st = softdem.pour(sc, seed=7)
    info = softdem.pour.last_info
    assert info["kinetic"] < 0.5 * sc.mass.sum() * (1e-3 * math.sqrt(9.81 * 0.012)) ** 2
    H, eta = report(st.x, sc.radius, 0.04, "200 spheres")
    # the issue: no overlap beyond 1% of d once settled
    assert max_overlap(st.x, sc.radius, 0.04) < 0.01 * 0.012
    # a random packing of frictional spheres (mu = 0.9): loose, well below 0.64 and above
    # random loose packing ~0.55 (frictional walls-free bulk); a wide sanity bound
    assert 0.50 < eta < 0.66
    assert st.t == 0.0 and len(st.pairs) > 0


def test_stored_paper_bed():
    st = softdem.State.load(softdem.PAPER_BED_SETTLED)
    assert os.path.getsize(softdem.PAPER_BED_SETTLED) < 500_000
    sc = softdem.paper_scene()
    assert st.n == 1440 and st.t == 0.0
    H, eta = report(st.x, sc.radius, 0.08, "stored paper bed")
    assert max_overlap(st.x, sc.radius, 0.08) < 0.01 * 0.012
    # about 0.34 m deep as the paper says (28 diameters); a frictional random packing
    assert 0.30 < H < 0.40
    assert 0.50 < eta < 0.66


def test_paper_bed_vibrates_0p2_s():
    """0.2 s at 1 mm / 100 Hz from the stored bed: every Sample field finite, dissipation by
    height booked, the ledger closes (the profile table itself is studies.fields' job)."""
    st = softdem.State.load(softdem.PAPER_BED_SETTLED)
    sc = softdem.paper_scene(0.001, 100.0)
    edges = np.linspace(0.0, 0.4, 21)
    sim = softdem.Simulation(sc, st, softdem.Options(dt=1e-5, dissipation_edges=edges))
    for k in range(1, 5):
        sim.advance_to(0.05 * k)
        s = sim.sample()
        for f in ("x", "v", "w", "m", "r", "dissipation"):
            assert np.all(np.isfinite(getattr(s, f))), f
    assert 0.0 <= s.phase < 1.0 and s.floor_z == pytest.approx(0.001 * math.sin(2 * math.pi * 100 * 0.2), abs=1e-12)
    assert np.all(s.x[:, :2] >= 0) and np.all(s.x[:, :2] < 0.08)
    L = sim.ledger
    assert L.floor_work > 0 and L.dissipated > 0
    # dissipation by height adds up to the booked dissipation (the histogram uses the
    # predicted-velocity power per contact, the ledger the exact work: O(dt) apart)
    assert s.dissipation.sum() == pytest.approx(L.dissipated, rel=2e-2)
    # bottom-heavy at 100 Hz (paper's claim 6): the lowest 5 cm dissipate the most
    assert s.dissipation[:2].sum() > s.dissipation[4:].sum()
    assert abs(L.residual) < 1e-2 * (L.floor_work + L.dissipated)


@pytest.mark.slow
def test_pour_paper_bed_1440():
    sc = softdem.paper_scene()
    st = softdem.pour(sc, seed=11)
    H, eta = report(st.x, sc.radius, 0.08, "paper bed (1440)")
    print("settling:", softdem.pour.last_info)
    assert max_overlap(st.x, sc.radius, 0.08) < 0.01 * 0.012
    assert 0.30 < H < 0.40 and 0.50 < eta < 0.66
