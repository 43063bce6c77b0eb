"""The course: the chapters' exercise checks and the learner's copy of the notebooks."""
