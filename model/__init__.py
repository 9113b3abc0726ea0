"""Text to gesture: the PCA pose space and word vectors at the top; in rooms: `corpus` (the
TED-format loader, windows, Table I), `synthetic` (the synthetic corpus), `seq2seq` (the proposed
network, its training and generation), `evaluation` (objective metrics) and `figures` (Fig. 3 and
Fig. 5). The types, errors and files it shares with the rest of the toolkit are in `core`.

This package imports only `core` of the toolkit, and importing it does not import torch.
"""
