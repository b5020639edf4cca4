"""User-facing exceptions: the command line turns each into a one-line message."""


class CloserangeError(Exception):
    """A user-facing error: its message is one line naming the file, key, topic or message."""


class MessageRejected(CloserangeError):
    """One input message the pipeline cannot use (wrong image size, unknown encoding, data cut
    short, beam count mismatch): its message is the one-line reason; the caller warns and skips it."""
