"""Steering on maps never seen: map generators feed `train_maps`, whose sub-goal network sees the map."""
