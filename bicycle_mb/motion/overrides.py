"""Command-line overrides of scenario keys: ``--set KEY=VALUE``, applied to the parsed TOML.

``KEY`` is a scenario key by its dotted name, as the scenario file's tables nest it: ``speed``,
``initial.lean_rate``, ``integrator.rtol``, ``loads.steer_torque_pulse.magnitude``,
``control.gains.lean``.  A missing table on the way is created (``--set
loads.steer_torque_pulse.magnitude=1`` adds the table, whose other keys the file must then give or
further ``--set`` add); an array of tables is indexed by position from 0 (``loads.force.0.magnitude``).

``VALUE`` is read as a TOML value: ``5``, ``1e-8``, ``true``, ``"RK45"``, ``[0.0, 1.0, 0.0]``, an
inline table ``{lean = 80.0, lean_rate = 18.0}``.  A value that is not TOML (a bare word such as
``RK45`` or a path such as ``../models/x.toml``) is taken as that string, so that string keys need no
quotes on a shell line; its type is then checked like any other value (``--set speed=fast`` is refused
as not a number).

The overrides are applied to the dict the file parses into, in the order given, and the result is
validated by :func:`bicycle_mb.motion.scenario.scenario_from_dict`, exactly as a file holding those
values would be: an unknown key, a value of the wrong type or out of range is refused by the same
checks.  A key given twice is refused.  An error that the validation finds in an overridden key (or in
the table it completes, for a missing key) names the ``--set`` argument besides the file, key and value.
"""

from __future__ import annotations

import copy
import re
import tomllib
from dataclasses import dataclass
from typing import Any

from ..errors import ScenarioError

__all__ = ["Override", "parse_override", "apply_overrides", "attribute_error"]

_KEY_PART = re.compile(r"^[A-Za-z0-9_-]+$")


@dataclass(frozen=True)
class Override:
    """One ``--set KEY=VALUE``: ``text`` as given, ``key`` its dotted key, ``value`` the parsed value."""

    text: str
    key: str
    value: Any

    @property
    def parts(self) -> tuple[str, ...]:
        return tuple(self.key.split("."))


def _error(source, text: str, problem: str) -> ScenarioError:
    return ScenarioError(f"{source}: --set {text}: {problem}")


def parse_value(text: str) -> Any:
    """``text`` as a TOML value; text that is not one is returned as the string itself."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except (tomllib.TOMLDecodeError, RecursionError):  # (a value nested thousands deep is no value)
        return text


def parse_override(text: str, *, source="scenario") -> Override:
    """``KEY=VALUE`` as an :class:`Override`.

    Raises
    ------
    ScenarioError
        No ``=``, an empty or malformed key (each dotted part letters, digits, ``_`` or ``-``), or a
        value with a line break; naming ``source`` and the argument.
    """
    key, eq, value_text = text.partition("=")
    key = key.strip()
    if not eq:
        raise _error(source, text, "expected KEY=VALUE, a dotted scenario key and a TOML value "
                                   "(e.g. --set initial.lean_rate=0.3)")
    parts = key.split(".")
    if not key or not all(_KEY_PART.match(p) for p in parts):
        raise _error(source, text, f"the key {key!r} is not a dotted scenario key (e.g. speed, initial.lean_rate, "
                                   "integrator.rtol, control.gains.lean)")
    if "\n" in value_text or "\r" in value_text:
        raise _error(source, text, "the value holds a line break; give one value")
    value_text = value_text.strip()
    if not value_text:
        raise _error(source, text, f"no value for {key}")
    return Override(text=text, key=key, value=parse_value(value_text))


def apply_overrides(data: dict, overrides, *, source="scenario") -> dict:
    """A copy of ``data`` (a parsed scenario) with each override set, in order.

    Raises
    ------
    ScenarioError
        A key given twice, a path through a value that is not a table (``speed.x``), or an array
        index out of range; naming ``source``, the ``--set`` argument, the key and the value found.
    """
    result = copy.deepcopy(data)
    seen: dict[str, str] = {}
    for o in overrides:
        if o.key in seen:
            raise _error(source, o.text, f"{o.key} is also set by --set {seen[o.key]}; give each key once")
        seen[o.key] = o.text
        node: Any = result
        for depth, part in enumerate(o.parts[:-1]):
            where = ".".join(o.parts[: depth + 1])
            node = _child(node, part, where, source, o)
        _assign(node, o.parts[-1], o, source)
    return result


def _child(node, part: str, where: str, source, o: Override):
    if isinstance(node, list):
        index = _index(node, part, where, source, o)
        child = node[index]
    else:
        child = node.setdefault(part, {})
    if not isinstance(child, (dict, list)):
        raise _error(source, o.text, f"{where} = {child!r} is a value, not a table: {o.key} cannot be set")
    return child


def _index(node: list, part: str, where: str, source, o: Override) -> int:
    if not part.isdigit() or int(part) >= len(node):
        size = f"{len(node)} {'entry' if len(node) == 1 else 'entries'}"
        raise _error(source, o.text, f"{where}: {part!r} is not an index of the array, which has {size}"
                                     + (f" (indices 0 to {len(node) - 1})" if node else ""))
    return int(part)


def _assign(node, part: str, o: Override, source) -> None:
    value = copy.deepcopy(o.value)  # a later override into this table must not change the recorded value
    if isinstance(node, list):
        node[_index(node, part, o.key, source, o)] = value
    else:
        node[part] = value


_MESSAGE_KEY = re.compile(r"^([A-Za-z0-9_.\-\[\]]+)(?: = |: )")


def attribute_error(exc: ScenarioError, overrides, *, source) -> ScenarioError:
    """``exc`` (raised validating the overridden scenario) with the ``--set`` arguments it concerns.

    The validation's messages read ``<source>: <key> = <value>: <problem>``.  An override concerns the
    error when its key is the error's key, lies inside it or holds it, or writes into the table of a
    missing key (a pulse table created by ``--set`` and missing its ``start``).  When none does, every ``--set`` is named, since the
    error may come from their combination (a duration that the step cap allows only at a looser rtol).
    """
    overrides = list(overrides)
    if not overrides:
        return exc
    message = str(exc)
    prefix = f"{source}: "
    rest = message[len(prefix):] if message.startswith(prefix) else message
    match = _MESSAGE_KEY.match(rest)
    key = match.group(1) if match else None
    missing = ": missing" in rest
    related = [o for o in overrides if key is not None and _related(o.key, key, missing)]
    if related:
        named = ", ".join(f"--set {o.text}" for o in related)
        return ScenarioError(f"{prefix}{named}: {rest}")
    named = ", ".join(f"--set {o.text}" for o in overrides)
    return ScenarioError(f"{message} (the scenario as changed by {named})")


def _related(override_key: str, error_key: str, missing: bool) -> bool:
    a, b = override_key, error_key
    if a == b or a.startswith(b + ".") or b.startswith(a + "."):
        return True
    table = b.rpartition(".")[0]  # a key missing from a table the override writes into
    return missing and bool(table) and a.startswith(table + ".")
