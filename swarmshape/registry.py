"""Name → implementation registries with lazy string entry points (as in Gymnasium).

Built-ins are registered as ``"module:attribute"`` strings and imported only
when first used; users register their own classes or entry strings.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping
from typing import Any

from .errors import ParameterError

__all__ = ["Registry", "Parameters", "check_keyword_params"]


def check_keyword_params(cls: type, params: Mapping[str, Any], where: str) -> list[str]:
    """Problems with ``params`` for ``cls.__init__``'s keyword parameters.

    Unknown names are reported (never silently ignored), naming ``where``
    (e.g. ``controller.params``) and the known names.
    """
    sig = inspect.signature(cls.__init__)
    known = [
        p.name
        for p in sig.parameters.values()
        if p.name != "self" and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
    ]
    if any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values()):
        return []
    problems = []
    for name in params:
        if name not in known:
            problems.append(
                f"{where}.{name}: unknown parameter for {getattr(cls, 'name', cls.__name__)!r} "
                f"(known: {', '.join(sorted(known)) or 'none'})"
            )
    return problems


class Parameters:
    """scikit-learn-style keyword parameters: ``__init__`` stores them, these read them back."""

    @classmethod
    def param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self) -> dict[str, Any]:
        """Constructor parameters and their current values."""
        return {k: getattr(self, k) for k in self.param_names()}

    def validate(self) -> list[str]:
        """Problems with the parameters, as ``name: reason`` strings."""
        return []

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"


class Registry:
    """A registry of named implementations.

    Parameters
    ----------
    kind
        What the registry holds, used in error messages (``"strategy"``).
    """

    def __init__(self, kind: str):
        self.kind = kind
        self._entries: dict[str, Any] = {}
        self._docs: dict[str, str] = {}

    def register(self, name: str, entry: Any, *, doc: str = "", overwrite: bool = False) -> None:
        """Register ``entry`` (a class or ``"module:attr"`` string) under ``name``."""
        if not overwrite and name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._entries[name] = entry
        self._docs[name] = doc

    def __contains__(self, name: str) -> bool:
        return name in self._entries

    def names(self) -> list[str]:
        return sorted(self._entries)

    def doc(self, name: str) -> str:
        if self._docs.get(name):
            return self._docs[name]
        obj = self.get(name)
        return (inspect.getdoc(obj) or "").split("\n")[0]

    def get(self, name: str) -> Any:
        """The implementation registered as ``name`` (imported on first use)."""
        if name not in self._entries:
            raise ParameterError(
                f"unknown {self.kind} {name!r} (known: {', '.join(self.names()) or 'none'})"
            )
        entry = self._entries[name]
        if isinstance(entry, str):
            module, _, attr = entry.partition(":")
            entry = getattr(importlib.import_module(module), attr)
            self._entries[name] = entry
        return entry

    def make(
        self, name: str, params: Mapping[str, Any] | None = None, where: str = "params", validate: bool = True
    ):
        """Instantiate ``name`` with keyword ``params``, validating them first.

        Unknown parameter names are always rejected; ``validate=False`` skips
        the object's own ``validate()`` (for callers that add more checks).

        Raises
        ------
        ParameterError
            Listing every unknown or invalid parameter as ``where.name: reason``.
        """
        cls = self.get(name)
        params = dict(params or {})
        problems = check_keyword_params(cls, params, where)
        if problems:
            raise ParameterError(problems)
        obj = cls(**params)
        check = getattr(obj, "validate", None) if validate else None
        if check is not None:
            problems = [f"{where}.{p}" for p in check()]
            if problems:
                raise ParameterError(problems)
        return obj
