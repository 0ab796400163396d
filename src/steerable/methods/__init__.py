"""The training loop (the paper's Algorithm 1: simulate, store, edit, learn), its state and its run directories."""
