"""Training: the train loop and its extensions (teacher, grafting, curricula), the run folder, the understanding dataset and its training."""
