"""The design of one 3-SPS-1S wrist: an immutable, validated value.

Frames (``docs/conventions.md``): base frame ``O-xyz`` with ``z`` along the mast
towards the platform and ``x`` through A1; platform frame ``P-uvw`` centred on
the central spherical joint ``P = (0, 0, h)``.

* base joints      ``A_i = rb (cos t_i, sin t_i, 0)``,  ``t_i = 0, 120, 240 deg``
* platform joints  ``B_i = rp (cos(t_i + delta), sin(t_i + delta), 0)`` in ``P-uvw``

Every length is in metres, angles in radians, masses in kilograms, forces in
newtons.  Defaults are those of the project conventions (the paper's tubes,
stroke ``[0.170, 0.330]`` m, joint-angle limits 90 deg, a 0.5 kg payload).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import reprlib
import sys
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ._core.layout import pack_geometry
from ._io import atomic_open
from ._validate import bounded, readonly, real_number
from .errors import DesignFileError
from .tolerances import (
    DESIGN_LENGTH,
    MAX_DENSITY,
    MAX_DESIGN_FILE_BYTES,
    MAX_DESIGN_NESTING,
    MAX_FORCE,
    MAX_GRAVITY,
    MAX_PAYLOAD_MASS,
    MAX_SPEED,
)

#: Angular positions of the three joints on base and platform, rad.
JOINT_ANGLES = np.array([0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0])
JOINT_ANGLES.setflags(write=False)

_PRESETS: dict[str, dict[str, float]] = {
    # §5: the non-optimal first design, also the GA's desired values.
    "paper-initial": {"h": 0.20, "rb": 0.15, "rp": 0.15},
    # §5.1: the GA result, used by the controllers of §9.
    "paper-optimized": {"h": 0.2517, "rb": 0.1098, "rp": 0.1354},
    # §4.1 / Fig. 2: the forward-kinematics example (legs 0.29, 0.26, 0.22 m).
    "paper-fk-example": {"h": 0.25, "rb": 0.20, "rp": 0.15},
}

#: The preset whose ``h``, ``rb``, ``rp`` a design file without them takes (the commands' default design).
DEFAULT_GEOMETRY = "paper-optimized"


#: Leg lengths of the Fig. 2 forward-kinematics example, m.
FIG2_LEGS = (0.29, 0.26, 0.22)


@dataclass(frozen=True)
class Design:
    """Everything physical about one wrist.  Immutable; validated on construction.

    Geometry
        h : float, m
            Height of the rotation centre P above the base centre O.
        rb, rp : float, m
            Radii of the base and platform joint circles.
        delta : float, rad
            Platform twist offset of the platform joints (paper layout: 0).
    Limits
        stroke : (float, float), m
            Minimum and maximum leg length ``d_i`` (joint centre to joint centre).
        beta : (float, float), rad
            Maximum angle between a leg and the normal of the base (``beta[0]``)
            and of the platform (``beta[1]``), in ``(0, pi/2]``.
        max_force : float, N ; max_speed : float, m/s
            Actuator limits.
    Bodies (hollow aluminium tubes; see ``CONVENTIONS.md``)
        cylinder_length, cylinder_inner_radius, cylinder_outer_radius : float, m
            The cylinder occupies ``[0, cylinder_length]`` from A_i along the leg.
        piston_length, piston_inner_radius, piston_outer_radius : float, m
            The piston occupies ``[d_i - piston_length, d_i]`` from A_i (it ends at B_i).
        density : float, kg/m^3
        mast_radius : float, m
            Radius of the central mast from O to P (collision checks).
        platform_thickness : float, m
            The platform is a disc of radius ``rp`` and this thickness centred at P.
        payload_mass : float, kg ; payload_com : (3,) m in the platform frame
            The camera / sentry device as a point mass.
        gravity : (3,) m/s^2 in the base frame
            ``(0, 0, -9.81)`` upright; ``(0, 0, +9.81)`` for the inverted mount.
    """

    h: float
    rb: float
    rp: float
    delta: float = 0.0
    stroke: tuple[float, float] = (0.170, 0.330)
    beta: tuple[float, float] = (math.pi / 2, math.pi / 2)
    cylinder_length: float = 0.16866
    cylinder_inner_radius: float = 0.013
    cylinder_outer_radius: float = 0.015
    piston_length: float = 0.16866
    piston_inner_radius: float = 0.010
    piston_outer_radius: float = 0.0125
    density: float = 2700.0
    mast_radius: float = 0.015
    platform_thickness: float = 0.010
    payload_mass: float = 0.5
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.05)
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    max_force: float = 100.0
    max_speed: float = 0.5
    name: str = field(default="custom", compare=False)

    # ------------------------------------------------------------------ construction
    def __post_init__(self) -> None:
        # Normalise sequences to tuples of floats so the value stays hashable/immutable.
        for fname, n in (("stroke", 2), ("beta", 2), ("payload_com", 3), ("gravity", 3)):
            raw = getattr(self, fname)
            try:
                if isinstance(raw, (str, bytes)):
                    raise TypeError
                items = list(raw)
                if any(isinstance(v, (bool, np.bool_, str, bytes, complex, np.complexfloating)) for v in items):
                    raise TypeError
                vals = tuple(float(v) for v in items)
            except OverflowError:  # an int beyond the float range (10**400)
                raise ValueError(f"{fname}: values must be finite, got {_short(raw)} (beyond the range of a "
                                 "float)") from None
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{fname}: expected {n} real numbers, got {raw!r}") from exc
            if len(vals) != n:
                raise ValueError(f"{fname}: expected {n} numbers, got {len(vals)}")
            if not all(math.isfinite(v) for v in vals):
                raise ValueError(f"{fname}: values must be finite, got {vals}")
            object.__setattr__(self, fname, vals)

        positive = (
            "h", "rb", "rp", "cylinder_length", "cylinder_outer_radius", "piston_length",
            "piston_outer_radius", "density", "mast_radius", "platform_thickness",
            "max_force", "max_speed",
        )
        nonneg = ("cylinder_inner_radius", "piston_inner_radius", "payload_mass")
        for fname in positive + nonneg + ("delta",):
            try:
                v = real_number(fname, getattr(self, fname), positive=fname in positive, nonnegative=fname in nonneg)
            except OverflowError:  # an int beyond the float range (10**400)
                raise ValueError(f"{fname}: must be finite, got {_short(getattr(self, fname))} (beyond the range "
                                 "of a float)") from None
            object.__setattr__(self, fname, v)
        if not isinstance(self.name, str):
            raise ValueError(f"name: expected a string, got {self.name!r}")
        # Physically sane ranges (tolerances.py gives the reasons): they keep every derived
        # quantity (leg lengths, masses, inertias, forces) finite downstream.
        lmin, lmax = DESIGN_LENGTH
        for fname in ("h", "rb", "rp", "cylinder_length", "cylinder_outer_radius", "piston_length",
                      "piston_outer_radius", "mast_radius", "platform_thickness"):
            bounded(fname, getattr(self, fname), lmin, lmax, unit="m")
        for fname in ("cylinder_inner_radius", "piston_inner_radius"):
            bounded(fname, getattr(self, fname), 0.0, lmax, unit="m")
        bounded("density", self.density, 0.0, MAX_DENSITY, unit="kg/m^3")
        bounded("payload_mass", self.payload_mass, 0.0, MAX_PAYLOAD_MASS, unit="kg")
        bounded("max_force", self.max_force, 0.0, MAX_FORCE, unit="N")
        bounded("max_speed", self.max_speed, 0.0, MAX_SPEED, unit="m/s")
        for fname, lim, unit in (("payload_com", lmax, "m"), ("gravity", MAX_GRAVITY, "m/s^2")):
            if max(abs(v) for v in getattr(self, fname)) > lim:
                raise ValueError(f"{fname}: every component must lie in [-{lim:g}, {lim:g}] {unit}, "
                                 f"got {getattr(self, fname)}")
        for v in self.stroke:  # a leg is at most a cylinder plus a piston
            bounded("stroke", v, 0.0, 2 * lmax, unit="m")

        if not -math.pi <= self.delta <= math.pi:
            raise ValueError(f"delta: twist offset must lie in [-pi, pi] rad, got {self.delta}")
        lo, hi = self.stroke
        if not 0.0 < lo < hi:
            raise ValueError(f"stroke: need 0 < min < max, got {self.stroke}")
        for j, b in enumerate(self.beta):
            if not 0.0 < b <= math.pi / 2 + 1e-12:
                raise ValueError(f"beta: joint-angle limit {j} must lie in (0, pi/2] rad, got {b}")
        if self.cylinder_inner_radius >= self.cylinder_outer_radius:
            raise ValueError("cylinder_inner_radius: must be smaller than cylinder_outer_radius")
        if self.piston_inner_radius >= self.piston_outer_radius:
            raise ValueError("piston_inner_radius: must be smaller than piston_outer_radius")
        if self.piston_outer_radius > self.cylinder_inner_radius:
            raise ValueError(
                f"piston_outer_radius: the piston ({self.piston_outer_radius} m) must fit inside the "
                f"cylinder bore ({self.cylinder_inner_radius} m)"
            )
        if lo < self.piston_length:
            raise ValueError(
                f"stroke: minimum {lo} m is shorter than the piston ({self.piston_length} m); the piston "
                "would pass the base joint"
            )
        if hi > self.cylinder_length + self.piston_length:
            raise ValueError(
                f"stroke: maximum {hi} m exceeds cylinder + piston length "
                f"({self.cylinder_length + self.piston_length} m); the piston would leave the cylinder"
            )
        d0 = self.home_leg_length
        if not lo <= d0 <= hi:
            raise ValueError(
                f"stroke: the home pose needs legs of {d0:.5f} m, outside the stroke [{lo}, {hi}] m"
            )

    @classmethod
    def preset(cls, name: str, **overrides) -> Design:
        """One of the paper's designs: ``"paper-initial"``, ``"paper-optimized"``, ``"paper-fk-example"``.

        ``overrides`` replace any field (e.g. ``gravity=(0, 0, 9.81)`` for an inverted mount).
        """
        try:
            if not isinstance(name, str):
                raise KeyError(name)
            geom = _PRESETS[name]
        except KeyError:
            raise ValueError(f"design: unknown preset {name!r}; choose one of {sorted(_PRESETS)}") from None
        kw = {**geom, "name": name, **overrides}
        return cls(**kw)

    @staticmethod
    def preset_names() -> list[str]:
        """Names accepted by :meth:`preset`."""
        return sorted(_PRESETS)

    def replace(self, **fields) -> Design:
        """A validated copy with some fields changed.

        Unless ``name`` is given, the copy of a named design is called ``"<name> (modified)"``
        so that messages do not attribute it to the preset.
        """
        unknown = set(fields) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ValueError(f"design: unknown field(s) {sorted(unknown)}")
        if "name" not in fields and self.name != "custom" and not self.name.endswith(" (modified)"):
            fields["name"] = f"{self.name} (modified)"
        return dataclasses.replace(self, **fields)

    # ------------------------------------------------------------------ derived geometry
    @cached_property
    def a(self) -> NDArray[np.float64]:
        """Base joints ``A_i`` in the base frame, ``(3, 3)`` m, row i = A_i."""
        t = JOINT_ANGLES
        return readonly(np.stack([self.rb * np.cos(t), self.rb * np.sin(t), np.zeros(3)], axis=1))

    @cached_property
    def b(self) -> NDArray[np.float64]:
        """Platform joints ``B_i`` in the platform frame (from P), ``(3, 3)`` m, row i = B_i."""
        t = JOINT_ANGLES + self.delta
        return readonly(np.stack([self.rp * np.cos(t), self.rp * np.sin(t), np.zeros(3)], axis=1))

    @cached_property
    def p(self) -> NDArray[np.float64]:
        """Rotation centre ``P = (0, 0, h)`` in the base frame, ``(3,)`` m."""
        return readonly(np.array([0.0, 0.0, self.h]))

    @cached_property
    def packed_geometry(self) -> NDArray[np.float64]:
        """``a``, ``b`` and ``p`` as one read-only geometry pack for the compiled kernels (``_core.layout``)."""
        return pack_geometry(self.a, self.b, self.p)

    @property
    def home_leg_length(self) -> float:
        """Leg length at the home pose (identity rotation), m (all three legs are equal)."""
        return math.sqrt(self.rb**2 + self.rp**2 - 2 * self.rb * self.rp * math.cos(self.delta) + self.h**2)

    @property
    def gravity_vector(self) -> NDArray[np.float64]:
        """Gravity in the base frame as a ``(3,)`` array, m/s^2."""
        return readonly(np.array(self.gravity))

    # ------------------------------------------------------------------ design files
    def to_json(self, path: str | os.PathLike | None = None) -> str:
        """The design file of this design (``docs/conventions.md``, "Design files"): a JSON object of
        every field (SI units, radians, as in the dataclass) and ``"name"``.

        Floats are written exactly (shortest round-trip repr), so ``Design.from_json(d.to_json()) == d``.
        With ``path`` the text is also written there, atomically (a failure leaves no partial file).
        Returns the text.
        """
        text = json.dumps(self.summary(), indent=2) + "\n"
        if path is not None:
            with atomic_open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        return text

    @classmethod
    def from_json(cls, path_or_text: str | os.PathLike) -> Design:
        """A design from a design file: a path, or the JSON text itself (a string starting with ``{`` or ``[``).

        The file is an object whose keys are :class:`Design` field names and an optional ``"name"``
        (default: the file's stem, or ``"custom"`` for text); missing fields take the defaults, and
        ``h``, ``rb``, ``rp`` (which have none) those of ``paper-optimized`` (:data:`DEFAULT_GEOMETRY`).
        ``stroke``, ``beta`` (2 numbers) and ``payload_com``, ``gravity`` (3) are JSON arrays, the
        others numbers.  The file is UTF-8 text (a byte-order mark is ignored) of at most
        :data:`MAX_DESIGN_FILE_BYTES`.  Raises :class:`~parawrist.errors.DesignFileError` (a ``ValueError``)
        naming the file and, for a bad value, the field: unreadable, too large, not UTF-8, not JSON,
        nested more than :data:`MAX_DESIGN_NESTING` levels, not an object, a key given twice, an unknown
        key, a wrong kind of value (a string, a bool, null), a number beyond the float range or
        ``NaN``/``Infinity``, or a design that fails validation.
        """
        text, label = _design_source(path_or_text)
        obj = _parse_design_json(text, label)
        if not isinstance(obj, dict):
            raise DesignFileError(f"{label}: expected a JSON object of Design fields, got {_json_kind(obj)}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(obj) - known)
        if unknown:
            listed = ", ".join(_short(k) for k in unknown[:5]) + (f" and {len(unknown) - 5} more" if len(unknown) > 5
                                                                   else "")
            raise DesignFileError(f"{label}: unknown key(s) {listed}; the keys are Design field names: "
                                  f"{', '.join(sorted(known))}")
        for k, v in obj.items():
            if k == "name":
                if not isinstance(v, str) or isinstance(v, _BadNumber):
                    raise DesignFileError(f"{label}: name: expected a string, got {_short(v)}")
            elif k in ("stroke", "beta", "payload_com", "gravity"):
                if isinstance(v, list):
                    for x in v:
                        if isinstance(x, _BadNumber):
                            raise DesignFileError(f"{label}: {k}: {x.why}")
                if not (isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                    for x in v)):
                    raise DesignFileError(f"{label}: {k}: expected an array of numbers, got {_short(v)}")
            elif isinstance(v, _BadNumber):
                raise DesignFileError(f"{label}: {k}: {v.why}")
            elif isinstance(v, bool) or not isinstance(v, (int, float)):
                raise DesignFileError(f"{label}: {k}: expected a number, got {_short(v)}")
        for k, v in _PRESETS[DEFAULT_GEOMETRY].items():  # the fields without a dataclass default
            obj.setdefault(k, v)
        if "name" not in obj:
            obj["name"] = (os.path.splitext(os.path.basename(os.fspath(path_or_text)))[0]
                           if label.startswith("design file") else "custom")
        try:
            return cls(**obj)
        except ValueError as exc:
            raise DesignFileError(f"{label}: {exc}") from None

    def summary(self) -> dict:
        """The design's fields as a JSON-friendly dict (SI units, radians)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


class _BadNumber(str):
    """A number of a design file that no design can hold (``NaN``, ``Infinity``, beyond the float range):
    the JSON text, with ``why`` saying what is wrong, so that the field's check names the field."""

    why: str


def _bad_number(text: str, why: str) -> _BadNumber:
    b = _BadNumber(text)
    b.why = why
    return b


def _parse_constant(name: str) -> _BadNumber:
    """JSON's ``NaN``/``Infinity`` extensions are not numbers a design can hold."""
    return _bad_number(name, f"{name} is not valid JSON (JSON has no NaN or Infinity; a design needs finite numbers)")


def _parse_number(text: str) -> int | float | _BadNumber:
    """A JSON number (``int`` for an integer literal, as :mod:`json` makes it), or a :class:`_BadNumber` for
    one beyond the float range.  ``float`` of the text is never ``OverflowError`` (an integer literal of
    400 digits is), and it has no digit limit (``int`` has ``sys.get_int_max_str_digits``, 4300)."""
    x = float(text)
    if not math.isfinite(x):
        shown = text if len(text) <= 40 else f"{text[:12]}...{text[-6:]} (a number of {len(text)} characters)"
        return _bad_number(text, f"must be finite, got {shown}: beyond the range of a float "
                                 f"(+-{sys.float_info.max:.4g})")
    if any(c in text for c in ".eE"):
        return x
    return int(text)  # finite, so at most 309 digits (JSON has no leading zeros): no digit limit


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    """A JSON object as a dict; a key given twice is refused (JSON itself keeps the last silently)."""
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen: set[str] = set()
        for k, _ in pairs:
            if k in seen:
                raise _Refused(f"key {_short(k)} appears more than once (give each field once)")
            seen.add(k)
    return obj


class _Refused(ValueError):
    """A design file refused while it is parsed (its message says why; the caller names the file)."""


#: Strings of a JSON text (skipped when its nesting is counted).
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_BRACKET = re.compile(r"[\[\]{}]")


def _nests_deeper(text: str, limit: int) -> bool:
    """Whether the arrays and objects of a JSON text nest more than ``limit`` levels (a design file: 2,
    arrays in an object).  Brackets in strings do not count; the scan stops at the first level too deep."""
    depth = 0
    for m in _BRACKET.finditer(_JSON_STRING.sub('""', text)):
        depth += 1 if m.group() in "[{" else -1
        if depth > limit:
            return True
    return False


def _parse_design_json(text: str, label: str) -> object:
    """The value of a design file's JSON text; :class:`DesignFileError` naming ``label`` if it is not JSON,
    nests too deep, repeats a key.  Numbers beyond the float range and ``NaN``/``Infinity`` come back as
    :class:`_BadNumber` (refused by the field's check, which names the field)."""
    if _nests_deeper(text, MAX_DESIGN_NESTING):
        raise DesignFileError(f"{label}: arrays or objects nested more than {MAX_DESIGN_NESTING} levels deep (a "
                              "design file is one object of numbers and arrays of numbers)")
    try:
        return json.loads(text, parse_constant=_parse_constant, parse_int=_parse_number, parse_float=_parse_number,
                          object_pairs_hook=_unique_keys)
    except _Refused as exc:
        raise DesignFileError(f"{label}: {exc}") from None
    except RecursionError:  # not reached after the nesting check; kept so no RecursionError escapes
        raise DesignFileError(f"{label}: arrays or objects nested too deep") from None
    except ValueError as exc:
        raise DesignFileError(f"{label}: not valid JSON ({exc})") from None


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = 60


def _short(v: object) -> str:
    """``repr(v)`` cut to a readable length (a message quotes a value of a file, which may be huge)."""
    if isinstance(v, _BadNumber):
        v = str(v)
    return _REPR.repr(v)


def _json_kind(v: object) -> str:
    """What a JSON value is, in JSON's words."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float, _BadNumber)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    return "an array" if isinstance(v, list) else "an object" if isinstance(v, dict) else type(v).__name__


def _design_source(source: object) -> tuple[str, str]:
    """``(text, label)`` of a design file's path or JSON text (``label`` names it in messages).

    A file is read as UTF-8 (a byte-order mark is dropped, as in track files), at most
    :data:`MAX_DESIGN_FILE_BYTES`; so is JSON text.
    """
    if isinstance(source, (str, os.PathLike)) and not (isinstance(source, str) and source.lstrip()[:1] in ("{", "[")):
        path = os.fspath(source)
        label = f"design file {path!r}"
        try:
            with open(path, "rb") as fh:
                raw = fh.read(MAX_DESIGN_FILE_BYTES + 1)  # bounded: /dev/zero or a huge file is not read whole
        except OSError as exc:
            raise DesignFileError(f"{label}: cannot read it ({exc.__class__.__name__}: "
                                  f"{exc.strerror or exc})") from None
        if len(raw) > MAX_DESIGN_FILE_BYTES:
            raise DesignFileError(f"{label}: larger than {MAX_DESIGN_FILE_BYTES} bytes (a design file is about "
                                  "1 kB of JSON)")
        try:
            return raw.decode("utf-8-sig"), label
        except UnicodeDecodeError as exc:  # exc.object: the bytes after a byte-order mark
            at = exc.start + len(raw) - len(exc.object)
            raise DesignFileError(f"{label}: not UTF-8 text (byte 0x{raw[at]:02x} at offset {at})") from None
    if isinstance(source, str):
        if len(source) > MAX_DESIGN_FILE_BYTES:
            raise DesignFileError(f"design JSON: longer than {MAX_DESIGN_FILE_BYTES} characters (a design is about "
                                  "1 kB of JSON)")
        return source, "design JSON"
    raise TypeError(f"path_or_text: expected a path or JSON text, got {type(source).__name__}")


def as_design(design: object, name: str = "design") -> Design:
    """``design`` itself if it is a :class:`Design`; otherwise ``TypeError`` naming ``name``.

    Every public function that takes a design calls this first, so a wrong object (``None``, a
    preset name, a dict) is refused by name instead of failing later on a missing attribute.
    """
    if not isinstance(design, Design):
        hint = " (use Design.preset(name) for a preset)" if isinstance(design, str) else ""
        raise TypeError(f"{name}: expected a parawrist.Design, got {type(design).__name__}{hint}")
    return design
