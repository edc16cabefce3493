"""wheelrail: differentiable lateral dynamics of railway vehicles with two-point wheel–rail
contact (Sapronova, *Theoretical studies of horizontal dynamics parameters of the wheel–rail
kinematic pair*), in JAX and diffrax.

Subpackages, bottom to top (each may import only those below it; ``tests/test_layout.py``
checks this)::

    cli ─▶ jobs ─▶ io, plotting ─▶ analysis ─▶ dynamics, profiles ─▶ contact, track ─▶ _util

* :mod:`wheelrail.contact` — the paper's contact laws: Tkachenko's adhesion law and the tread
  creepages, eqs. (1)–(7) (``contact/creep.py``); flange contact, eqs. (11)–(15)
  (``contact/flange.py``); two-point contact and load redistribution, eqs. (8)–(10), (16)–(18)
  (``contact/wheelset.py``); the conical wheel; Hertz/Kalker; Polach; the wear number Tγ
  (``contact/wear.py``); the two interfaces :class:`AbstractCreepLaw` and
  :class:`AbstractContactGeometry` (``contact/base.py``);
* :mod:`wheelrail.track` — curves, transitions, cant, irregularities, the switch blade;
* :mod:`wheelrail.profiles` — wheel/rail profiles, contact tables, EN 15302 conicity;
* :mod:`wheelrail.dynamics` — the vehicle's equations of motion (conventions: x forward, y left,
  z up, yaw anticlockwise; wheel j = 1 right, j = 2 left), diffrax solves, linear stability,
  the parameters by their vehicle-file keys;
* :mod:`wheelrail.analysis` — sweeps, sensitivities, nonlinear critical speed, identification,
  safety indicators, metrics;
* :mod:`wheelrail.io` — every file format (vehicle, track, curve, profile, configuration files)
  on one field-reader toolkit, result tables, the bundled data;
* :mod:`wheelrail.plotting` — figures; :mod:`wheelrail.jobs` — load → compute → write;
  :mod:`wheelrail.cli` — the command line.

Importing wheelrail turns on JAX's 64-bit mode, here and nowhere else (the project needs x64
everywhere).
"""

import jax

jax.config.update("jax_enable_x64", True)


