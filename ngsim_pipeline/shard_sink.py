"""The Parquet sink every task's shard writer feeds: files and row groups cut by rows only."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from ngsim_pipeline.atomic import file_sha256
from ngsim_pipeline.shards import SHARDS_DIR, ShardFile, ShardLayout

# Shard files encoded at once, beside the next rows' SQL and layout (each holds a file's
# rows: about 360 MB for MTP's 33 nodes, 85 MB for STP)
_FILES_ENCODED_AT_ONCE = 2


class ShardSink:
    """Cuts a stream of tables into files and row groups whose bounds depend on rows only.

    A file holds `rows_per_file` rows (rounded up to whole row groups), the last one the
    rest; an empty stream still gives one file. Each file is encoded in a thread of its
    own, up to `_FILES_ENCODED_AT_ONCE` at once (pyarrow releases the GIL), while the
    caller queries and lays out the next rows. Use it in a `with` block.
    """

    def __init__(
        self,
        out_dir: Path,
        schema: pa.Schema,
        layout: ShardLayout,
        folder: str = SHARDS_DIR,
        dictionary_columns: tuple[str, ...] | None = None,
    ) -> None:
        self.out_dir, self.schema, self.layout, self.folder = out_dir, schema, layout, folder
        # Parquet's use_dictionary: every column (None), or only these
        self.use_dictionary = True if dictionary_columns is None else list(dictionary_columns)
        group = layout.rows_per_row_group
        self.rows_per_file = -(-layout.rows_per_file // group) * group
        self._pool = ThreadPoolExecutor(max_workers=_FILES_ENCODED_AT_ONCE)
        self._files: list[Future[ShardFile]] = []
        self._pending: list[pa.Table] = []
        self._pending_rows = 0

    def __enter__(self) -> ShardSink:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def add(self, table: pa.Table) -> None:
        """Queue rows; every full file's worth is handed to a thread to encode."""
        # DuckDB hands back variable lists; the schema makes them fixed-size and non-null.
        self._pending.append(table.cast(self.schema))
        self._pending_rows += table.num_rows
        while self._pending_rows >= self.rows_per_file:
            self._cut(self.rows_per_file)

    def _cut(self, rows: int) -> None:
        merged = pa.concat_tables(self._pending) if self._pending else self.schema.empty_table()
        head, rest = merged.slice(0, rows), merged.slice(rows)
        self._pending, self._pending_rows = [rest], rest.num_rows
        name = f"{self.folder}/part-{len(self._files):05d}.parquet"
        # wait for a thread before queueing more: bounds the rows held in memory
        running = [f for f in self._files if not f.done()]
        if len(running) >= _FILES_ENCODED_AT_ONCE:
            running[0].result()
        self._files.append(self._pool.submit(self._write_file, name, head))

    def _write_file(self, name: str, table: pa.Table) -> ShardFile:
        group = self.layout.rows_per_row_group
        with pq.ParquetWriter(
            self.out_dir / name,
            self.schema,
            compression=self.layout.compression,
            use_dictionary=self.use_dictionary,
        ) as writer:
            for start in range(0, max(table.num_rows, 1), group):
                writer.write_table(table.slice(start, group), row_group_size=group)
        return ShardFile(name, table.num_rows, file_sha256(self.out_dir / name))

    def close(self) -> list[ShardFile]:
        """Write what is left; the files in order, once every thread is done."""
        if self._pending_rows or not self._files:
            self._cut(self._pending_rows)  # an empty build still gets one shard
        return [future.result() for future in self._files]


def stream_query(
    con: duckdb.DuckDBPyConnection, query: str, sink: ShardSink, batch_rows: int
) -> None:
    """Feed a query's rows to a sink in record batches, never the whole result at once."""
    reader = con.sql(query).to_arrow_reader(batch_rows)
    for batch in reader:
        sink.add(pa.Table.from_batches([batch]).select(sink.schema.names))
