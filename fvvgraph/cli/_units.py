"""The ``--units`` option every command that reads takes shares (one definition, one help)."""

from __future__ import annotations

import argparse
import dataclasses
import logging
from pathlib import Path
from typing import Any

from fvvgraph.conventions import UNITS_CHOICES

__all__ = ["add_units_option", "with_units"]

_UNITS_HELP = ("length unit of .bvh/.trc takes: cmu is the CMU database's 1/0.45 inch; auto "
               "takes a TRC header's unit, else the one unit that makes the performer 1.2-2.2 "
               "m tall, and says which on stderr (.npz clips are metres)")


def add_units_option(parser: argparse.ArgumentParser, *, recorded: bool = False) -> None:
    """Add ``--units {auto, m, cm, mm, inch, ft, cmu}`` to ``parser``.

    ``recorded``: the command re-reads takes named in matches.json or graph.json, which record
    the unit each was read in; the option's default (None) then keeps the recorded unit
    (``auto`` where none is), and a unit given overrides it.
    """
    default = None if recorded else "auto"
    where = ("default: the unit matches.json/graph.json records for each take, else auto"
             if recorded else "default: %(default)s")
    parser.add_argument("--units", choices=UNITS_CHOICES, default=default,
                        help=f"{_UNITS_HELP}; {where}")
    # The unit each take is read in is said in one line per take (INFO): the command line shows
    # those lines whatever the verbosity.
    logging.getLogger("fvvgraph.io.units").setLevel(logging.INFO)


def with_units(matches: Any, units: str | None) -> Any:
    """``matches`` (a matches.json path) as it is, or, with ``units``, its table with every
    ``.bvh``/``.trc`` clip recorded in ``units`` (the cut check then reads it so, and the graph
    records it)."""
    if units is None:
        return matches
    from fvvgraph.graph._matches import read_matches_table

    table = read_matches_table(matches)
    clips = tuple(dataclasses.replace(c, units=units, units_note=f"given as {units}")
                  if Path(c.path).suffix.lower() in (".bvh", ".trc") else c
                  for c in table.clips)
    return dataclasses.replace(table, clips=clips)
