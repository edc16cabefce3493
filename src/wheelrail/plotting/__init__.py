"""Figures (matplotlib, Agg backend), in engineering units.

Imports ``analysis`` and everything below it; never ``io``, ``jobs`` or ``cli``.
"""

from .figures import plot_run as plot_run
from .figures import plot_lateral as plot_lateral
from .figures import plot_yaw as plot_yaw
from .figures import plot_spin as plot_spin
from .figures import plot_normal_loads as plot_normal_loads
from .figures import plot_sliding as plot_sliding
from .figures import save as save
