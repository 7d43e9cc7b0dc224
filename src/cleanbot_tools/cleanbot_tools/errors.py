"""The one exception type the command line turns into a one-line error message."""


class UserError(Exception):
    """Something the user gave us is wrong (a name, a file, a value); the message says what and where."""
