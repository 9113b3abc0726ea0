"""The one exception type for mistakes a user can fix (bad file, missing column, ...).

The command line turns it into a one-line message and exit code 2; anything else is a bug and
keeps its traceback.
"""


class UserError(Exception):
    """A problem with the user's input; the message says what is wrong and how to fix it."""


class UserNotice(UserWarning):
    """Something a user should know that does not stop the work (a corpus without a test split);
    the command line prints it as one line."""
