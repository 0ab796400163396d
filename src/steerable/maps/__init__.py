"""Maps and their formats: `GridMap` and its one-step dynamics, wall sets, the Moving AI formats, generated maps,
Minigrid layouts, the key-door stages. No planner and no environment: the floors above build on these."""
