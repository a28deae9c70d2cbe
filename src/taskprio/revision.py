"""A process-wide revision number of model parameters.

Task and robot objects bump it whenever a public attribute is assigned (a target, a gain, a
limit, an activation state), and so does a controller when one of its settings changes. A
compiled controller packs its parameters into arrays once and repacks only when the number
has moved since: one integer comparison per step instead of reading every parameter.
"""

from __future__ import annotations

__all__ = ["REVISION", "bump"]


class _Revision:
    __slots__ = ("value",)

    def __init__(self) -> None:
        self.value = 0


#: The current revision; compare ``REVISION.value`` with a remembered one.
REVISION = _Revision()


def bump() -> None:
    """Note that some model parameter changed."""
    REVISION.value += 1
