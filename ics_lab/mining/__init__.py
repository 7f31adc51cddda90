"""Working with learned populations: agreement and differences between them, rule tables,
compaction, basic rules across runs, and recycling rules into a new run."""
