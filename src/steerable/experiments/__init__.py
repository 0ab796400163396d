"""The paper's experiments and the benchmarks, with their reports (reports read results, never train)."""
