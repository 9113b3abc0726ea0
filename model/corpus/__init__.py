"""The TED Gesture Dataset format: the loader and its filters, training windows, Table I."""
