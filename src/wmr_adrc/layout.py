"""Named layouts of the packed arrays the compiled kernels take: one declaration each.

A layout is declared once, as a list of field names, and read by name everywhere
(``rec[k, REC.omega_r]``, ``cp[CP.T]``): :func:`layout` turns the names into a frozen
named tuple of their indices. numba freezes a global tuple into a compile-time constant,
so ``REC.omega_r`` compiles to the literal index (checked: the LLVM of a store through a
layout field is a store at a constant offset, exactly as with a module-level int) and a
named layout costs nothing against literal numbers, unlike a numpy structured dtype
(1.0 us against 0.7 us a call, issue 9). ``len(L)`` is the array size, ``L._fields``
the names in order (e.g. the columns of a record table).

Bottom layer: imports nothing of the package.
"""

from __future__ import annotations

from collections import namedtuple


def layout(name: str, fields: str) -> tuple:
    """A layout: the named tuple ``(0, 1, ..., n-1)`` whose field names are ``fields``.

    Parameters
    ----------
    name : str
        Type name (shows in reprs and numba's typing errors).
    fields : str
        The field names, whitespace-separated, in array order (``#`` starts a comment to
        the end of its line, so a declaration can say what each field holds).

    Examples
    --------
    >>> P = layout("P", "dt n_sub  # plant steps per sample")
    >>> P.n_sub, len(P), P._fields
    (1, 2, ('dt', 'n_sub'))
    """
    names = [w for line in fields.splitlines() for w in line.split("#", 1)[0].split()]
    if len(set(names)) != len(names):
        raise ValueError(f"layout {name}: duplicate field names in {names}")
    return namedtuple(name, names)(*range(len(names)))


__all__ = ["layout"]
