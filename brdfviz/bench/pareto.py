"""Pareto fronts of (time, error) points, both to be minimized, and where a default sits.

A point is on the front when no other point is at least as fast and at least as accurate and
strictly better in one of the two (Pareto optimality; Deb 2001, Sec. 2.4). Errors below a
study's ``floor`` (the accuracy of its reference) cannot be told apart, so they are raised to
the floor before comparing. A point is *off* the front when another point beats it by a
margin: at least ``time_margin`` times faster, or ``error_margin`` times more accurate in
some error, while no worse in the others — where "no worse in time" allows the other point
to be up to ``time_tolerance`` slower, since timings on a shared machine scatter by some
percent and a setting four times more accurate at the same cost beats a default whatever the
noise says. A point on neither is *near* the front: what dominates it gains too little to be
worth a change.

References
----------
Deb, K. (2001). Multi-Objective Optimization Using Evolutionary Algorithms. Wiley, Sec. 2.4
(dominance and Pareto-optimal sets).

Examples
--------
>>> front = pareto_front([1.0, 2.0, 3.0, 2.5], [1e-2, 1e-4, 1e-6, 1e-3])
>>> front.tolist()
[True, True, True, False]
>>> dominated_by(3, [1.0, 2.0, 3.0, 2.5], [1e-2, 1e-4, 1e-6, 1e-3])
[1]
>>> position(3, [1.0, 2.0, 3.0, 2.5], [1e-2, 1e-4, 1e-6, 1e-3])
'off'
"""

import numpy as np

from ..errors import ParameterError

__all__ = ["pareto_front", "dominated_by", "position", "TIME_MARGIN", "ERROR_MARGIN",
           "TIME_TOLERANCE"]

TIME_MARGIN = 1.25      #: a dominating point must be this many times faster ...
ERROR_MARGIN = 2.0      #: ... or this many times more accurate for a point to be "off"
TIME_TOLERANCE = 0.1    #: ... and may then be up to 10 % slower (timing noise)


def _points(times, errors, floor):
    """(times (N,), errors (N, k)): several errors per point are several objectives."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    e = np.asarray(errors, dtype=np.float64)
    e = e.reshape(-1, 1) if e.ndim <= 1 else e
    if e.shape[0] != t.size:
        raise ParameterError(f"times ({t.size}) and errors ({e.shape[0]}) must have the same "
                             f"length")
    if not (np.isfinite(t).all() and np.isfinite(e).all()) or (t < 0).any() or (e < 0).any():
        raise ParameterError("times and errors must be finite and non-negative")
    return t, np.maximum(e, np.asarray(floor, dtype=np.float64))


def _dominates(t, e, j, i):
    """Whether point j dominates point i (no worse in every objective, better in one)."""
    return bool(t[j] <= t[i] and np.all(e[j] <= e[i]) and (t[j] < t[i] or np.any(e[j] < e[i])))


def pareto_front(times, errors, floor=0.0):
    """Mask of the points no other point dominates (both coordinates minimized).

    Parameters
    ----------
    times : array_like, shape (N,)
    errors : array_like, shape (N,) or (N, k)
        Finite, non-negative; k errors per point are k objectives besides the time.
    floor : float or array_like of shape (k,), optional
        Errors below it count as equal to it (the reference's own accuracy).

    Returns
    -------
    numpy.ndarray of bool, shape (N,)

    Examples
    --------
    Two points of equal error below the floor: only the faster is on the front.

    >>> pareto_front([1.0, 2.0], [1e-16, 1e-17], floor=1e-15).tolist()
    [True, False]

    A second error keeps the slower point: it is better there.

    >>> pareto_front([1.0, 2.0], [[1e-3, 0.5], [1e-3, 0.1]]).tolist()
    [True, True]
    """
    t, e = _points(times, errors, floor)
    return np.array([not any(_dominates(t, e, j, i) for j in range(t.size) if j != i)
                     for i in range(t.size)], dtype=bool)


def dominated_by(i, times, errors, floor=0.0, time_margin=TIME_MARGIN,
                 error_margin=ERROR_MARGIN, time_tolerance=TIME_TOLERANCE):
    """Indices of the points that beat point ``i`` by a margin (see the module docstring):
    no worse in every error, at most ``time_tolerance`` slower, and at least ``time_margin``
    times faster or ``error_margin`` times more accurate in some error.

    Parameters
    ----------
    i : int
    times, errors, floor
        As :func:`pareto_front`.
    time_margin, error_margin : float, optional
        >= 1.
    time_tolerance : float, optional
        >= 0.

    Returns
    -------
    list of int

    Examples
    --------
    5 % slower but 4 times more accurate beats a point; 5 % slower and 1.5 times does not.

    >>> dominated_by(0, [1.0, 1.05], [4e-3, 1e-3]), dominated_by(0, [1.0, 1.05], [1.5e-3, 1e-3])
    ([1], [])

    Two exact settings (error 0) 5 % apart in time: neither beats the other by a margin.

    >>> dominated_by(0, [1.0, 1.05], [0.0, 0.0]), dominated_by(1, [1.0, 1.05], [0.0, 0.0])
    ([], [])
    """
    t, e = _points(times, errors, floor)
    out = []
    for j in range(t.size):
        if j == i or not np.all(e[j] <= e[i]) or t[j] > t[i] * (1 + time_tolerance):
            continue
        # "more accurate" must be strictly so: at equal errors (two exact settings, errors
        # 0, or both at the floor) e_j * margin <= e_i holds trivially
        if t[j] * time_margin <= t[i] or np.any((e[j] * error_margin <= e[i]) & (e[j] < e[i])):
            out.append(j)
    return out


def position(i, times, errors, floor=0.0, time_margin=TIME_MARGIN, error_margin=ERROR_MARGIN,
             time_tolerance=TIME_TOLERANCE):
    """Where point ``i`` sits: ``"off"`` the front when another point beats it by a margin
    (:func:`dominated_by`), else ``"on"`` it (not dominated at all) or ``"near"`` it.

    Examples
    --------
    >>> position(1, [1.0, 1.1], [1e-3, 1e-3])      # 10 % slower at the same error
    'near'
    >>> position(1, [1.0, 2.0], [1e-3, 1e-3])
    'off'
    """
    if dominated_by(i, times, errors, floor, time_margin, error_margin, time_tolerance):
        return "off"
    return "on" if pareto_front(times, errors, floor)[i] else "near"
