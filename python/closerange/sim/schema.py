"""A small checked reader for YAML documents: every error is one line naming the file and
the key path (``scene.yaml: people[0].waypoints[2]: expected [t, x, y, yaw]``)."""

from __future__ import annotations

import math
from collections.abc import Set
from typing import Any

from closerange.errors import CloserangeError


class Node:
    """A value of a parsed YAML document and where it sits (file, key path)."""

    def __init__(self, file: str, value: Any, path: str = "") -> None:
        self.file = file
        self.value = value
        self.path = path

    # ---- errors ----
    def error(self, message: str) -> CloserangeError:
        where = f"{self.file}: {self.path}: " if self.path else f"{self.file}: "
        return CloserangeError(where + message)

    def _child_path(self, key: str | int) -> str:
        if isinstance(key, int):
            return f"{self.path}[{key}]"
        return f"{self.path}.{key}" if self.path else key

    # ---- mappings ----
    def mapping(self, allowed: Set[str], required: Set[str] = frozenset()) -> Node:
        """Checks the value is a mapping with only `allowed` keys and all `required` ones."""
        if not isinstance(self.value, dict):
            raise self.error(f"expected a mapping, got {_kind(self.value)}")
        for key in self.value:
            if not isinstance(key, str) or key not in allowed:
                raise Node(self.file, None, self._child_path(str(key))).error(
                    f"unknown key (allowed: {', '.join(sorted(allowed))})"
                )
        for key in sorted(required):
            if key not in self.value:
                raise Node(self.file, None, self._child_path(key)).error("missing required key")
        return self

    def has(self, key: str) -> bool:
        return isinstance(self.value, dict) and key in self.value and self.value[key] is not None

    def child(self, key: str | int) -> Node:
        return Node(self.file, self.value[key], self._child_path(key))

    def get(self, key: str) -> Node | None:
        return self.child(key) if self.has(key) else None

    def items(self) -> list[tuple[str, Node]]:
        return [(k, self.child(k)) for k in self.value]

    # ---- sequences ----
    def sequence(self, length: int | None = None, expected: str | None = None) -> list[Node]:
        if not isinstance(self.value, list) or (length is not None and len(self.value) != length):
            raise self.error(f"expected {expected or 'a list'}, got {_show(self.value)}")
        return [self.child(i) for i in range(len(self.value))]

    # ---- scalars ----
    def number(
        self,
        minimum: float | None = None,
        maximum: float | None = None,
        *,
        strict_min: bool = False,
        expected: str = "a number",
    ) -> float:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(f"expected {expected}, got {_show(v)}")
        v = float(v)
        if minimum is not None and (v < minimum or (strict_min and v <= minimum)):
            raise self.error(f"must be {'>' if strict_min else '≥'} {minimum:g}, got {v:g}")
        if maximum is not None and v > maximum:
            raise self.error(f"must be ≤ {maximum:g}, got {v:g}")
        return v

    def integer(self, minimum: int | None = None) -> int:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(f"expected an integer, got {_show(v)}")
        if minimum is not None and v < minimum:
            raise self.error(f"must be ≥ {minimum}, got {v}")
        return v

    def boolean(self) -> bool:
        if not isinstance(self.value, bool):
            raise self.error(f"expected true or false, got {_show(self.value)}")
        return self.value

    def string(self, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(self.value, str):
            raise self.error(f"expected a string, got {_show(self.value)}")
        if choices is not None and self.value not in choices:
            raise self.error(f"expected one of {', '.join(choices)}, got {self.value!r}")
        return self.value

    def vector(
        self, length: int, expected: str | None = None, minimum: float | None = None, strict_min: bool = False
    ) -> list[float]:
        what = expected or f"a list of {length} numbers"
        items = self.sequence(length, what)
        for item in items:
            v = item.value
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise self.error(f"expected {what}, got {_show(self.value)}")
        return [item.number(minimum, strict_min=strict_min, expected=what) for item in items]


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return type(value).__name__


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
