"""The vehicle: :mod:`.vehicle` (bodies, suspension, equations of motion), :mod:`.simulation`
(diffrax solves) and :mod:`.stability` (linear critical speed).

Imports ``contact``, ``track`` and ``_util``; never ``profiles`` (they meet only through the
contact-geometry interface).
"""

from .simulation import simulate as simulate
from .simulation import solve as solve
from .simulation import Solution as Solution
from .simulation import make_solver as make_solver
from .simulation import choose_solver as choose_solver
from .simulation import STIFF_SPEED as STIFF_SPEED
from .stability import BOGIE_MODE_RATIO as BOGIE_MODE_RATIO
from .stability import CriticalSpeed as CriticalSpeed
from .stability import carbody_ratio as carbody_ratio
from .stability import critical_speed as critical_speed
from .stability import eigenvalues as eigenvalues
from .stability import equilibrium as equilibrium
from .stability import jacobian as jacobian
from .vehicle import Bodies as Bodies
from .vehicle import Suspension as Suspension
from .vehicle import Wheelsets as Wheelsets
from .vehicle import Traction as Traction
from .vehicle import VehicleModel as VehicleModel
from .vehicle import RunArgs as RunArgs
from .vehicle import TrackInputs as TrackInputs
from .vehicle import vector_field as vector_field
from .vehicle import PARENT_TRACK as PARENT_TRACK
from .vehicle import PARENT_NONE as PARENT_NONE
from .vehicle import PARENT_CARBODY as PARENT_CARBODY
