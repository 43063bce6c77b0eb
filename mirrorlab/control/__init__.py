"""The body's own controllers, which know its model: teachers for training, ceilings for the dance."""
