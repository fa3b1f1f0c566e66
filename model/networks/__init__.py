"""The networks of docs/selection.md §6: one module per part, assembled in :class:`GNNRNN`."""

from model.networks.future_decoder import FutureDecoder
from model.networks.gnn_rnn import CHANNELS, GNNRNN
from model.networks.history_encoder import HistoryEncoder
from model.networks.interaction_encoder import InteractionEncoder

__all__ = ["CHANNELS", "FutureDecoder", "GNNRNN", "HistoryEncoder", "InteractionEncoder"]
