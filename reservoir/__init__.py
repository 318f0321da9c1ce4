"""Echo state networks for the RECNA controller (numpy/scipy only, usable on its own).

>>> from reservoir import ESN, nmse
>>> esn = ESN.preset("RECNA2", input_dim=34, seed=0)
>>> esn.fit(U, Y, washout=100)            # doctest: +SKIP
>>> y = esn.step(u)                       # doctest: +SKIP

See docs/reservoir.md for the equations, the API and the file format.
"""

from reservoir.config import PRESETS, ESNConfig, format_pools, parse_pools
from reservoir.esn import ESN, ensemble
from reservoir.io import ReservoirFileError
from reservoir.metrics import nmse
from reservoir.ridge import RidgeAccumulator

__all__ = ["ESN", "ESNConfig", "PRESETS", "ReservoirFileError", "RidgeAccumulator", "ensemble",
           "format_pools", "nmse", "parse_pools"]
