"""Interop with other Overcooked implementations."""
