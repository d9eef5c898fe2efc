"""The one table of role adapters: (role, message type) -> Adapter, joined explicitly from the
adapter modules of each message family. The supported types of a role are its keys."""

from __future__ import annotations

from sttlog.io.adapters import ardupilot, mavros, px4, ros
from sttlog.io.adapters.base import Adapter
from sttlog.io.columns import FieldRequest

#: (role, message type) -> Adapter, in the order the families are listed here.
ADAPTERS: dict[tuple[str, str], Adapter] = {**ros.TABLE, **px4.TABLE, **mavros.TABLE,
                                             **ardupilot.TABLE}


def supported_types(role: str) -> tuple[str, ...]:
    """Message types that can play ``role``, in registry order."""
    return tuple(t for r, t in ADAPTERS if r == role)


def merged_request(reqs: list[FieldRequest]) -> FieldRequest:
    """Union of several requests on one topic (order kept)."""
    arrays = tuple(dict.fromkeys(a for r in reqs for a in r.arrays))
    first = tuple(dict.fromkeys(a for r in reqs for a in r.first))
    return FieldRequest(arrays, first)
