"""Message definitions for bags that store none: a distro's standard types plus folders.

rosbag2 sqlite3 bags recorded before Iron (Foxy, Galactic, Humble) hold no message
definitions. Their messages are read with the standard types of the distro that recorded
them (rosbags' typestores, :class:`rosbags.typesys.Stores`) plus definitions for packages a
typestore lacks:

1. the user's folders of ``.msg`` / ``.idl`` files (``[types] paths`` in the config,
   ``--msg-path``): a ``.msg`` file ``<pkg>/msg/<Type>.msg`` (or ``<pkg>/<Type>.msg``)
   defines ``<pkg>/msg/<Type>``; an ``.idl`` file names its own modules;
2. the definitions shipped with sttlog (``sttlog/io/ros/msgs/``: mavros_msgs, and
   geographic_msgs/GeoPoint which mavros_msgs/HomePosition needs; see the README there).

Precedence: user folder > typestore > shipped. The typestore is the recorded distro's
(``ros_distro`` of metadata.yaml, version 8 on, or of the .db3 ``schema`` table, Humble), else
the first of :data:`PROBE_ORDER` that resolves every type the bag needs (Humble first).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sttlog.errors import InputError

SHIPPED_DIR = Path(__file__).with_name("msgs")
#: How the shipped packages are named in ``sttlog info``.
SHIPPED_NAMES: dict[str, str] = {"mavros_msgs": "sttlog's mavros_msgs 2.12.0",
                                 "geographic_msgs": "sttlog's geographic_msgs"}

#: Stores tried, in order, when the bag does not say its distro: the distros whose rosbag2
#: wrote no definitions first (Humble the most used), then the later ones.
PROBE_ORDER: tuple[str, ...] = ("ros2_humble", "ros2_galactic", "ros2_foxy", "ros2_eloquent",
                                "ros2_dashing", "ros2_iron", "ros2_jazzy", "ros2_kilted",
                                "ros2_lyrical")

#: ROS 1 type names whose definition ships under another (ROS 2 conforming) name.
ROS1_ALIASES: dict[str, str] = {"mavros_msgs/msg/VFR_HUD": "mavros_msgs/msg/VfrHud"}

Typesdict = dict[str, Any]  # name -> (constants, fields), as rosbags' fielddefs


@dataclass(frozen=True)
class TypeResolution:
    """Where the definitions of a bag's message types come from.

    ``store``: the typestore used (``"ros2_humble"``) or None (definitions stored in the bag);
    ``distro_from``: how the store was chosen; ``sources``: type -> where its definition
    came from; ``unresolved``: types no source defines (their topics cannot be decoded);
    ``fielddefs``: the definitions to register (every needed type and its dependencies).
    """

    store: str | None
    distro_from: str
    sources: dict[str, str]
    unresolved: tuple[str, ...]
    fielddefs: Typesdict = field(default_factory=dict, repr=False)
    user_paths: tuple[str, ...] = ()

    @property
    def how(self) -> str:
        """One line for ``sttlog info``: which types were used."""
        if self.store is None:
            return "stored in the bag"
        counts: dict[str, int] = {}
        for t, src in self.sources.items():
            if t.count("/") == 2:  # not the "pkg/Type" alias of a type counted already
                counts[src] = counts.get(src, 0) + 1
        parts = [f"typestore {self.store} ({self.distro_from})"]
        parts += [f"{src} ({n} type{'s' if n > 1 else ''})" for src, n in counts.items()
                  if not src.startswith("typestore")]
        if self.unresolved:
            parts.append(f"no definition for {', '.join(self.unresolved)}")
        return "; ".join(parts)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready facts (``sttlog info --json``, ``LogSummary.extra["types"]``)."""
        return {"how": self.how, "store": self.store, "distro_from": self.distro_from,
                "sources": dict(self.sources), "unresolved": list(self.unresolved),
                "user_paths": list(self.user_paths)}


def store_of_distro(distro: str | None) -> str | None:
    """The typestore name of a ROS distro name (``"humble"`` -> ``"ros2_humble"``), or None
    for an unknown or empty name (rosbags' own writer records ``"rosbags"``)."""
    from rosbags.typesys import Stores

    if not distro:
        return None
    name = f"ros2_{distro.strip().lower()}"
    return name if name in {s.value for s in Stores} else None


def _parse_msg(path: Path) -> Typesdict:
    from rosbags.typesys import get_types_from_msg

    pkg = path.parent.parent.name if path.parent.name == "msg" else path.parent.name
    name = f"{pkg}/msg/{path.stem}"
    try:
        return dict(get_types_from_msg(path.read_text(), name))
    except Exception as err:  # rosbags' parser errors have no common base
        raise InputError(f"{path}: not a ROS .msg definition sttlog can parse "
                         f"({' '.join(str(err).split())}); fix it or remove it from [types] "
                         "paths") from err


def _parse_idl(path: Path) -> Typesdict:
    from rosbags.typesys import get_types_from_idl

    try:
        return dict(get_types_from_idl(path.read_text()))
    except Exception as err:
        raise InputError(f"{path}: not a ROS .idl definition sttlog can parse "
                         f"({' '.join(str(err).split())}); fix it or remove it from [types] "
                         "paths") from err


