"""The configuration schema: every configurable value is declared once, on the dataclass field it sets.

A field made with ``setting(default, description, ...)`` carries its type (that of the default, or of ``off``),
range or choices, unit and description. From these declarations come the flat parameter names
(``<group prefix>.<field>``), the validation of values (``Parameter.check``; the configs call
``check_settings(self)`` in ``__post_init__``, so a config built in Python is checked by the same ranges), the
config objects built from parameter values (``Group.build``), the ROS descriptors (``water_sim.ros.parameters``)
and the README's parameter table (``python -m water_sim.config``). No ROS import here.

Field kinds:
  ``setting(...)``      one parameter; ``off`` names the parameter value that stands for a default the parameter
                        types cannot carry (``math.inf`` deep water or ``None`` "use the rule": ``0``);
                        ``components=("x", "y")`` makes one float parameter per component of a tuple field.
  ``nested(Config)``    the fields of another config under the same prefix (the sea state of the ocean).
  ``per_choice(name, registry)``  the settings of whichever entry the choice field ``name`` selects: one set of
                        parameters per registered entry, ``<prefix>.<entry>.<field>`` (each particle solver owns
                        its tuning, as in SPlisHSPlasH).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import yaml

from water_sim.registry import Registry

_UNSET = object()


@dataclass(frozen=True)
class Setting:
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | Registry = ()
    aliases: tuple[tuple[str, str], ...] = ()   # (alias, choice): other words for a choice ("none" -> "off")
    step: int = 0                               # integer parameters: only low + k * step (e.g. even sizes)
    off: object = _UNSET                        # the parameter value standing for the field's sentinel default
    components: tuple[str, ...] = ()


def setting(default, description: str, **options):
    """A dataclass field that is a configurable value (see the module doc)."""
    return dataclasses.field(default=default, metadata={"setting": Setting(description, **options)})


def nested(factory):
    """A dataclass field holding another config whose fields join this one's parameters."""
    return dataclasses.field(default_factory=factory, metadata={"nested": True})


def per_choice(choice_field: str, registry: Registry):
    """A dataclass field holding the settings of the registry entry that ``choice_field`` names (None = that
    entry's defaults; entries name their settings class in ``Settings``)."""
    return dataclasses.field(default=None, metadata={"per_choice": (choice_field, registry)})


