"""Learning: teacher-labelled datasets, the distilled neural allocator, SB3 training."""
