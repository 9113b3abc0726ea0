"""The proposed network and everything around it: the network (`network`), its vocabulary,
training (`train`), the checkpoint file, generation for any text (`generate`) and the fast CPU
inference paths (`fast_encoder`, `fast_decoder`, sharing `gru`). The default checkpoint ships
here as `default_checkpoint.pt`."""
