"""``dcv-replay --set NAME=VALUE``: parameter names and values of a replay's overrides,
and the replay's error."""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from typing import Any

from dcv_control.core.schema import PLANT_SCHEMA
from dcv_control.io.scenario_record import (
    ScenarioRecordError,
    encode_value,
    parameter_defaults,
    parse_value,
)

__all__ = ["GAIN_ALIASES", "ReplayError", "parse_set", "resolve_name"]

#: Short names accepted by ``--set`` besides the dotted parameter names.
GAIN_ALIASES = {name: f"gains.{name}" for name in ("L0", "L1", "F0", "F1")}


class ReplayError(ScenarioRecordError):
    """A replay could not be set up: bad bag, option, ``--set`` entry or output path."""


def resolve_name(name: str) -> str:
    """``--set`` name -> dotted parameter name (``L1`` -> ``gains.L1``, ``ML`` -> ``model.ML``).

    Raises
    ------
    ReplayError
        If the name is unknown (with the closest known name) or ambiguous.
    """
    defaults = parameter_defaults()
    if name in defaults or name in PLANT_SCHEMA:  # plant.model.ML: the plant's own (closed loop)
        return name
    if name in GAIN_ALIASES:
        return GAIN_ALIASES[name]
    tails = [k for k in defaults if k.rsplit(".", 1)[-1] == name]
    if len(tails) == 1:
        return tails[0]
    if len(tails) > 1:
        raise ReplayError(f"--set {name}: ambiguous parameter name; one of {', '.join(tails)}")
    tails = [k.rsplit(".", 1)[-1] for k in defaults]
    close = (  # a case slip first, then the gains: L2 -> L1, not the cable length L
        [t for t in [*GAIN_ALIASES, *tails] if t.lower() == name.lower()]
        or difflib.get_close_matches(name, list(GAIN_ALIASES), n=1, cutoff=0.5)
        or difflib.get_close_matches(name, tails, n=1)
        or difflib.get_close_matches(name, list(defaults), n=1)
    )
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ReplayError(f"--set {name}: unknown parameter {name!r}{hint}")


def parse_set(entries: Sequence[str] | Mapping[str, Any]) -> dict[str, Any]:
    """``["L1=0.2", "F0=9e5"]`` (or a mapping) -> ``{"gains.L1": 0.2, "gains.F0": 9e5}``.

    Values are read as the parameter's type; the model checks run later, on the scenario.

    Raises
    ------
    ReplayError
        Naming the entry: not ``NAME=VALUE``, unknown name, value of the wrong type.
    """
    items: list[tuple[str, Any]] = []
    if isinstance(entries, Mapping):
        items = list(entries.items())
    else:
        for entry in entries:
            name, sep, value = str(entry).partition("=")
            if not sep or not name.strip():
                raise ReplayError(f"--set {entry!r} must be NAME=VALUE (e.g. L1=0.2)")
            items.append((name.strip(), value))
    defaults = parameter_defaults() | {k: s.default for k, s in PLANT_SCHEMA.items()}
    out: dict[str, Any] = {}
    for name, value in items:
        key = resolve_name(name)
        text = value if isinstance(value, str) else encode_value(value)
        try:
            out[key] = parse_value(key, text, defaults[key], f"--set {name}={text}")
        except ScenarioRecordError as exc:
            raise ReplayError(str(exc)) from None
    return out
