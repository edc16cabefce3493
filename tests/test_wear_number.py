"""The wear number Tγ (wheelrail.contact.wear) against CONTACT's exact frictional power for the
Manchester benchmark case A-2.2 (S1002 on UIC60, 10 kN, 2 m/s, yaw 2.4 mrad per mm of shift),
and the formulas of the tread and flange parts (the sweep metrics max_Tgamma and wear_index, and
dissipation >= 0 along runs, are checked in tests/test_sweep.py).

Reference: ``src/wheelrail/data/validation/contact_a22/mbench_a22_right.csv``, transcribed from
``examples/mbench_a22_right.ref_out`` of github.com/eve70a/CONTACT (Apache-2.0; E.A.H.
Vollebregt's CONTACT, an exact half-space solution of the rolling contact with the real profiles'
non-Hertzian patch, spin and Coulomb friction μ = 0.3). CONTACT's Tγ is its frictional power over
the rolling speed, ``−P/V``.

Ours: Polach's law (kA = kS = 1, i.e. no reduction: the saturation of Kalker's theory; μ = 0.3,
constant) on a Hertz ellipse with fixed curvatures (wheel radius 460 mm, rail crown 300 mm,
G = 82 GPa, ν = 0.28 as in CONTACT), spin not modelled, and the wheelrail.contact.wear formulas.
Two comparisons on the tread:

1. at CONTACT's own creepages and normal force (the creep-law and Hertz simplifications alone);
2. with the rolling radius and contact angle of our contact tables of the two profiles (rigid,
   zero yaw in the geometry), the creepages formed from them by hand (ξ = ω r/V − 1 with
   CONTACT's pitch rate ω, η = ψ/cos δ) and the normal force 10 kN/cos δ.

In the flange the test checks Coulomb's law, which our flange model assumes (eqs. (12)-(13)):
CONTACT's dissipation there is μN|ε| within 1.4 %. The model's own flange path (|S2| = f0 N2
where it slides, and Tγ >= 0 along runs) is checked in tests/test_sweep.py.

Measured (relative to CONTACT): (1) tread cases at 1.5–6.0 mm +0.1 … +0.7 %; at 0.5 and 1.0 mm
−15.6 % and −2.3 % (mostly adhesion: there the creep stiffness matters, and CONTACT's patch is
not Hertz's ellipse and has spin); at 0 mm CONTACT's 0.23 N is almost all spin, ours 0.01 N;
flange cases 6.5–10 mm (contact angle 46–66°) −1.3 … −1.4 % (CONTACT's spin share of the sliding
work, against Coulomb's μN|ε|). (2) tread cases 0.5–4.5 mm −1.0 … +3.9 %; 5.0–6.0 mm, after the jump to the flange root,
−3.8 … +7.9 %: our zero-yaw geometry has jumped at 5.04 mm, CONTACT's yawed wheelset by 5.0 mm,
and the contact angles differ there (7.2° against 16.6° at 5.0 mm).
"""

import csv
from pathlib import Path

import numpy as np
import pytest

from wheelrail.contact.polach import PolachLaw
from wheelrail.contact.wear import creep_wear_number, sliding_wear_number
from wheelrail.io.profile_files import load_profile
from wheelrail.profiles.tables import contact_tables

DATA = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data" / "validation"
V = 2.0  # m/s
MU = 0.3


@pytest.fixture(scope="module")
def a22():
    lines = [ln for ln in (DATA / "contact_a22" / "mbench_a22_right.csv").read_text().splitlines()
             if not ln.startswith("#")]
    rows = list(csv.reader(lines))
    cols = {k: np.array([float(r[j]) for r in rows[1:]]) for j, k in enumerate(rows[0])}
    cols["T_contact"] = -cols["fric_power"] / V  # W / (m/s) = N
    return cols


@pytest.fixture(scope="module")
def law():
    G, nu = 82e9, 0.28
    return PolachLaw.from_contact(1.0, 1.0, MU, 1.0, 0.0, 10e3, 0.46, 0.30, V,
                                  E=2.0 * G * (1.0 + nu), nu=nu)


def _cases(a, lo, hi):
    return np.nonzero((a["y_ws"] >= lo - 1e-9) & (a["y_ws"] <= hi + 1e-9))[0]


def test_reference_is_the_benchmark(a22):
    """The transcription: 21 cases, shift 0-10 mm in 0.5 mm, yaw 2.4 mrad per mm, friction power
    dissipated (negative) in every case, and the geometry columns equal to those that
    tests/test_mbench_contact.py transcribed from the same file."""
    from test_mbench_contact import CONTACT_A22

    assert a22["case"].size == 21
    np.testing.assert_allclose(a22["y_ws"], np.arange(21) * 0.5)
    np.testing.assert_allclose(a22["yaw_ws"], 2.4e-3 * a22["y_ws"], atol=1e-12)
    assert np.all(a22["fric_power"] < 0.0)
    for y, delta, y_w, z_w in CONTACT_A22:
        i = int(np.argmin(np.abs(a22["y_ws"] - y)))
        assert (abs(a22["deltcp"][i]), a22["ycp_w"][i], a22["zcp_w"][i]) == (delta, y_w, z_w)