from ._util import InputError as InputError  # noqa: E402
from ._util import RangeWarning as RangeWarning  # noqa: E402
from ._util import range_checks as range_checks  # noqa: E402
from ._util import SolveError as SolveError  # noqa: E402
from .contact import POLACH_DRY as POLACH_DRY  # noqa: E402
from .contact import POLACH_WET as POLACH_WET  # noqa: E402
from .contact import PolachLaw as PolachLaw  # noqa: E402
from .contact import KalkerLinear as KalkerLinear  # noqa: E402
from .contact import hertz_ellipse as hertz_ellipse  # noqa: E402
from .contact import kalker_coefficients as kalker_coefficients  # noqa: E402
from .contact import kalker_stiffness as kalker_stiffness  # noqa: E402
from .contact import ConicalWheel as ConicalWheel  # noqa: E402
from .contact import FlangeContact as FlangeContact  # noqa: E402
from .contact import TkachenkoLaw as TkachenkoLaw  # noqa: E402
from .contact import WheelContact as WheelContact  # noqa: E402
from .contact import flange_forces as flange_forces  # noqa: E402
from .contact import flange_sliding_velocity as flange_sliding_velocity  # noqa: E402
from .contact import tkachenko_k as tkachenko_k  # noqa: E402
from .contact import tread_creepages as tread_creepages  # noqa: E402
from .contact import wheelset_contact as wheelset_contact  # noqa: E402
from .contact import wear_numbers as wear_numbers  # noqa: E402
from .contact import AbstractCreepLaw as AbstractCreepLaw  # noqa: E402
from .contact import AbstractContactGeometry as AbstractContactGeometry  # noqa: E402
from .track import Irregularity as Irregularity  # noqa: E402
from .track import IrregularityError as IrregularityError  # noqa: E402
from .track import Track as Track  # noqa: E402
from .track import TrackElement as TrackElement  # noqa: E402
from .track import Turnout as Turnout  # noqa: E402
from .track import build_track as build_track  # noqa: E402
from .track import build_turnout as build_turnout  # noqa: E402
from .track import cant_deficiency as cant_deficiency  # noqa: E402
from .track import generate_irregularity as generate_irregularity  # noqa: E402
from .track import straight_track as straight_track  # noqa: E402
from .track import total_reaction as total_reaction  # noqa: E402
from .profiles import Profile as Profile  # noqa: E402
from .profiles import ProfileError as ProfileError  # noqa: E402
from .profiles import ProfileGeometry as ProfileGeometry  # noqa: E402
from .profiles import cant as cant  # noqa: E402
from .profiles import contact_tables as contact_tables  # noqa: E402
from .profiles import equivalent_conicity_annex_b as equivalent_conicity_annex_b  # noqa: E402
from .profiles import equivalent_conicity_annex_c as equivalent_conicity_annex_c  # noqa: E402
from .profiles import worn_wheel as worn_wheel  # noqa: E402
from .dynamics import RunArgs as RunArgs  # noqa: E402
from .dynamics import Solution as Solution  # noqa: E402
from .dynamics import VehicleModel as VehicleModel  # noqa: E402
from .dynamics import critical_speed as critical_speed  # noqa: E402
from .dynamics import eigenvalues as eigenvalues  # noqa: E402
from .dynamics import equilibrium as equilibrium  # noqa: E402
from .dynamics import simulate as simulate  # noqa: E402
from .dynamics import solve as solve  # noqa: E402
from .dynamics import vector_field as vector_field  # noqa: E402
from .dynamics import parameter_names as parameter_names  # noqa: E402
from .dynamics import parameter_table as parameter_table  # noqa: E402
from .dynamics import get_parameter as get_parameter  # noqa: E402
from .dynamics import set_parameter as set_parameter  # noqa: E402
from .dynamics import with_parameters as with_parameters  # noqa: E402
from .dynamics import ParameterError as ParameterError  # noqa: E402
from .analysis import climb_risk as climb_risk  # noqa: E402
from .analysis import LimitState as LimitState  # noqa: E402
from .analysis import limit_criteria as limit_criteria  # noqa: E402
from .analysis import run_limit_state as run_limit_state  # noqa: E402
from .analysis import nadal_limit as nadal_limit  # noqa: E402
from .analysis import prudhomme_limit as prudhomme_limit  # noqa: E402
from .analysis import y_over_q_from_contact as y_over_q_from_contact  # noqa: E402
from .analysis import FitResult as FitResult  # noqa: E402
from .analysis import CreepFit as CreepFit  # noqa: E402
from .analysis import CurveContact as CurveContact  # noqa: E402
from .analysis import fit_creep_law as fit_creep_law  # noqa: E402
from .analysis import TKACHENKO_KEYS as TKACHENKO_KEYS  # noqa: E402
from .analysis import ParameterSpace as ParameterSpace  # noqa: E402
from .analysis import fit as fit  # noqa: E402
from .analysis import gauge_check as gauge_check  # noqa: E402
from .analysis import identifiability as identifiability  # noqa: E402
from .analysis import normalise_gauge as normalise_gauge  # noqa: E402
from .analysis import run_sweep as run_sweep  # noqa: E402
from .analysis import grid as grid  # noqa: E402
from .analysis import sensitivities as sensitivities  # noqa: E402
from .analysis import nonlinear_critical_speed as nonlinear_critical_speed  # noqa: E402
from .analysis import continue_limit_cycles as continue_limit_cycles  # noqa: E402
from .analysis import fold_gradient as fold_gradient  # noqa: E402
from .analysis import periodic_orbit as periodic_orbit  # noqa: E402
from .analysis import stability_map as stability_map  # noqa: E402
from .analysis import hunting_metrics as hunting_metrics  # noqa: E402
from .io import TrackFileError as TrackFileError  # noqa: E402
from .io import load_track as load_track  # noqa: E402
from .io import load_irregularity as load_irregularity  # noqa: E402
from .io import AdhesionCurve as AdhesionCurve  # noqa: E402
from .io import CurveError as CurveError  # noqa: E402
from .io import FitConfigError as FitConfigError  # noqa: E402
from .io import TimeHistory as TimeHistory  # noqa: E402
from .io import load_adhesion_curve as load_adhesion_curve  # noqa: E402
from .io import load_fit_config as load_fit_config  # noqa: E402
from .io import load_time_history as load_time_history  # noqa: E402
from .io import load_profile as load_profile  # noqa: E402
from .io import VehicleFileError as VehicleFileError  # noqa: E402
from .io import bundled_vehicle as bundled_vehicle  # noqa: E402
from .io import bundled_vehicle_path as bundled_vehicle_path  # noqa: E402
from .io import load_vehicle as load_vehicle  # noqa: E402
from .io import vehicle_from_dict as vehicle_from_dict  # noqa: E402
from .io import load_sweep_config as load_sweep_config  # noqa: E402
from .io import load_sensitivity_config as load_sensitivity_config  # noqa: E402
from .io import data_path as data_path  # noqa: E402
from .io import solution_columns as solution_columns  # noqa: E402
from .io import write_csv as write_csv  # noqa: E402
from .jobs import run_fit_config as run_fit_config  # noqa: E402
from . import analysis, contact, dynamics, io, jobs, plotting, profiles, track  # noqa: E402, F401

