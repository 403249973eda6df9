"""Find policies by name, or by ``"package.module:Class"`` for a user's own class."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from overcooked_po.core.errors import RegistryError

from .base import Policy

_REGISTRY: dict[str, Callable[..., Policy]] = {}
#: Packages that register more policies when imported (``baselines``: the trained "sb3-*"
#: policies); each is imported on the first lookup, and skipped when it is not installed.
PLUGINS = ("baselines",)


def _load_plugins() -> None:
    for name in PLUGINS:
        try:
            importlib.import_module(name)
        except ImportError:
            pass


def register(name: str, factory: Callable[..., Policy]) -> None:
    """Make ``factory(**kwargs)`` available as ``make_policy(name, **kwargs)``."""
    _REGISTRY[name] = factory


def names() -> list[str]:
    """The registered policy names."""
    _load_plugins()
    return sorted(_REGISTRY)


def make_policy(spec: str | Policy, **kwargs: Any) -> Policy:
    """A policy from a registered name, a ``"module:Class"`` path, or a policy object.

    Raises ``RegistryError`` for an unknown name (listing the known ones), a path that does not
    import, or a class whose instances lack ``reset`` and ``act``.
    """
    if not isinstance(spec, str):
        if not isinstance(spec, Policy):
            raise RegistryError(
                f"{spec!r} is not a policy: it needs reset(seed) and act(observation, info)"
            )
        return spec
    if spec not in _REGISTRY:
        _load_plugins()
    if spec in _REGISTRY:
        return _REGISTRY[spec](**kwargs)
    if ":" not in spec:
        raise RegistryError(
            f"unknown agent {spec!r}; known agents: {', '.join(names())}, or a "
            "'package.module:Class' path"
        )
    module_name, _, attr = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise RegistryError(f"cannot import {module_name!r} for agent {spec!r}: {e}") from None
    try:
        factory = getattr(module, attr)
    except AttributeError:
        raise RegistryError(f"module {module_name!r} has no {attr!r} (agent {spec!r})") from None
    policy = factory(**kwargs)
    if not isinstance(policy, Policy):
        raise RegistryError(
            f"{spec!r} built {policy!r}, which is not a policy: it needs reset(seed) and "
            "act(observation, info)"
        )
    return policy
