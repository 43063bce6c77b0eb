"""What every layer shares: the one error type, the repository's folders, atomic files and checkpoints."""
