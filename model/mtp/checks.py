"""The checks an MTP build passes as it is read: its columns (names, list widths) and the
invariants the graph and the loss rely on, each failure naming the file, column and row."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.errors import ModelError
from model.mtp.tensors import NUM_CENTRES, NUM_SLOTS, NUM_TARGETS

REQUIRED_COLUMNS = (
    "segment",
    "ego_id",
    "frame",
    "split",
    "node_ids",
    "hist",
    "hist_mask",
    "fut",
    "fut_mask",
    "node_slots",
)
OPTIONAL_COLUMNS = ("node_role", "origin", "node_lane", "node_size")


def check_columns(path: Path, schema: Any, pa: Any) -> tuple[int, int, int]:
    """(N, T_h, T_f) from the schema; a ModelError naming file and column when it is off."""
    for name in REQUIRED_COLUMNS:
        if name not in schema.names:
            raise ModelError(f"{path}: column {name} is missing (docs/mtp.md, Arrays)")
    for name in (*REQUIRED_COLUMNS[4:], *OPTIONAL_COLUMNS):
        if name in schema.names and not pa.types.is_fixed_size_list(schema.field(name).type):
            raise ModelError(
                f"{path}, column {name}: expected a fixed-size list, got {schema.field(name).type}"
            )
    n = schema.field("node_ids").type.list_size
    hist_width = schema.field("hist").type.list_size
    fut_width = schema.field("fut").type.list_size
    if hist_width % (2 * n) or fut_width % (2 * NUM_TARGETS):
        raise ModelError(
            f"{path}, column hist/fut: {hist_width}/{fut_width} values is not nodes ({n}) x "
            f"points x 2 / {NUM_TARGETS} targets x points x 2"
        )
    widths = {
        "hist_mask": n,
        "fut_mask": NUM_TARGETS,
        "node_slots": NUM_CENTRES * NUM_SLOTS,
        "node_role": n,
        "node_lane": n,
        "node_size": 2 * n,
        "origin": 2,
    }
    for name, width in widths.items():
        if name in schema.names and schema.field(name).type.list_size != width:
            raise ModelError(
                f"{path}, column {name}: {schema.field(name).type.list_size} values per row, "
                f"expected {width}"
            )
    return n, hist_width // (2 * n), fut_width // (2 * NUM_TARGETS)


def check_values(
    where: Path, hist_mask: Tensor, fut_mask: Tensor, node_slots: Tensor, first_row: int
) -> None:
    """The invariants the graph and the loss rely on, row numbers (from ``first_row``) named."""

    def fail(column: str, bad: Tensor, what: str) -> None:
        rows = torch.nonzero(bad).flatten()
        if rows.numel():
            raise ModelError(f"{where}, column {column}: row {first_row + int(rows[0])} {what}")

    if hist_mask.shape[0] == 0:
        return
    fail("hist_mask", ~hist_mask[:, 0], "has no ego (node 0)")
    fail(
        "fut_mask",
        (fut_mask != hist_mask[:, 1:NUM_CENTRES]).any(1),
        "differs from hist_mask of nodes 1-8 (a target needs its history)",
    )
    fail("fut_mask", ~fut_mask.any(1), "has no target")
    slots = node_slots.long()
    nodes = hist_mask.shape[1]
    fail("node_slots", ((slots < -1) | (slots >= nodes)).flatten(1).any(1), "out of range")
    points_at = torch.gather(hist_mask, 1, slots.clamp(min=0).flatten(1)).view_as(slots)
    fail("node_slots", ((slots >= 0) & ~points_at).flatten(1).any(1), "names an empty node")
