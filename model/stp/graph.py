"""STP's star graphs are the core's (:mod:`model.graph`); this name stays for old imports."""

from model.graph import StarBatch, collate_star_graphs, star_edge_index

__all__ = ["StarBatch", "collate_star_graphs", "star_edge_index"]
