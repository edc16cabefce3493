"""Every file format, read and written: vehicle, track, curve and configuration files (TOML,
CSV), result tables, the bundled data.

Imports ``analysis`` and everything below it; never ``plotting``, ``jobs`` or ``cli``.
"""

from .bundled import bundled_vehicle_path as bundled_vehicle_path
from .bundled import bundled_vehicle as bundled_vehicle
from .bundled import data_path as data_path
from .bundled import BUNDLED as BUNDLED
from .curves import CurveError as CurveError
from .curves import AdhesionCurve as AdhesionCurve
from .curves import TimeHistory as TimeHistory
from .curves import load_adhesion_curve as load_adhesion_curve
from .curves import load_time_history as load_time_history
from .curves import write_adhesion_curve as write_adhesion_curve
from .curves import write_time_history as write_time_history
from .results import solution_columns as solution_columns
from .results import write_csv as write_csv
from .._util.files import atomic_write as atomic_write
from .._util.files import json_safe as json_safe
from .toml import read_toml as read_toml
from .toml import read_section as read_section
from .track_file import GAUGES as GAUGES
from .track_file import MIN_RADIUS as MIN_RADIUS
from .track_file import TrackFileError as TrackFileError
from .track_file import format_summary as format_summary
from .track_file import load_track as load_track
from .track_file import track_from_dict as track_from_dict
from .track_file import track_summary as track_summary
from .vehicle_file import VehicleFileError as VehicleFileError
from .vehicle_file import load_vehicle as load_vehicle
from .vehicle_file import vehicle_from_dict as vehicle_from_dict
from .vehicle_file import SCHEMA as SCHEMA
