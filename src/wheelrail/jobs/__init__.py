"""Jobs: load → compute → write, all or nothing (paper, turnout, sweep, sensitivity, fit,
critical speed).

Imports ``io``, ``plotting`` and everything below; never ``cli``.
"""

