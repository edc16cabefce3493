"""wheelrail: differentiable lateral dynamics of railway vehicles with two-point wheel–rail
contact (Sapronova, *Theoretical studies of horizontal dynamics parameters of the wheel–rail
kinematic pair*), in JAX and diffrax.

Where things live:

* :mod:`wheelrail.contact.creep` — Tkachenko's adhesion law and tread creepages, eqs. (1)–(7);
* :mod:`wheelrail.contact.flange` — flange (crest) contact, Coulomb friction, eqs. (11)–(15);
* :mod:`wheelrail.contact.wheelset` — two-point contact and load redistribution, eqs. (8)–(10), (16)–(18);
* :mod:`wheelrail.contact.geometry` — contact geometry (conical wheel with a flange);
* :mod:`wheelrail.profiles.profile`, :mod:`wheelrail.profiles.tables` — wheel/rail profiles and the
  contact geometry computed from them; :mod:`wheelrail.profiles.conicity` — EN 15302 equivalent
  conicity; :mod:`wheelrail.contact.hertz` — Hertz ellipse and Kalker's linear creep coefficients;
* :mod:`wheelrail.contact.polach` — Polach's (2005) creep-force law; :mod:`wheelrail.io.curves` — the CSV
  format of measured curves; :mod:`wheelrail.analysis.identification` — fitting a_x…g_y, Ψ0, f0
  (losses, optimisers, identifiability); :mod:`wheelrail.jobs.fit` — ``wheelrail fit``;
* :mod:`wheelrail.track.layout` — curves, transitions, cant and the curving terms;
  :mod:`wheelrail.track.irregularity` — lateral alignment from files or spectra;
  :mod:`wheelrail.track.turnout`, :mod:`wheelrail.jobs.turnout` — the switch blade (phases I–III,
  eqs. 16–18 of the turnout section); :mod:`wheelrail.analysis.safety` — Nadal, Y/Q, ΣY, climb risk;
* :mod:`wheelrail.dynamics.vehicle` — equations of motion and the conventions (x forward, y left, z up,
  yaw anticlockwise; wheel j = 1 right, j = 2 left);
* :mod:`wheelrail.io.vehicle_file` — the TOML vehicle format; :mod:`wheelrail.dynamics.simulation` — diffrax
  runs; :mod:`wheelrail.dynamics.stability` — linear critical speed; :mod:`wheelrail.jobs.paper` — the
  reproduction of the paper's straight-track results; :mod:`wheelrail.cli.main` — the command line.

Importing wheelrail turns on JAX's 64-bit mode (the project needs x64 everywhere).
"""

import jax

jax.config.update("jax_enable_x64", True)

from ._util.errors import InputError, SolveError  # noqa: E402
from .contact.wheelset import WheelContact, wheelset_contact  # noqa: E402
from .contact.creep import TkachenkoLaw, tkachenko_k, tread_creepages  # noqa: E402
from .contact.flange import FlangeContact, flange_forces, flange_sliding_velocity  # noqa: E402
from .contact.geometry import ConicalWheel  # noqa: E402
from .dynamics.simulation import Solution, simulate, solve  # noqa: E402
from .dynamics.stability import critical_speed, eigenvalues, equilibrium  # noqa: E402
from .dynamics.vehicle import RunArgs, VehicleModel, vector_field  # noqa: E402
from .io.vehicle_file import VehicleFileError, load_vehicle, vehicle_from_dict  # noqa: E402
from .io.bundled import bundled_vehicle, bundled_vehicle_path  # noqa: E402
from .profiles.profile import Profile, ProfileError, cant, load_profile, worn_wheel  # noqa: E402
from .profiles.tables import ProfileGeometry, contact_tables  # noqa: E402
from .profiles.conicity import equivalent_conicity_annex_b, equivalent_conicity_annex_c  # noqa: E402
from .contact.hertz import KalkerLinear, hertz_ellipse, kalker_coefficients, kalker_stiffness  # noqa: E402
from .contact.polach import POLACH_DRY, POLACH_WET, PolachLaw  # noqa: E402
from .io.curves import (  # noqa: E402
    AdhesionCurve, CurveError, TimeHistory, load_adhesion_curve, load_time_history,
)
from .analysis.identification import (  # noqa: E402
    FitResult, ParameterSpace, fit, gauge_check, identifiability, normalise_gauge,
)
from .jobs.fit import FitConfigError, load_fit_config, run_fit_config  # noqa: E402
from .track.layout import Track, TrackElement, build_track, cant_deficiency, straight_track  # noqa: E402
from .track.irregularity import (  # noqa: E402
    Irregularity, IrregularityError, generate_irregularity, load_irregularity,
)
from .track.turnout import Turnout, build_turnout, total_reaction  # noqa: E402
from .io.track_file import TrackFileError, load_track  # noqa: E402
from .analysis.safety import climb_risk, nadal_limit, prudhomme_limit, y_over_q_from_contact  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "InputError",
    "SolveError",
    "Irregularity",
    "TrackFileError",
    "load_track",
    "IrregularityError",
    "Track",
    "TrackElement",
    "Turnout",
    "build_track",
    "build_turnout",
    "cant_deficiency",
    "climb_risk",
    "generate_irregularity",
    "load_irregularity",
    "nadal_limit",
    "prudhomme_limit",
    "straight_track",
    "total_reaction",
    "y_over_q_from_contact",
    "AdhesionCurve",
    "CurveError",
    "FitConfigError",
    "FitResult",
    "POLACH_DRY",
    "POLACH_WET",
    "ParameterSpace",
    "PolachLaw",
    "TimeHistory",
    "fit",
    "gauge_check",
    "identifiability",
    "load_adhesion_curve",
    "load_fit_config",
    "load_time_history",
    "normalise_gauge",
    "run_fit_config",
    "KalkerLinear",
    "Profile",
    "ProfileError",
    "ProfileGeometry",
    "cant",
    "contact_tables",
    "equivalent_conicity_annex_b",
    "equivalent_conicity_annex_c",
    "hertz_ellipse",
    "kalker_coefficients",
    "kalker_stiffness",
    "load_profile",
    "worn_wheel",
    "ConicalWheel",
    "FlangeContact",
    "RunArgs",
    "Solution",
    "TkachenkoLaw",
    "VehicleFileError",
    "VehicleModel",
    "WheelContact",
    "bundled_vehicle",
    "bundled_vehicle_path",
    "critical_speed",
    "eigenvalues",
    "equilibrium",
    "flange_forces",
    "flange_sliding_velocity",
    "load_vehicle",
    "simulate",
    "solve",
    "tkachenko_k",
    "tread_creepages",
    "vector_field",
    "vehicle_from_dict",
    "wheelset_contact",
]