def test_tread_wear_number_at_contacts_creepages(a22, law):
    """Comparison 1 (module docstring): Polach on a Hertz ellipse at CONTACT's creepages and
    normal force. Where the patch slides almost everywhere (1.5-6.0 mm) the friction power is
    μN times the slip and the two agree to 1 %; in partial slip ours is lower, by less than 20 %."""
    fx, fy = law.forces(a22["fn"], a22["cksi"], a22["ceta"], speed=V)
    ours = np.asarray(creep_wear_number(fx, fy, a22["cksi"], a22["ceta"]))
    rel = ours / a22["T_contact"] - 1.0
    slide = _cases(a22, 1.5, 6.0)
    assert np.max(np.abs(rel[slide])) < 0.01, rel[slide]
    partial = _cases(a22, 0.5, 1.0)
    assert np.all((rel[partial] < 0.0) & (rel[partial] > -0.2)), rel[partial]
    assert abs(rel[partial[0]]) > abs(rel[partial[1]])  # the closer to full slip, the closer
    # the centred wheelset: no creepage but spin in CONTACT, none in ours; both well under 1 N
    assert ours[0] < 0.1 and 0.0 < a22["T_contact"][0] < 1.0
    # the forces themselves on the tread proper (1.5-4.5 mm, little spin): within 2 %; at the
    # flange root (5.0 mm, CONTACT's spin moment 0.83 N m) the split between F_x and F_y moves
    tread = _cases(a22, 1.5, 4.5)
    np.testing.assert_allclose(np.asarray(fx)[tread], a22["fx"][tread], rtol=0.02)
    np.testing.assert_allclose(np.asarray(fy)[tread], a22["fs"][tread], rtol=0.02)


def test_flange_wear_number_is_coulomb_sliding(a22):
    """Flange cases (6.5-10 mm, contact angle 46-66°): CONTACT's patch slides, and its
    dissipation is Coulomb's μN|ε| (the assumption of our flange model, eqs. (12)-(13)) plus a
    spin share of 1.3-1.4 % (within 2 %): sliding_wear_number at CONTACT's force and slip."""
    fl = _cases(a22, 6.5, 10.0)
    slip = np.hypot(a22["cksi"], a22["ceta"])[fl]
    force = MU * a22["fn"][fl]
    ours = np.asarray(sliding_wear_number(force, 0.0, slip * V, V))
    rel = ours / a22["T_contact"][fl] - 1.0
    assert np.all((rel < 0.0) & (rel > -0.02)), rel


def test_tread_wear_number_from_our_contact_tables(a22, law):
    """Comparison 2: rolling radius and contact angle from our contact tables of the two
    profiles, creepages from them (ξ = ω r/V − 1 with CONTACT's pitch rate ω, η = ψ / cos δ)
    and the normal force 10 kN / cos δ: within 5 % on
    the tread up to 4.5 mm, within 10 % at 5.0-6.0 mm (after the jump to the flange root, where
    the zero-yaw geometry differs from the yawed one; see the module docstring)."""
    w = load_profile(str(DATA / "profiles" / "MBench_S1002_v3.prw"))
    r = load_profile(str(DATA / "profiles" / "MBench_UIC60_v3.prr"))
    tab = contact_tables(w.y, w.z, r.y, r.z, r0=0.46, gauge=1.435, taping_half=0.75,
                         u_max=0.012, n_u=481)
    u = np.asarray(tab.u)
    idx = [int(np.argmin(np.abs(u - y * 1e-3))) for y in a22["y_ws"]]
    assert np.max(np.abs(u[idx] - a22["y_ws"] * 1e-3)) < 1e-7
    radius, delta = np.asarray(tab.r_tread)[idx], np.asarray(tab.angle_tread)[idx]
    xi = -a22["vpitch_ws"] * radius / V - 1.0
    eta = a22["yaw_ws"] / np.cos(delta)
    fx, fy = law.forces(10e3 / np.cos(delta), xi, eta, speed=V)
    rel = np.asarray(creep_wear_number(fx, fy, xi, eta)) / a22["T_contact"] - 1.0
    assert np.max(np.abs(rel[_cases(a22, 0.5, 4.5)])) < 0.05, rel
    assert np.max(np.abs(rel[_cases(a22, 5.0, 6.0)])) < 0.10, rel
