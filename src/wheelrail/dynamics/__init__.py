"""The vehicle: :mod:`.vehicle` (bodies, suspension, equations of motion), :mod:`.simulation`
(diffrax solves; :mod:`.fixed_step`, constant steps on a uniform save grid as a scan) and
:mod:`.stability` (linear critical speed).

Imports ``contact``, ``track`` and ``_util``; never ``profiles`` (they meet only through the
contact-geometry interface).
"""

from .adjoint import ReplayConfig as ReplayConfig
from .adjoint import chunk_length as chunk_length
from .adjoint import solve_discrete_adjoint as solve_discrete_adjoint
from .fixed_step import block_length as block_length
from .fixed_step import scan_solve as scan_solve
from .fixed_step import uniform_plan as uniform_plan
from .initial import LEADING_STATES as LEADING_STATES
from .initial import lateral_kick as lateral_kick
from .parameters import FIELDS as FIELDS
from .parameters import Parameter as Parameter
from .parameters import ParameterError as ParameterError
from .parameters import ParameterVector as ParameterVector
from .parameters import get_parameter as get_parameter
from .parameters import parameter_names as parameter_names
from .parameters import parameter_table as parameter_table
from .parameters import resolve as resolve
from .parameters import set_parameter as set_parameter
from .parameters import si_unit as si_unit
from .parameters import with_parameters as with_parameters
from .simulation import simulate as simulate
from .simulation import solve as solve
from .simulation import Solution as Solution
from .simulation import make_solver as make_solver
from .simulation import make_adjoint as make_adjoint
from .simulation import choose_solver as choose_solver
from .simulation import postprocess as postprocess
from .simulation import result_message as result_message
from .simulation import scaled_field as scaled_field
from .simulation import state_scale as state_scale
from .simulation import STIFF_SPEED as STIFF_SPEED
from .simulation import CHECKPOINTS as CHECKPOINTS
from .stability import BOGIE_MODE_RATIO as BOGIE_MODE_RATIO
from .stability import CriticalSpeed as CriticalSpeed
from .stability import carbody_ratio as carbody_ratio
from .stability import critical_speed as critical_speed
from .stability import eigenvalues as eigenvalues
from .stability import check_mode as check_mode
from .stability import equilibrium as equilibrium
from .stability import gear_lateral_indices as gear_lateral_indices
from .stability import jacobian as jacobian
from .stability import oscillatory_growth as oscillatory_growth
from .vehicle import Bodies as Bodies
from .vehicle import Suspension as Suspension
from .vehicle import Wheelsets as Wheelsets
from .vehicle import strongly_typed as strongly_typed
from .vehicle import Traction as Traction
from .vehicle import VehicleModel as VehicleModel
from .vehicle import RunArgs as RunArgs
from .vehicle import TrackInputs as TrackInputs
from .vehicle import vector_field as vector_field
from .vehicle import PARENT_TRACK as PARENT_TRACK
from .vehicle import PARENT_NONE as PARENT_NONE
from .vehicle import PARENT_CARBODY as PARENT_CARBODY
