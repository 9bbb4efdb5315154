"""The one exception type for bad input."""


class CaseError(ValueError):
    """A case file, a ``--set`` override or a parameter is invalid.

    Printed by the CLI as ``error: <key>: <reason>`` with exit code 2.
    """

    def __init__(self, key: str, reason: str):
        self.key = key
        self.reason = reason
        super().__init__(f"{key}: {reason}" if key else reason)
