algo: {learning_rate: 0.00003, clip_range: 0.1}
