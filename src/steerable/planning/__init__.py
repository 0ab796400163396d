"""Planners over maps: BFS distances and regions, A* and Dijkstra with 4 or 8 moves, and planned moves played on
the true walls. They read maps only; the environments and the agent build on them."""
