"""mirrorlab: the dancer in the mirror, rebuilt as a course.

Importing the package registers its gymnasium environments
(``mirrorlab/Reacher-v0``).
"""
from mirrorlab import envs as envs  # noqa: F401  (registers the environments)

__version__ = "0.1.0"
