"""Error types of our own, so callers can tell bad input from bugs.

Every refusal names the offending field, so the command line can print one line and exit 2.
"""


class CorouteError(Exception):
    """Base of every error coroute_ros raises on purpose."""


class InputError(CorouteError):
    """Bad user input (instance file, plan file, message): `field` names what is wrong."""

    def __init__(self, field: str, message: str):
        self.field = field
        self.reason = message
        super().__init__(f"{field}: {message}")


class InstanceError(InputError):
    """A `coroute.instance/1` document (or the equivalent in memory) breaks docs/PROBLEM.md section 3."""


class PlanError(InputError):
    """A `coroute.plan/1` document cannot be read as a plan at all (schema, structure)."""
