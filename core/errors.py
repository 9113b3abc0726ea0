"""The toolkit's error types: `UserError` for mistakes a user can fix (a bad file, a missing
column, a wrong setting), `UserNotice` for what a user should know that does not stop the work.

The command line turns a UserError into one line and exit code 2; anything else is a bug and
keeps its traceback. A library error names the parameter at fault, not a command-line flag: the
message holds `{param}` where the parameter is named, a Python caller reads the parameter's name
and the command line its flag.

>>> err = UserError("{param} must be positive, got -1", param="hours")
>>> str(err), err.render("--hours")
('hours must be positive, got -1', '--hours must be positive, got -1')
"""


class UserError(Exception):
    """A problem with the user's input; the message says what is wrong and how to fix it.
    `param`: the parameter at fault, written `{param}` in the message."""

    def __init__(self, message: str, param: str | None = None):
        self.template, self.param = message, param
        super().__init__(self.render())

    def __reduce__(self):  # raised in a worker process, it reaches the build whole
        return type(self), (self.template, self.param)

    def render(self, flag: str | None = None) -> str:
        """The message, naming the parameter as `flag` (the command line's) or by its own name."""
        if self.param is None:
            return self.template
        return self.template.replace("{param}", flag or self.param)


class UserNotice(UserWarning):
    """Something a user should know that does not stop the work (a corpus without a test split);
    the command line prints it as one line."""
