"""Hindsight sub-goals: walks, memory editing in both directions with shaping, and the sub-goal network's learner."""
