"""`steerable bench`: the benchmarks. Each measures speed or cost beside the tool a user would pick instead and
writes its numbers to a file, never into a test (`BENCHMARKS.md` says what was measured and how to rerun it)."""
