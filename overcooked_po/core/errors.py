"""Errors raised by overcooked_po. Every one is a ``ValueError`` subclass."""


class OvercookedPOError(ValueError):
    """Base class of every error this package raises for bad input."""


class LayoutError(OvercookedPOError):
    """A layout name, file or grid that cannot be used."""


class ViewError(OvercookedPOError):
    """A view string or object that cannot be parsed."""


class ActionError(OvercookedPOError):
    """An action that is out of range, of the wrong type, or for an unknown agent."""


class StateError(OvercookedPOError):
    """A game state (or state dict) that does not fit its layout."""


class ObservationError(OvercookedPOError):
    """An observation that does not fit the tracker or layout it is given to."""


class QuestionError(OvercookedPOError):
    """An unknown question id, variant or option."""


class RegistryError(OvercookedPOError):
    """An unknown agent, tracker or model name, or a ``module:Class`` that does not load."""


class SeedError(OvercookedPOError):
    """A seed that is not a non-negative whole number (or None)."""


class CheckpointError(OvercookedPOError):
    """A policy checkpoint that is corrupt, foreign, or would run code when loaded."""


class OutputError(OvercookedPOError):
    """An output folder that cannot be used: not writable, full, or locked by another run."""
