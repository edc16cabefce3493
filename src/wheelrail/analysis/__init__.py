"""Computations on top of the vehicle: sweeps, sensitivities, critical speeds, identification,
safety indicators and run metrics.

Imports ``dynamics``, ``profiles``, ``contact``, ``track``, ``_util``; never ``io``, ``plotting``,
``jobs`` or ``cli``.
"""

from .identification import TKACHENKO_KEYS as TKACHENKO_KEYS
from .identification import ALL_KEYS as ALL_KEYS
from .identification import BOUNDS as BOUNDS
from .identification import GAUGE_FIXED as GAUGE_FIXED
from .identification import GAUGE_DIRECTIONS as GAUGE_DIRECTIONS
from .identification import ParameterSpace as ParameterSpace
from .identification import QuasiStaticData as QuasiStaticData
from .identification import DynamicData as DynamicData
from .identification import quasi_static_data as quasi_static_data
from .identification import dynamic_data as dynamic_data
from .identification import quasi_static_residuals as quasi_static_residuals
from .identification import dynamic_residuals as dynamic_residuals
from .identification import apply_parameters as apply_parameters
from .identification import model_parameters as model_parameters
from .identification import normalise_gauge as normalise_gauge
from .identification import FitResult as FitResult
from .identification import fit as fit
from .identification import identifiability as identifiability
from .identification import gauge_check as gauge_check
from .identification import combination_label as combination_label
from .safety import NADAL_EN14363 as NADAL_EN14363
from .safety import ClimbRisk as ClimbRisk
from .safety import axle_lateral_force as axle_lateral_force
from .safety import check_nadal_inputs as check_nadal_inputs
from .safety import climb_risk as climb_risk
from .safety import nadal_limit as nadal_limit
from .safety import prudhomme_limit as prudhomme_limit
from .safety import wheel_y_over_q as wheel_y_over_q
from .safety import y_over_q_from_contact as y_over_q_from_contact
from .metrics import hunting_metrics as hunting_metrics
