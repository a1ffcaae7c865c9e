"""How a record is stored: a frozen dataclass as one JSON object, each field under its
key (its own name unless the field names it), read back by the field's reader, which
refuses a value of the wrong type with :class:`RecordError` naming the file and key."""

from __future__ import annotations

import copy
import dataclasses
import enum
from collections.abc import Callable, Mapping
from dataclasses import field
from typing import Any, ClassVar, TypeVar, cast

from vibroseg.errors import AnalysisError


class RecordError(AnalysisError):
    """A record file (forces.json) does not have the layout this vibroseg reads."""


def at(where: str, name: str) -> str:
    """``where`` (a file) and the key ``name`` in it, for an error message."""
    return f"{where}: key {name!r}"


def number(value: Any, where: str) -> float | None:
    """A number or null [any unit]; ints stay ints (the bytes do not change)."""
    if value is None or (isinstance(value, int | float) and not isinstance(value, bool)):
        return value
    raise RecordError(f"{where} must be a number or null; got {value!r}")


def required_number(value: Any, where: str) -> float:
    num = number(value, where)
    if num is None:
        raise RecordError(f"{where} must be a number; got null")
    return num


def integer(value: Any, where: str) -> int | None:
    if value is None or (isinstance(value, int) and not isinstance(value, bool)):
        return value
    raise RecordError(f"{where} must be an integer or null; got {value!r}")


def required_integer(value: Any, where: str) -> int:
    num = integer(value, where)
    if num is None:
        raise RecordError(f"{where} must be an integer; got null")
    return num


def text(value: Any, where: str) -> str | None:
    if value is None or isinstance(value, str):
        return value
    raise RecordError(f"{where} must be a string or null; got {value!r}")


def required_text(value: Any, where: str) -> str:
    got = text(value, where)
    if got is None:
        raise RecordError(f"{where} must be a string; got null")
    return got


def flag(value: Any, where: str) -> bool | None:
    if value is None or isinstance(value, bool):
        return value
    raise RecordError(f"{where} must be true, false or null; got {value!r}")


def numbers(value: Any, where: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise RecordError(f"{where} must be a list of numbers; got {value!r}")
    return tuple(required_number(v, where) for v in value)


def pair(value: Any, where: str) -> tuple[float, float] | None:
    if value is None:
        return None
    nums = numbers(value, where)
    if len(nums) != 2:
        raise RecordError(f"{where} must be a pair of numbers; got {value!r}")
    return (nums[0], nums[1])


def required_pair(value: Any, where: str) -> tuple[float, float]:
    got = pair(value, where)
    if got is None:
        raise RecordError(f"{where} must be a pair of numbers; got null")
    return got


def texts(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list | tuple):
        raise RecordError(f"{where} must be a list of strings; got {value!r}")
    return tuple(required_text(v, where) for v in value)


def mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise RecordError(f"{where} must be an object; got {value!r}")
    return copy.deepcopy(dict(value))


def optional_mapping(value: Any, where: str) -> dict[str, Any] | None:
    return None if value is None else mapping(value, where)


def sentences(value: Any, where: str) -> dict[str, str]:
    return {str(k): required_text(v, where) for k, v in mapping(value, where).items()}


_E = TypeVar("_E", bound=enum.StrEnum)


def member(kind: type[_E]) -> Callable[[Any, str], _E]:
    def read(value: Any, where: str) -> _E:
        try:
            return kind(value)
        except ValueError:
            allowed = ", ".join(m.value for m in kind)
            raise RecordError(f"{where} must be one of {allowed}; got {value!r}") from None

    return read


_R = TypeVar("_R", bound="Record")


def nested(kind: type[_R]) -> Callable[[Any, str], _R]:
    def read(value: Any, where: str) -> _R:
        return kind.from_json(mapping(value, where), where=where)

    return read


def optional(kind: type[_R]) -> Callable[[Any, str], _R | None]:
    def read(value: Any, where: str) -> _R | None:
        return None if value is None else nested(kind)(value, where)

    return read


def stored_as(name: str | None, read: Callable[[Any, str], Any]) -> Any:
    """A dataclass field stored under ``name`` (its own name when None), read by ``read``."""
    return field(metadata={"key": name, "read": read})


def of(read: Callable[[Any, str], Any]) -> Any:
    return stored_as(None, read)


def plain(value: Any) -> Any:
    """``value`` as JSON: records as objects, enums as their strings, tuples as lists."""
    if isinstance(value, Record):
        return value.to_json()
    if isinstance(value, enum.StrEnum):
        return str(value)
    if isinstance(value, tuple | list):
        return [plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    return value


class Record:
    """A frozen dataclass stored as one JSON object: each field under its key, then the
    keys derived from the fields (:attr:`DERIVED`, written by :meth:`derived`)."""

    #: JSON keys computed from the fields (written, checked on reading, not stored)
    DERIVED: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def _fields(cls) -> tuple[dataclasses.Field[Any], ...]:
        return dataclasses.fields(cast(Any, cls))

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The JSON keys of the record, in the order it writes them."""
        return (*(f.metadata["key"] or f.name for f in cls._fields()), *cls.DERIVED)

    def derived(self) -> dict[str, Any]:
        """The values of :attr:`DERIVED`."""
        return {}

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON object (plain dicts, lists, strings and numbers)."""
        out = {f.metadata["key"] or f.name: plain(getattr(self, f.name)) for f in self._fields()}
        out.update(self.derived())
        return out

    @classmethod
    def from_json(cls: type[_R], data: Mapping[str, Any], *, where: str = "record") -> _R:
        """The record of ``data``, which must hold exactly :meth:`keys` (``where`` names
        the file in the errors)."""
        extra = sorted(set(data) - set(cls.keys()))
        if extra:
            raise RecordError(f"{where}: unknown keys {', '.join(map(repr, extra))}")
        return cls._take(data, where)

    @classmethod
    def _take(cls: type[_R], data: Mapping[str, Any], where: str) -> _R:
        """The record of the keys of ``data`` it owns (others are left alone)."""
        values: dict[str, Any] = {}
        for f in cls._fields():
            key = f.metadata["key"] or f.name
            if key not in data:
                raise RecordError(f"{where}: no key {key!r} (written by another vibroseg?)")
            values[f.name] = f.metadata["read"](data[key], at(where, key))
        record = cls(**values)
        for key, value in record.derived().items():
            if key not in data:
                raise RecordError(f"{where}: no key {key!r} (written by another vibroseg?)")
            if data[key] != value:
                raise RecordError(
                    f"{where}: key {key!r} is {data[key]!r}, its fields give {value!r}"
                )
        return record
