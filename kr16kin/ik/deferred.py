"""Fields of a result made on first read: the placeholders a solver stores and the descriptor that fills them.

A solver whose compiled call returns every field packed in one array stores a :class:`Pending`
under each field it defers (:data:`IN_INFO` under all but ``info`` when one object makes them
all); :class:`Deferrable`, set on the result class for each such field, makes the value on the
first read and stores it. :class:`kr16kin.ik.result.IKResult` uses them.
"""

from __future__ import annotations

from typing import Any, Callable

__all__ = ["Pending", "Deferred", "IN_INFO", "Deferrable"]


class Pending:
    """A placeholder for field values of an :class:`IKResult` made on first read: a solver whose
    compiled call returns every field packed in one array stores a ``Pending`` under each field it
    defers, and :meth:`fill` makes a field (a view of the packed array, the labels, the info dict)
    when it is first read; the field is a plain stored value after that (the same object on every
    read). Pickling, copying, ``repr``, equality and ``dataclasses.replace`` read the fields, so they
    never see a placeholder."""

    __slots__ = ()

    def fill(self, fields: dict[str, Any], name: str) -> Any:
        """Make the field ``name`` into ``fields`` (the result's ``__dict__``; any other field made on
        the way may be stored too, never one already made) and return its value."""
        raise NotImplementedError


class Deferred(Pending):
    """A message made on first read by ``make()`` (a solver's reason for an empty result, which costs
    more to word than the solve); it pickles and deep-copies as the string."""

    __slots__ = ("make",)

    def __init__(self, make: Callable[[], str]) -> None:
        self.make = make

    def fill(self, fields: dict[str, Any], name: str) -> str:
        m = fields[name] = self.make()
        return m

    def __reduce__(self) -> tuple[Any, ...]:
        return (str, (self.make(),))


class _InInfo(Pending):
    """:data:`IN_INFO`'s class."""

    __slots__ = ()


#: A deferred field made by the :class:`Pending` stored under ``info`` (one placeholder object per
#: result, whatever the number of fields it defers), which makes every field still deferred before
#: it replaces itself by the info dict.
IN_INFO = _InInfo()


class Deferrable:
    """A field of :class:`IKResult` that may hold a :class:`Pending`: the stored value, or the one
    the placeholder makes (and stores) on first read; ``__init__``, ``dataclasses.replace``, equality,
    repr and pickling all read or set it here."""

    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, cls: Any = None) -> Any:
        if obj is None:
            return self
        d = obj.__dict__
        v = d[self.name]
        if isinstance(v, Pending):
            if v is IN_INFO:
                v = d["info"]
                if not isinstance(v, Pending):  # info made meanwhile (another thread), which made this field first
                    v = d[self.name]
                    if not isinstance(v, Pending):
                        return v
            return v.fill(d, self.name)
        return v

    def __set__(self, obj: Any, value: Any) -> None:  # the frozen dataclass's __init__ (object.__setattr__)
        obj.__dict__[self.name] = value
