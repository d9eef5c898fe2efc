"""Coefficient identification: a_psi and a_beta (paper eqs. 17-18) by regression.

>>> from sttlog.identify import identify
>>> ident = identify(log)             # log: sttlog.flightlog.FlightLog
>>> ident.a_psi.value, ident.a_psi.ci95
"""

from sttlog.identify.core import identify
from sttlog.identify.result import Coefficient, FitData, Identification, Selection

__all__ = ["Coefficient", "FitData", "Identification", "Selection", "identify"]
