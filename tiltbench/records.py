"""Compiled records: numba structrefs whose fields are declared once, by name and kind.

A compiled kernel that reads many constants takes them as one record (a numba structref)
instead of a long row of positional arguments. :class:`Record` holds the one declaration of
a record's fields (name → kind); the structref's attributes are defined from it, the
compiled constructor's parameters are checked against it when the module declaring the
record is imported, and :meth:`Record.make` takes the values **by name**, refusing a missing,
unknown or mistyped one with a :class:`ValueError` that names it. So a field renamed,
reordered or fed the wrong array fails loudly where it is built, not as a silently wrong
number in a kernel.

Kinds: ``"f8"``, ``"i8"``, ``"b1"`` (a float, integer or boolean scalar), the same with
``[:]``, ``[:, :]`` or ``[:, :, :]`` for a C-contiguous float64 / int64 / bool array of that
many dimensions, or another :class:`Record` (a value made by its :meth:`~Record.make`).

The constructor is written out as an ``njit(cache=True)`` function in the declaring module,
so a new process loads it from numba's cache instead of compiling the proxy's own
constructor (compiled anew in every process) on its first record.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np
from numba.core import types
from numba.experimental import structref

_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64), "b1": np.dtype(np.bool_)}
_SCALARS = {"f8": (float, np.float64), "i8": (int, np.int64), "b1": (bool, np.bool_)}
_DIMS = {"": 0, "[:]": 1, "[:, :]": 2, "[:, :, :]": 3}


def _parse(kind: str) -> tuple[str, int]:
    base, dims = kind[:2], kind[2:]
    if base not in _DTYPES or dims not in _DIMS:
        raise ValueError(f"kind: unknown {kind!r} (e.g. 'f8', 'i8[:]', 'b1[:, :]')")
    return base, _DIMS[dims]


class RecordType(types.StructRef):
    """Numba type of every :class:`Record`'s structref (its fields' types, literals widened)."""

    def preprocess_fields(self, fields):  # noqa: ANN001, ANN201 (numba's hook)
        return tuple((name, types.unliteral(t)) for name, t in fields)


class Record:
    """The declaration of a compiled record (module docstring).

    Args:
        name: What the record is, for messages.
        fields: Field name → kind, in the order of the constructor's parameters.
        proxy: The :class:`numba.experimental.structref.StructRefProxy` subclass whose
            instances are the records (attributes defined here from ``fields``).
        type_class: Its numba type class (a :class:`RecordType` subclass registered with
            ``@structref.register``).
        constructor: ``njit(cache=True)`` function of exactly the fields, in order, returning
            ``proxy(*fields)``.

    Raises:
        TypeError: where the constructor's parameters are not the fields in order.
    """

    def __init__(self, name: str, fields: dict[str, str | Record], proxy: type,
                 type_class: type, constructor: Callable[..., Any]) -> None:
        self.name = name
        self.fields = dict(fields)
        self._checks = {f: k if isinstance(k, Record) else _parse(k)
                        for f, k in self.fields.items()}
        params = tuple(inspect.signature(getattr(constructor, "py_func", constructor))
                       .parameters)
        if params != tuple(self.fields):
            raise TypeError(f"{name}: the constructor's parameters {params} are not the "
                            f"declared fields {tuple(self.fields)}")
        self.proxy = proxy
        self._constructor = constructor
        structref.define_proxy(proxy, type_class, list(self.fields))

    def make(self, **values: Any) -> Any:
        """The record of these field values (by name; arrays shared, not copied).

        Raises:
            ValueError: naming a missing, unknown or mistyped field.
        """
        if values.keys() != self.fields.keys():
            missing = [f for f in self.fields if f not in values]
            unknown = [f for f in values if f not in self.fields]
            raise ValueError(f"{self.name}: missing fields {missing}, unknown fields {unknown}")
        for f, check in self._checks.items():
            v = values[f]
            if isinstance(check, Record):
                if not isinstance(v, check.proxy):
                    raise ValueError(f"{f}: expected a {check.name} record, got "
                                     f"{type(v).__name__}")
                continue
            base, ndim = check
            if ndim == 0:
                ok = isinstance(v, _SCALARS[base]) and (base == "b1" or not isinstance(
                    v, (bool, np.bool_)))
            else:
                ok = (type(v) is np.ndarray and v.dtype == _DTYPES[base] and v.ndim == ndim
                      and v.flags.c_contiguous)
            if not ok:
                got = (f"{v.dtype} array of {v.ndim} dimensions" if isinstance(v, np.ndarray)
                       else type(v).__name__)
                raise ValueError(f"{f}: expected {self.fields[f]} of {self.name}, got {got}")
        return self._constructor(*(values[f] for f in self.fields))
