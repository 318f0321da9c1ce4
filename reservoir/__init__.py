"""Echo state networks for the RECNA controller (numpy, scipy, numba; usable on its own).

>>> from reservoir import ESN, OnlineESN, nmse
>>> esn = ESN.preset("RECNA2", input_dim=34, seed=0)
>>> esn.fit(U, Y, washout=100)            # doctest: +SKIP
>>> y = esn.step(u)                       # doctest: +SKIP
>>> online = OnlineESN(ESN.preset("RECNA1", input_dim=34, seed=0))   # RLS readout
>>> y = online.step(u, target)            # doctest: +SKIP

See docs/reservoir.md for the equations, the API and the file format.
"""

from reservoir.config import PRESETS, ESNConfig, format_pools, parse_pools
from reservoir.esn import ESN, ensemble
from reservoir.io import ReservoirFileError
from reservoir.metrics import RollingNMSE, nmse
from reservoir.online import OnlineESN
from reservoir.ridge import RidgeAccumulator
from reservoir.rls import RLSParams, RLSReadout

__all__ = ["ESN", "ESNConfig", "OnlineESN", "PRESETS", "RLSParams", "RLSReadout", "ReservoirFileError",
           "RidgeAccumulator", "RollingNMSE", "ensemble", "format_pools", "nmse", "parse_pools"]
