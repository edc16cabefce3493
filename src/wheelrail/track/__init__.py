"""The track (bottom layer, beside ``contact``): :mod:`.layout` (straight, spiral, curve, cant),
:mod:`.irregularity` (lateral alignment from files or spectra) and :mod:`.turnout` (the switch
blade, phases I–III).

Imports only ``wheelrail._util``.
"""

from .irregularity import IrregularityError as IrregularityError
from .irregularity import Irregularity as Irregularity
from .irregularity import DEFAULT_TAPER as DEFAULT_TAPER
from .irregularity import MIN_SAMPLES as MIN_SAMPLES
from .irregularity import MAX_INTERVALS as MAX_INTERVALS
from .irregularity import check_samples as check_samples
from .irregularity import SPECTRA as SPECTRA
from .irregularity import FRA_ALIGNMENT as FRA_ALIGNMENT
from .irregularity import ERRI_ALIGNMENT as ERRI_ALIGNMENT
from .irregularity import spectrum_psd as spectrum_psd
from .irregularity import spectrum_variance as spectrum_variance
from .irregularity import generate_samples as generate_samples
from .irregularity import generate_irregularity as generate_irregularity
from .irregularity import estimate_psd as estimate_psd
from .layout import Track as Track
from .layout import TrackElement as TrackElement
from .layout import build_track as build_track
from .layout import straight_track as straight_track
from .layout import GRAVITY as GRAVITY
from .layout import cant_deficiency as cant_deficiency
from .layout import balance_speed as balance_speed
from .turnout import Turnout as Turnout
from .turnout import TURNOUT_STANDARDS as TURNOUT_STANDARDS
from .turnout import build_turnout as build_turnout
from .turnout import total_reaction as total_reaction
from .turnout import phases as phases
