"""The one exception type the command line turns into a one-line message."""


class CloserangeError(Exception):
    """A user-facing error: its message is one line naming the file, key, topic or message."""


class MessageRejected(CloserangeError):
    """A single bad input message: the run warns, skips it and goes on."""
