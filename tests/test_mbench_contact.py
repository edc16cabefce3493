"""S1002 on UIC60 (1:40, 1435 mm): contact geometry against a published reference.

Reference: E.A.H. Vollebregt, *User guide for CONTACT*, Vtech CMCC report 20-01, section "The
Manchester wheel-rail benchmark" (benchmark of Shackleton & Iwnicki, Veh. Syst. Dyn. 46 (2008)
91-104), case A-2.2; numbers transcribed from the reference output
``examples/mbench_a22_right.ref_out`` of repository eve70a/CONTACT (revision 2447, Apache-2.0),
which uses the same two profile files as ``src/wheelrail/data/validation/profiles/`` (gauge 1435 mm at
14 mm, back-to-back 1360 mm, r0 460 mm). Per lateral shift y of the wheelset: contact angle
DELTCP, contact position on the wheel YCP(W) from the taping line (field side +) and contact
height ZCP(W) = r - r0 of the wheel that moves towards its flange.

It is not quite like for like: CONTACT's case has a yaw of 2.4 mrad per mm of shift and an
elastic 10 kN patch, ours is rigid at zero yaw. Agreement is therefore checked on the tread
(1.5-4.5 mm, 3.6-10.8 mrad), and the regime changes only as brackets: CONTACT has jumped to
the flange root by 5.0 mm (12 mrad) and is on the flange at 6.5 mm (15.6 mrad) but not at
6.0 mm; yaw brings both earlier. Measured: angles within 0.25 deg, positions within 0.5 mm,
r - r0 within 0.03 mm; our jump to the flange root at 5.04 mm and flange onset at 6.60 mm.
"""

from pathlib import Path

import numpy as np
import pytest

from wheelrail.profiles.tables import contact_tables
from wheelrail.io.profile_files import load_profile

PROFILES = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data" / "validation" / "profiles"

# y_ws [mm], DELTCP [rad], YCP(W) [mm], ZCP(W) [mm]  (mbench_a22_right.ref_out)
CONTACT_A22 = [
    (1.5, 0.0753, -10.1558, 0.5094),
    (2.0, 0.0806, -11.1296, 0.5853),
    (2.5, 0.0862, -12.0933, 0.6657),
    (3.0, 0.0923, -13.0963, 0.7553),
    (3.5, 0.0994, -14.1700, 0.8583),
    (4.0, 0.1078, -15.3505, 0.9806),
    (4.5, 0.1185, -16.7104, 1.1346),
]
CONTACT_FLANGE_ROOT_BY = 5.0  # mm: DELTCP 0.2905 rad, YCP(W) -28.05 mm
CONTACT_TREAD_AT, CONTACT_FLANGE_AT = 6.0, 6.5  # mm: DELTCP 0.4176 and 1.1591 rad


@pytest.fixture(scope="module")
def tables():
    w, r = PROFILES / "MBench_S1002_v3.prw", PROFILES / "MBench_UIC60_v3.prr"
    assert w.is_file() and r.is_file(), f"validation profiles missing from {PROFILES}"
    wheel, rail = load_profile(str(w)), load_profile(str(r))
    return contact_tables(wheel.y, wheel.z, rail.y, rail.z, r0=0.46, gauge=1.435,
                          taping_half=0.75, u_max=0.012, n_u=481)


def test_tread_contact_matches_contact_a22(tables):
    u = np.asarray(tables.u)
    for y, delta, y_w, z_w in CONTACT_A22:
        i = int(np.argmin(np.abs(u - y * 1e-3)))
        assert abs(u[i] - y * 1e-3) < 1e-7
        assert np.degrees(tables.angle_tread[i]) == pytest.approx(np.degrees(delta), abs=0.3), y
        assert tables.y_tread[i] * 1e3 == pytest.approx(y_w, abs=0.6), y
        assert (tables.r_tread[i] - 0.46) * 1e3 == pytest.approx(z_w, abs=0.04), y


def test_regime_changes_are_bracketed_by_contact_a22(tables):
    jumps = np.asarray(tables.jumps) * 1e3
    root = jumps[(jumps > 4.0) & (jumps < 6.0)]
    assert root.size == 1
    # CONTACT (12 mrad yaw) has jumped by 5.0 mm; at zero yaw ours may come a little later
    assert 4.5 < root[0] < CONTACT_FLANGE_ROOT_BY + 0.2, root
    onset = float(tables.onset) * 1e3
    # CONTACT: still on the tread at 6.0 mm, on the flange at 6.5 mm (15.6 mrad yaw)
    assert CONTACT_TREAD_AT < onset < CONTACT_FLANGE_AT + 0.2, onset
