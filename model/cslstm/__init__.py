"""The CS-LSTM protocol's task: its native loader (protocol §8) and the GNN-RNN on it."""
