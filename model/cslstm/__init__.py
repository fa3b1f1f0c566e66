"""The CS-LSTM protocol's task: its native loader (docs/cslstm.md §8) and the GNN-RNN on it."""
