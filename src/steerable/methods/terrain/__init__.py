"""Terrain: what each kind of ground costs, and what it does besides (slip, hazard, one way), learned from the
agent's own steps, steered at the least (expected) cost (`steerable train terrain`)."""
