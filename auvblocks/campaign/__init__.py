"""The campaign layer: cases, execution on any Executor, results on disk."""