@dataclass(frozen=True)
class Parameter:
    """One flat parameter derived from a setting."""
    name: str
    kind: type           # bool, int, float or str
    default: object      # as a parameter value
    setting: Setting
    runtime: bool        # may change while the node runs

    @property
    def description(self) -> str:
        return self.setting.description

    @property
    def choices(self) -> tuple[str, ...]:
        c = self.setting.choices
        return c.names() if isinstance(c, Registry) else tuple(c)

    @property
    def words(self) -> tuple[str, ...]:
        """Every accepted string: the choices and their aliases."""
        return self.choices + tuple(alias for alias, _ in self.setting.aliases)

    @property
    def retyped_by_yaml(self) -> bool:
        """A string parameter some of whose values YAML reads as another type (``off`` -> false, ``1`` -> 1)."""
        return self.kind is str and (not self.words or any(not isinstance(yaml.safe_load(w), str)
                                                           for w in self.words))

    def check(self, value):
        """The value in this parameter's type if it is valid, else ValueError with the reason. Accepts what YAML
        makes of a valid value: an integer for a float, and for strings the boolean or number that YAML reads
        (``rerun.mode: off`` arrives as false)."""
        kind, s = self.kind, self.setting
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if kind is str and not isinstance(value, str):
            value = self._string_from_yaml(value)
        if type(value) is not kind:
            raise ValueError(f"{self.name} must be a {kind.__name__}, got {value!r}")
        if kind is str:
            value = dict(s.aliases).get(value, value)
            if self.choices and value not in self.choices:
                raise ValueError(f"{self.name} must be one of {', '.join(self.words)}, got {value!r}")
            return value
        if kind is bool or (s.off is not _UNSET and value == s.off):
            return value
        if kind is float and not math.isfinite(value):
            raise ValueError(f"{self.name} must be finite, got {value!r}")
        if s.low is not None and not (s.low <= value <= s.high):
            raise ValueError(f"{self.name} must be in [{_number(s.low)}, {_number(s.high)}]{self._off_text()}, got "
                             f"{value!r}")
        if s.step > 1 and (value - s.low) % s.step:
            raise ValueError(f"{self.name} must be {s.low} plus a multiple of {s.step}, got {value!r}")
        return value

    def _string_from_yaml(self, value):
        for word in self.words:
            loaded = yaml.safe_load(word)
            if type(loaded) is type(value) and loaded == value:
                return word
        if not self.choices and isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)          # a free-text value YAML read as a number: frame_id 1
        one_of = f" (one of {', '.join(self.words)})" if self.words else ""
        raise ValueError(f"{self.name} must be a string{one_of}, got {value!r} (quote it in YAML)")

    def _off_text(self) -> str:
        return "" if self.setting.off is _UNSET else f" or {self.setting.off!r}"

    def range_text(self) -> str:
        """The valid values in words (README table, ROS descriptor constraints)."""
        s = self.setting
        if self.kind is str:
            aliases = ", ".join(f"{a} = {c}" for a, c in s.aliases)
            return ", ".join(self.choices) + (f" ({aliases})" if aliases else "")
        if self.kind is bool or s.low is None:
            return ""
        text = f"{_number(s.low)} .. {_number(s.high)}"
        if s.step > 1:
            text += f", step {s.step}"
        return text if s.off is _UNSET else f"{_number(s.off)} or {text}"

    def ros_range(self) -> tuple[float, float] | None:
        """(from, to) for the ROS descriptor: the range widened to include the ``off`` value."""
        s = self.setting
        if s.low is None:
            return None
        low = s.low if s.off is _UNSET else min(s.low, s.off)
        return low, s.high


def _is_sentinel(s: Setting, value) -> bool:
    """Whether a field value is the sentinel (None, inf) that the setting's ``off`` parameter value stands for."""
    return s.off is not _UNSET and (value is None or (isinstance(value, float) and math.isinf(value)))


def _number(value) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


class Group:
    """The parameters of one config dataclass under ``prefix`` (e.g. "ocean", "sph"; "" for top-level names).
    ``optional``: the group has "<prefix>.enabled" and ``build`` returns None while it is false. ``runtime``: its
    parameters may change while the node runs (else they are read at start only)."""

    def __init__(self, prefix: str, config: type, *, optional: bool = False, runtime: bool = True,
                 title: str = ""):
        self.prefix, self.config, self.optional, self.runtime = prefix, config, optional, runtime
        self.title = title or prefix

    def _name(self, *parts: str) -> str:
        return ".".join(p for p in (self.prefix,) + parts if p)

    def parameters(self) -> list[Parameter]:
        out = []
        if self.optional:
            out.append(Parameter(self._name("enabled"), bool, False,
                                 Setting(f"Simulate this part ({self.title})"), self.runtime))
        out += _parameters(self.config, self, ())
        return out

    def build(self, values: dict):
        """The config these parameter values (full names; missing ones take their defaults) describe, or None for
        a disabled optional group. Raises ValueError with the reason."""
        if self.optional and not values.get(self._name("enabled"), False):
            return None
        return _build(self.config, self, (), values)

    def values_of(self, config) -> dict:
        """Parameter values of a config object (the inverse of build)."""
        out = {self._name("enabled"): config is not None} if self.optional else {}
        if config is not None:
            out.update(_values_of(config, self, ()))
        return out


