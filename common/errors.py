"""The one exception type that reaches the user as a single line on stderr."""


class UserError(Exception):
    """Something the user can fix: the message says what is wrong and what to do."""
