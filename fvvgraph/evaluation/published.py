"""The paper's published evaluation figures (MacQuarrie & Steed 2020, Table 1), in one place.

Every comparison with the paper reads them from here; none is ever printed as a measured figure.
"""

from __future__ import annotations

__all__ = ["PAPER_AUC", "PAPER_TABLE"]

#: The paper's means (Table 1): self-similarity and all pairs.
PAPER_AUC = {"self_auc_mean": 0.988, "all_pairs_auc_mean": 0.972}
#: The paper's Table 1 by kind pair (``None``: blank).
PAPER_TABLE: dict[tuple[str, str], float | None] = {
    ("walk_forward", "walk_forward"): 0.980,
    ("start_walking", "walk_forward"): 0.970,
    ("start_walking", "start_walking"): 0.985,
    ("stop_walking", "walk_forward"): 0.975,
    ("stop_walking", "start_walking"): 0.978,
    ("stop_walking", "stop_walking"): 0.993,
    ("jump", "walk_forward"): None,
    ("jump", "start_walking"): 0.996,
    ("jump", "stop_walking"): 0.996,
    ("jump", "jump"): 0.988,
    ("turn_180", "walk_forward"): 0.963,
    ("turn_180", "start_walking"): 0.915,
    ("turn_180", "stop_walking"): 0.938,
    ("turn_180", "jump"): 0.982,
    ("turn_180", "turn_180"): 0.993,
    ("walk_arc", "walk_forward"): 0.966,
    ("walk_arc", "start_walking"): 0.952,
    ("walk_arc", "stop_walking"): 0.943,
    ("walk_arc", "jump"): None,
    ("walk_arc", "turn_180"): 0.961,
    ("walk_arc", "walk_arc"): 0.988,
}
