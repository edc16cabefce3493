"""Wheel and rail profiles and the contact geometry computed from them: :mod:`.profile`
(the profile type, the standard profiles, wear, the SIMPACK/CSV readers), :mod:`.tables`
(contact-point tables, :class:`ProfileGeometry`) and :mod:`.conicity` (EN 15302).

Imports ``contact`` (the contact-geometry interface) and ``_util``; never ``dynamics``.
"""

from .conicity import conicity_table as conicity_table
from .conicity import equivalent_conicity_annex_b as equivalent_conicity_annex_b
from .conicity import equivalent_conicity_annex_c as equivalent_conicity_annex_c
from .profile import BUILTIN_PROFILES as BUILTIN_PROFILES
from .profile import S1002_MIN_FLANGE_THICKNESS as S1002_MIN_FLANGE_THICKNESS
from .profile import Profile as Profile
from .profile import ProfileError as ProfileError
from .profile import cant as cant
from .profile import flange_height as flange_height
from .profile import flange_qr as flange_qr
from .profile import flange_thickness as flange_thickness
from .profile import gost_loco_tyre as gost_loco_tyre
from .profile import head_width as head_width
from .profile import r65 as r65
from .profile import s1002 as s1002
from .profile import s1002_exact_z as s1002_exact_z
from .profile import top_of_rail as top_of_rail
from .profile import translate as translate
from .profile import uic60 as uic60
from .profile import worn_wheel as worn_wheel
from .profile import worn_wheel_z as worn_wheel_z
from .tables import ContactTables as ContactTables
from .tables import contact_tables as contact_tables
from .tables import ProfileGeometry as ProfileGeometry
from .tables import catmull_rom as catmull_rom
from .tables import geometry_from_tables as geometry_from_tables
from .tables import build_profile_geometry as build_profile_geometry
from .tables import gauge_point as gauge_point