__version__ = "0.1.0"

__all__ = [
    "AbstractContactGeometry", "AbstractCreepLaw", "AdhesionCurve", "ConicalWheel",
    "CreepFit", "CurveContact", "CurveError", "FitConfigError", "FitResult", "FlangeContact", "InputError",
    "Irregularity", "IrregularityError", "KalkerLinear", "POLACH_DRY", "POLACH_WET",
    "ParameterError", "ParameterSpace", "PolachLaw", "Profile", "ProfileError",
    "ProfileGeometry", "RunArgs", "Solution", "SolveError", "TKACHENKO_KEYS", "TimeHistory",
    "TkachenkoLaw",
    "Track", "TrackElement", "TrackFileError", "Turnout", "VehicleFileError", "VehicleModel",
    "WheelContact", "build_track", "build_turnout", "bundled_vehicle", "bundled_vehicle_path",
    "cant", "cant_deficiency", "climb_risk", "contact_tables", "continue_limit_cycles",
    "critical_speed", "data_path", "fold_gradient", "periodic_orbit",
    "eigenvalues", "equilibrium", "equivalent_conicity_annex_b",
    "equivalent_conicity_annex_c", "fit", "fit_creep_law", "flange_forces", "flange_sliding_velocity",
    "gauge_check", "generate_irregularity", "get_parameter", "grid", "hertz_ellipse",
    "hunting_metrics", "identifiability", "kalker_coefficients", "kalker_stiffness",
    "load_adhesion_curve", "load_fit_config", "load_irregularity", "load_profile",
    "load_sensitivity_config", "load_sweep_config", "load_time_history", "load_track",
    "load_vehicle", "LimitState", "limit_criteria", "nadal_limit", "nonlinear_critical_speed",
    "normalise_gauge",
    "parameter_names", "parameter_table", "prudhomme_limit", "run_fit_config",
    "run_limit_state", "run_sweep",
    "sensitivities", "set_parameter", "simulate", "solution_columns", "solve",
    "stability_map", "straight_track", "tkachenko_k", "total_reaction", "tread_creepages",
    "vector_field", "vehicle_from_dict", "wear_numbers", "wheelset_contact", "with_parameters",
    "worn_wheel",
    "write_csv", "y_over_q_from_contact", "RangeWarning", "range_checks",
]
