"""Prove two builds equal: the same shard and manifest bytes, the same rows in every relation.

A speed change must not change what a build holds. Run it on a build made before the
change (the reference) and one made after:

    python benchmarks/compare_builds.py bench-out/reference/stp bench-out/after/stp

Compares byte for byte every file the build publishes except the inspection database
(whose bytes depend on DuckDB's storage), and, for every table in both
`inspect.duckdb` files, its row count and an order-independent hash of its rows. A
relation to which the candidate only added columns (keys a faster plan joins on) is
compared on the reference's columns, and the added columns are named.
Exits 1 and names what differs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import duckdb

INSPECT_DB = "inspect.duckdb"


def published_files(build: Path) -> dict[str, Path]:
    """Every file of the build but the inspection database, by path inside the build."""
    return {
        str(p.relative_to(build)): p
        for p in sorted(build.rglob("*"))
        if p.is_file() and p.name != INSPECT_DB and not p.name.endswith(".wal")
    }


def _columns(con: duckdb.DuckDBPyConnection, name: str) -> list[str]:
    return [row[0] for row in con.execute(f'describe "{name}"').fetchall()]


def _digest(con: duckdb.DuckDBPyConnection, name: str, columns: list[str]) -> tuple[int, int]:
    """Row count and an order-independent hash of the rows, on the given columns."""
    picked = ", ".join(f'"{column}"' for column in columns)
    rows, digest = con.execute(
        f"select count(*), coalesce(sum(hash(r)::hugeint), 0)"
        f' from (select {picked} from "{name}") as r'
    ).fetchone()
    return int(rows), int(digest)


def relation_digests(db: Path) -> dict[str, tuple[int, int]]:
    """Row count and an order-independent hash of the rows of every table and view."""
    con = duckdb.connect(str(db), read_only=True)
    try:
        names = [row[0] for row in con.execute("show tables").fetchall()]
        return {name: _digest(con, name, _columns(con, name)) for name in names}
    finally:
        con.close()


def _added_columns_only(reference: Path, candidate: Path, name: str) -> str | None:
    """None if the relation's rows agree on the reference's columns; else what differs."""
    ref, new = (
        duckdb.connect(str(db / INSPECT_DB), read_only=True) for db in (reference, candidate)
    )
    try:
        ref_columns, new_columns = _columns(ref, name), _columns(new, name)
        if not set(ref_columns) <= set(new_columns):
            return f"relation {name}: columns {sorted(set(ref_columns) - set(new_columns))} gone"
        if _digest(ref, name, ref_columns) != _digest(new, name, ref_columns):
            return f"relation {name}: rows differ on the reference's columns"
        return None
    finally:
        ref.close()
        new.close()


def differences(reference: Path, candidate: Path) -> tuple[list[str], list[str]]:
    """What differs between two builds (empty when equal), and notes on added relations."""
    problems, notes = [], []
    ref_files, new_files = published_files(reference), published_files(candidate)
    for name in sorted(ref_files.keys() | new_files.keys()):
        if name not in new_files or name not in ref_files:
            problems.append(f"{name}: only in {'reference' if name in ref_files else 'candidate'}")
        elif ref_files[name].read_bytes() != new_files[name].read_bytes():
            problems.append(f"{name}: bytes differ")
    ref_rel = relation_digests(reference / INSPECT_DB)
    new_rel = relation_digests(candidate / INSPECT_DB)
    for name in sorted(ref_rel.keys() | new_rel.keys()):
        if name not in new_rel or name not in ref_rel:
            where = "reference" if name in ref_rel else "candidate"
            (notes if where == "candidate" else problems).append(
                f"relation {name}: only in {where}"
            )
        elif ref_rel[name] != new_rel[name]:
            problem = _added_columns_only(reference, candidate, name)
            if problem:
                problems.append(problem)
            else:
                notes.append(
                    f"relation {name}: same rows on the reference's columns, columns added"
                )
    return problems, notes


def main() -> None:
    """Compare the two builds named on the command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path)
    parser.add_argument("candidate", type=Path)
    args = parser.parse_args()
    problems, notes = differences(args.reference, args.candidate)
    n_files = len(published_files(args.reference))
    print("\n".join(notes))
    if problems:
        print("\n".join(problems))
        sys.exit(1)
    print(f"equal: {n_files} files byte for byte, every relation's rows")


if __name__ == "__main__":
    main()
