"""The map-conditioned method: a novelty walker on a stream of generated maps, its walks a move model that steers
on any map (`steerable train maps`)."""
