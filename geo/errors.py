"""The one exception type for bad user input, so the CLI can print one line and exit 2."""


class InputError(ValueError):
    """Bad input: the message is one line naming the file, the feature and what is wrong."""
