"""Exceptions raised by the gimbal model core."""


class GimbalModelError(ValueError):
    """Base class of every error the model core raises."""


class InvalidParameterError(GimbalModelError):
    """A physical or numerical parameter violates its invariant (the message says which)."""


class SingularityError(GimbalModelError):
    """A kinematic map was evaluated at (or too near) the gimbal singularity."""