def _parameters(cls, group: Group, path: tuple[str, ...]) -> list[Parameter]:
    out = []
    defaults = cls()
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if "nested" in meta:
            out += _parameters(type(getattr(defaults, f.name)), group, path)
        elif "per_choice" in meta:
            _, registry = meta["per_choice"]
            for entry in registry.names():
                out += _parameters(registry[entry].Settings, group, path + (entry,))
        elif "setting" in meta:
            s: Setting = meta["setting"]
            default = getattr(defaults, f.name)
            if s.components:
                out += [Parameter(group._name(*path, f"{f.name}_{c}"), float, float(v), s, group.runtime)
                        for c, v in zip(s.components, default)]
                continue
            if _is_sentinel(s, default):
                default = s.off
            out.append(Parameter(group._name(*path, f.name), type(default), default, s, group.runtime))
    return out


def _build(cls, group: Group, path: tuple[str, ...], values: dict):
    kwargs = {}
    defaults = cls()
    chosen = {}
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if "nested" in meta:
            kwargs[f.name] = _build(type(getattr(defaults, f.name)), group, path, values)
        elif "per_choice" in meta:
            choice_field, registry = meta["per_choice"]
            chosen[f.name] = (choice_field, registry)
        elif "setting" in meta:
            kwargs[f.name] = _field_value(f, getattr(defaults, f.name), group, path, values)
    for name, (choice_field, registry) in chosen.items():
        entry = registry.check(kwargs[choice_field])
        kwargs[name] = _build(registry[entry].Settings, group, path + (entry,), values)
    return cls(**kwargs)


def _field_value(f: dataclasses.Field, default, group: Group, path, values: dict):
    s: Setting = f.metadata["setting"]
    if s.components:
        return tuple(_checked(group._name(*path, f"{f.name}_{c}"), float, float(v), s, group, values)
                     for c, v in zip(s.components, default))
    sentinel = _is_sentinel(s, default)
    kind = type(s.off) if sentinel else type(default)
    value = _checked(group._name(*path, f.name), kind, s.off if sentinel else default, s, group, values)
    return default if sentinel and value == s.off else value


def _checked(name, kind, default, s, group, values):
    if name not in values:
        return default
    return Parameter(name, kind, default, s, group.runtime).check(values[name])


def _values_of(config, group: Group, path: tuple[str, ...]) -> dict:
    out = {}
    for f in dataclasses.fields(config):
        meta, value = f.metadata, getattr(config, f.name)
        if "nested" in meta:
            out.update(_values_of(value, group, path))
        elif "per_choice" in meta:
            out.update(_values_of(value, group, path + (getattr(config, meta["per_choice"][0]),)))
        elif "setting" in meta:
            s: Setting = meta["setting"]
            if s.components:
                out.update({group._name(*path, f"{f.name}_{c}"): float(v) for c, v in zip(s.components, value)})
            elif _is_sentinel(s, value):
                out[group._name(*path, f.name)] = s.off
            else:
                out[group._name(*path, f.name)] = value
    return out


def check_settings(config) -> None:
    """Check every setting field of a config object against its declaration (ValueError with the reason).
    Configs call this first in ``__post_init__``; cross-field rules follow there."""
    for f in dataclasses.fields(config):
        s = f.metadata.get("setting")
        if s is None:
            continue
        value = getattr(config, f.name)
        label = f"{type(config).__name__}.{f.name}"
        if s.components:
            if not (isinstance(value, tuple) and len(value) == len(s.components)):
                raise ValueError(f"{label} must be a tuple ({', '.join(s.components)}), got {value!r}")
            for c, v in zip(s.components, value):
                Parameter(f"{label}_{c}", float, 0.0, s, True).check(v)
            continue
        if _is_sentinel(s, value):
            continue
        kind = type(s.off) if s.off is not _UNSET and f.default is None else type(f.default)
        if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = float(value)
        if kind is int and isinstance(value, float) and value.is_integer():
            value = int(value)
        # the ``off`` value is a parameter-file spelling of the sentinel; in Python the sentinel itself is used
        checked = Parameter(label, kind, f.default, dataclasses.replace(s, off=_UNSET), True).check(value)
        if checked != getattr(config, f.name) or type(checked) is not type(getattr(config, f.name)):
            object.__setattr__(config, f.name, checked)   # normalised: 30 -> 30.0, an alias -> its choice

