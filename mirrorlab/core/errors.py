"""One exception type for mistakes a user can fix.

The command line turns a :class:`MirrorlabError` into a single line on stderr
(what is wrong, and what to do about it) instead of a traceback. Library code
raises it wherever the cause is the caller's input: an unknown name, a bad
shape, a missing or mismatched file.
"""


class MirrorlabError(ValueError):
    """A user-fixable error; its message is one line naming the thing and the fix."""


def unknown_name(kind: str, name: str, choices) -> MirrorlabError:
    """The error for a name that is not one of ``choices`` (env, approach, reward...)."""
    options = ", ".join(sorted(choices))
    return MirrorlabError(f"unknown {kind} {name!r}: choose one of {options}")
