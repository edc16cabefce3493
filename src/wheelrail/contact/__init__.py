"""Contact mechanics, the paper's physics core (bottom layer, beside ``track``).

* :mod:`.creep` — Tkachenko's adhesion law and the tread creepages, eqs. (1)–(7);
* :mod:`.flange` — flange (crest) contact with Coulomb friction, eqs. (11)–(15);
* :mod:`.wheelset` — two-point contact of a wheelset, load redistribution, eqs. (8)–(10), (16)–(18);
* :mod:`.geometry` — the conical wheel with a flange (contact geometry);
* :mod:`.hertz` — Hertz ellipse and Kalker's linear creep coefficients;
* :mod:`.polach` — Polach's (2005) creep-force law;
* :mod:`.wear` — the wear number Tγ (frictional power per metre rolled) of tread and flange;
* :mod:`.smooth` — the smooth |x|, sign and onset ramps that keep gradients finite.

Imports only ``wheelrail._util``.
"""

from .smooth import smooth_abs as smooth_abs
from .smooth import smooth_sign as smooth_sign
from .smooth import smooth_pos as smooth_pos
from .smooth import onset_ramp as onset_ramp
from .base import AbstractCreepLaw as AbstractCreepLaw
from .base import AbstractContactGeometry as AbstractContactGeometry
from .creep import TkachenkoLaw as TkachenkoLaw
from .creep import tkachenko_k as tkachenko_k
from .creep import tread_creepages as tread_creepages
from .flange import FlangeContact as FlangeContact
from .flange import flange_sliding_velocity as flange_sliding_velocity
from .flange import flange_forces as flange_forces
from .geometry import ConicalWheel as ConicalWheel
from .geometry import SIDE as SIDE
from .wheelset import WheelContact as WheelContact
from .wheelset import wheelset_contact as wheelset_contact
from .wheelset import CONTACT_FIELDS as CONTACT_FIELDS
from .hertz import KALKER_TABLE_E3 as KALKER_TABLE_E3
from .hertz import KalkerLinear as KalkerLinear
from .hertz import hertz_ellipse as hertz_ellipse
from .hertz import hertz_mn as hertz_mn
from .hertz import hertz_theta as hertz_theta
from .hertz import kalker_coefficients as kalker_coefficients
from .hertz import kalker_stiffness as kalker_stiffness
from .hertz import relative_curvatures as relative_curvatures
from .hertz import scale_tkachenko as scale_tkachenko
from .polach import POLACH_DRY as POLACH_DRY
from .polach import POLACH_WET as POLACH_WET
from .polach import PolachLaw as PolachLaw
from .polach import adhesion_curve as adhesion_curve
from .wear import creep_wear_number as creep_wear_number
from .wear import sliding_wear_number as sliding_wear_number
from .wear import wear_numbers as wear_numbers
