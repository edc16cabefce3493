"""Figures (matplotlib, Agg backend), in engineering units.

Imports ``analysis`` and everything below it; never ``io``, ``jobs`` or ``cli``.
"""

from .critical_speed import plot_bifurcation as plot_bifurcation
from .critical_speed import plot_stability_map as plot_stability_map
from .figures import plot_run as plot_run
from .figures import plot_lateral as plot_lateral
from .figures import plot_yaw as plot_yaw
from .figures import plot_spin as plot_spin
from .figures import plot_normal_loads as plot_normal_loads
from .figures import plot_sliding as plot_sliding
from .figures import plot_profile_pair as plot_profile_pair
from .figures import render as render
from .figures import save as save
from .fit import plot_fit as plot_fit
from .sensitivity import plot_elasticities as plot_elasticities
from .sweep import plot_sweep as plot_sweep
from .sweep import axis_label as axis_label
from .turnout import plot_turnout as plot_turnout
