"""The one exception type the `kdsm` command turns into a one-line message and exit code 2."""


class KdsmError(Exception):
    """Bad input or a failed stage, with a message that names the file and field at fault."""