def definitions_in(folder: str | os.PathLike[str]) -> Typesdict:
    """Every message type defined by the ``.msg`` and ``.idl`` files under ``folder``
    (recursively; a file may be given too).

    Raises
    ------
    InputError
        No such folder, no definition in it, or a file that does not parse.
    """
    root = Path(folder)
    if not root.exists():
        raise InputError(f"message definitions folder {root} does not exist (set in [types] "
                         "paths)")
    files = [root] if root.is_file() else sorted([*root.rglob("*.msg"), *root.rglob("*.idl")])
    files = [f for f in files if f.suffix in (".msg", ".idl")]
    if not files:
        raise InputError(f"{root}: no .msg or .idl file in it (set in [types] paths)")
    out: Typesdict = {}
    for f in files:
        out.update(_parse_idl(f) if f.suffix == ".idl" else _parse_msg(f))
    return out


@functools.cache
def shipped(ros1: bool = False) -> Typesdict:
    """The definitions shipped in ``sttlog/io/ros/msgs`` (ROS 2 names; with ``ros1`` the ROS 1
    names of :data:`ROS1_ALIASES` too)."""
    from rosbags.typesys import get_types_from_msg

    out: Typesdict = {}
    for f in sorted(SHIPPED_DIR.glob("*/*.msg")):
        out.update(get_types_from_msg(f.read_text(), f"{f.parent.name}/msg/{f.stem}"))
    if ros1:
        for old, new in ROS1_ALIASES.items():
            pkg, _, typ = new.split("/")
            text = (SHIPPED_DIR / pkg / f"{typ}.msg").read_text()
            out.update(get_types_from_msg(text, old))
    return out


def dependencies(defs: Mapping[str, Any], name: str) -> list[str]:
    """The message types the fields of ``name`` refer to (directly)."""
    from rosbags.interfaces import Nodetype

    out: list[str] = []
    for _, (kind, desc) in defs[name][1]:
        if kind == Nodetype.NAME:
            out.append(desc)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and desc[0][0] == Nodetype.NAME:
            out.append(desc[0][1])
    return out


def closure(defs: Mapping[str, Any], needed: Iterable[str]) -> tuple[list[str], list[str]]:
    """(every type reachable from ``needed`` that ``defs`` defines, those it lacks)."""
    seen: list[str] = []
    missing: list[str] = []
    todo = list(dict.fromkeys(needed))
    while todo:
        t = todo.pop()
        if t in seen or t in missing:
            continue
        if t not in defs:
            missing.append(t)
            continue
        seen.append(t)
        todo.extend(dependencies(defs, t))
    return seen, sorted(missing)


def _candidates(distro: str | None) -> tuple[list[str], str]:
    store = store_of_distro(distro)
    if store is not None:
        return [store], f"ros_distro {distro!r}"
    why = "no ros_distro recorded" if not distro else f"ros_distro {distro!r} is no ROS 2 distro"
    return list(PROBE_ORDER), f"{why}: the first typestore that resolves every type"


def resolve(needed: Sequence[str], distro: str | None = None, distro_where: str = "",
            user_paths: Sequence[str | os.PathLike[str]] = ()) -> TypeResolution:
    """Definitions for ``needed`` message types from a typestore, user folders and the
    shipped files (module docstring).

    ``distro``: the recorded ROS distro (None: probe :data:`PROBE_ORDER`); ``distro_where``:
    where it was recorded, for the message. Types none of them define are listed in
    ``unresolved`` (not an error here: only decoding those topics is).
    """
    from rosbags.typesys import Stores, get_typestore

    user: Typesdict = {}
    user_src: dict[str, str] = {}
    for p in user_paths:
        got = definitions_in(p)
        user.update(got)
        user_src.update(dict.fromkeys(got, f"user folder {p}"))
    extra = shipped()
    # ROS 2 bags of Foxy and before may name types without "msg/" ("pkg/Type"): look them
    # up as pkg/msg/Type, and register them under the name the bag uses too
    alias = {t: f"{t.split('/')[0]}/msg/{t.split('/')[1]}" for t in needed
             if len(t.split("/")) == 2}
    needed = [alias.get(t, t) for t in needed]
    names, why = _candidates(distro)
    if distro and store_of_distro(distro) is not None and distro_where:
        why = f"ros_distro {distro!r} from {distro_where}"
    best: tuple[int, str, Typesdict, list[str], list[str]] | None = None
    for name in names:
        store = get_typestore(Stores(name)).fielddefs
        defs = {**extra, **store, **user}
        have, missing = closure(defs, needed)
        if best is None or len(missing) < best[0]:
            best = (len(missing), name, defs, have, missing)
        if not missing:
            break
    assert best is not None
    _, name, defs, have, missing = best
    store_defs = get_typestore(Stores(name)).fielddefs
    sources = {t: (user_src[t] if t in user else f"typestore {name}" if t in store_defs
                   else SHIPPED_NAMES.get(t.split("/")[0], "sttlog's definitions"))
               for t in have}
    fielddefs = {t: defs[t] for t in have}
    for raw, norm in alias.items():
        if norm in fielddefs:
            fielddefs[raw], sources[raw] = fielddefs[norm], sources[norm]
    back = {v: k for k, v in alias.items()}
    return TypeResolution(name, why, sources, tuple(sorted(back.get(m, m) for m in missing)),
                          fielddefs, tuple(str(p) for p in user_paths))


def stored(types: Iterable[str]) -> TypeResolution:
    """The resolution of a bag whose definitions are all stored in it."""
    return TypeResolution(None, "stored in the bag", dict.fromkeys(types, "bag"), ())


def typestore_of(defs: Typesdict) -> Any:
    """A rosbags Typestore holding ``defs`` (for ``AnyReader(default_typestore=...)``)."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.EMPTY)
    ts.register({k: v for k, v in defs.items() if k not in ts.fielddefs})
    return ts
