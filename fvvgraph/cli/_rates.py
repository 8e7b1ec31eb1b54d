"""The cost-model options ``fvvgraph budget`` and ``fvvgraph plan`` share."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

__all__ = ["add_rate_arguments", "rates_from"]

# option -> CostRates field, type, what it prices
_OPTIONS = (
    ("--per-minute", "per_minute_reconstruction", float,
     "reconstruction price per minute of content"),
    ("--farm-per-minute", "render_farm_per_minute", float, "render farm price per minute"),
    ("--pose-fps", "pose_fps_per_gpu", float, "2D pose estimation frames per second per node"),
    ("--render-nodes", "render_nodes", int, "render farm nodes"),
    ("--cameras", "cameras", int, "camera streams"),
    ("--currency", "currency", str, "currency symbol"),
)


def add_rate_arguments(parser: argparse.ArgumentParser) -> None:
    """The rate options, each defaulting to :class:`~fvvgraph.graph.budget.CostRates`'s."""
    from fvvgraph.graph.budget import CostRates

    d = CostRates()
    for option, name, kind, what in _OPTIONS:
        metavar = {float: "X", int: "N", str: "SYMBOL"}[kind]
        parser.add_argument(option, type=kind, default=None, dest=name, metavar=metavar,
                            help=f"{what} (default: {getattr(d, name)})")


def rates_from(args: argparse.Namespace, base: Any = None) -> Any:
    """The :class:`~fvvgraph.graph.budget.CostRates` of ``base`` (default: the defaults) with
    the options the user gave."""
    from fvvgraph.graph.budget import CostRates

    given = {name: getattr(args, name) for _, name, _, _ in _OPTIONS
             if getattr(args, name) is not None}
    return dataclasses.replace(base or CostRates(), **given)
