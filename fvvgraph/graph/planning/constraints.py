"""What a reconstruction plan must hold: labels, how long each can be held, how fast a
character responds, which transitions it may use, and what it may cost.

Quantities read from the command line carry their unit (``"2s"``, ``"40mm"``, ``"£5000"``);
:func:`parse_seconds`, :func:`parse_millimetres` and :func:`parse_money` turn them into numbers
and say what was expected when they cannot.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from fvvgraph.errors import InputError
from fvvgraph.graph.budget import CostRates

__all__ = ["PlanConstraints", "parse_millimetres", "parse_money", "parse_seconds"]

_NUMBER = r"([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)"


def parse_seconds(text: str | float, what: str) -> float:
    """``"2s"``, ``"2.5"``, ``"500ms"`` → seconds (``what`` names the option in errors)."""
    if isinstance(text, (int, float)):
        value = float(text)
    else:
        m = re.fullmatch(rf"\s*{_NUMBER}\s*(s|ms|sec|seconds?)?\s*", str(text))
        if not m:
            raise InputError(f"{what}: expected a duration such as '2s' or '500ms', got {text!r}")
        value = float(m.group(1)) / (1000.0 if m.group(2) == "ms" else 1.0)
    if not math.isfinite(value) or value < 0:
        raise InputError(f"{what}: expected a duration >= 0, got {text!r}")
    return value


def parse_millimetres(text: str | float, what: str) -> float:
    """``"40mm"``, ``"4cm"``, ``"40"`` (millimetres) → millimetres per joint."""
    if isinstance(text, (int, float)):
        value = float(text)
    else:
        m = re.fullmatch(rf"\s*{_NUMBER}\s*(mm|cm|m)?\s*", str(text))
        if not m:
            raise InputError(f"{what}: expected a length per joint such as '40mm', got {text!r}")
        value = float(m.group(1)) * {"mm": 1.0, None: 1.0, "cm": 10.0, "m": 1000.0}[m.group(2)]
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{what}: expected a length > 0, got {text!r}")
    return value


def parse_money(text: str | float, what: str) -> float:
    """``"£5000"``, ``"5,000"``, ``"$12k"`` → an amount in the rates' currency."""
    if isinstance(text, (int, float)):
        value = float(text)
    else:
        m = re.fullmatch(rf"\s*[^\d\s.,]?\s*{_NUMBER.replace('[0-9]*', '[0-9,]*')}\s*([kK])?\s*",
                         str(text))
        if not m:
            raise InputError(f"{what}: expected an amount such as '£5000' or '12k', got {text!r}")
        value = float(m.group(1).replace(",", "")) * (1000.0 if m.group(2) else 1.0)
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{what}: expected an amount > 0, got {text!r}")
    return value


@dataclass(frozen=True)
class PlanConstraints:
    """The requirements a plan is chosen under.

    Parameters
    ----------
    labels : sequence of str
        Labels the character must offer (each carried by some planned node).
    min_label_seconds : float, seconds
        The plan holds at least this much of each label: its planned nodes carrying the label
        last this long together (``label_frames`` in ``fvvgraph quality``). The longest run a
        walk can show it in a row is reported beside it.
    response_seconds : float, seconds
        From any frame of the planned graph, the first frame of any asked label is at most this
        far away (the worst case ``fvvgraph quality`` reports as ``response_s``).
    max_jump_mm : float or None, millimetres per joint
        Transitions jumping more at the cut (measured on the clips; the detector's score per
        joint without them) are not used. None: the graph's own cut-check limit (its build's
        ``max_jump_mm``), else 40 mm (the ``default`` preset's threshold).
    budget : float or None, currency
        The plan's total cost (reconstruction plus pose estimation, :class:`CostRates`) may not
        exceed it.
    rates : CostRates
        Prices of the cost model.
    handles : int or None, frames
        Frames reconstructed each side of every planned range (blends read past a cut); None:
        the graph's longest blend.
    """

    labels: tuple[str, ...]
    min_label_seconds: float = 2.0
    response_seconds: float = 3.0
    max_jump_mm: float | None = None
    budget: float | None = None
    rates: CostRates = field(default_factory=CostRates)
    handles: int | None = None

    def __post_init__(self) -> None:
        labels = tuple(str(x) for x in self.labels)
        if not labels:
            raise InputError("plan: 'labels' is empty; give at least one label to keep")
        if len(set(labels)) != len(labels):
            raise InputError(f"plan: 'labels' repeats a label: {list(labels)}")
        object.__setattr__(self, "labels", labels)
        for name in ("min_label_seconds", "response_seconds"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise InputError(f"plan: '{name}' must be a number of seconds >= 0, got "
                                 f"{value!r}")
        if self.response_seconds <= 0:
            raise InputError("plan: 'response_seconds' must be > 0")
        if self.max_jump_mm is not None and not (math.isfinite(self.max_jump_mm)
                                                 and self.max_jump_mm > 0):
            raise InputError(f"plan: 'max_jump_mm' must be > 0, got {self.max_jump_mm!r}")
        if self.budget is not None and not (math.isfinite(self.budget) and self.budget > 0):
            raise InputError(f"plan: 'budget' must be > 0, got {self.budget!r}")
        if self.handles is not None and (int(self.handles) != self.handles or self.handles < 0):
            raise InputError(f"plan: 'handles' must be a whole number of frames >= 0, got "
                             f"{self.handles!r}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["labels"] = list(self.labels)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PlanConstraints:
        rates = CostRates(**d.get("rates", {}))
        return cls(tuple(d["labels"]), d["min_label_seconds"], d["response_seconds"],
                   d.get("max_jump_mm"), d.get("budget"), rates, d.get("handles"))


def default_max_jump(parameters: dict[str, Any]) -> float:
    """The graph's own cut-check limit, else the ``default`` preset's threshold (40 mm)."""
    build = parameters.get("build") or {}
    limit = build.get("max_jump_mm")
    if isinstance(limit, (int, float)) and math.isfinite(limit) and limit > 0:
        return float(limit)
    return 40.0


def labels_arg(labels: Sequence[str] | str) -> tuple[str, ...]:
    """Labels from a list or a comma/space separated string."""
    if isinstance(labels, str):
        return tuple(x for x in re.split(r"[,\s]+", labels) if x)
    return tuple(labels)
