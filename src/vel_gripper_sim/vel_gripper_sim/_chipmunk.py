"""The one module that touches pymunk's private Chipmunk API.

``pymunk.Space.step`` does Python bookkeeping around ``cpSpaceStep`` on every
call, and the ``Body`` properties build a ``Vec2d`` per read; both dominate the
cost of a small chain. The world therefore steps and reads through here, using
``pymunk._chipmunk_cffi.lib``, ``Space._space`` and ``Body._body``. These are
not public: ``requirements.txt`` pins pymunk, and
``tests/unit/test_sim_chipmunk.py`` checks that :func:`step_many` and
:func:`read_bodies` give exactly what ``Space.step`` and the public properties
give. Upgrade pymunk only with that test green.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymunk
from pymunk._chipmunk_cffi import lib as _cp

_GET_POS, _GET_VEL = _cp.cpBodyGetPosition, _cp.cpBodyGetVelocity
_GET_ANGLE, _GET_W = _cp.cpBodyGetAngle, _cp.cpBodyGetAngularVelocity


def step_many(space: pymunk.Space, h: float, n: int) -> None:
    """``n`` steps of ``h`` seconds: one ``Space.step``, then ``n - 1`` straight in Chipmunk.

    ``Space.step`` does its bookkeeping (pending adds and removes, mass checks,
    post-step callbacks) around ``cpSpaceStep``. The caller guarantees that
    nothing is added or removed and no post-step callback is registered during
    the ``n`` steps, so after one full step the rest skip it.
    """
    if n <= 0:
        return
    space.step(h)
    cp_step, ptr = _cp.cpSpaceStep, space._space
    for _ in range(n - 1):
        cp_step(ptr, h)


def step_raw(space: pymunk.Space, h: float, n: int) -> None:
    """``n`` bare ``cpSpaceStep`` calls with no bookkeeping at all: the C floor for benchmarks."""
    cp_step, ptr = _cp.cpSpaceStep, space._space
    for _ in range(n):
        cp_step(ptr, h)


def read_bodies(bodies: Sequence[pymunk.Body]) -> np.ndarray:
    """Rows (x, y, angle, vx, vy, w) read straight from Chipmunk (3x faster than the
    pymunk properties, which build a Vec2d per read)."""
    rows = []
    for b in bodies:
        p = b._body
        q, v = _GET_POS(p), _GET_VEL(p)
        rows.append((q.x, q.y, _GET_ANGLE(p), v.x, v.y, _GET_W(p)))
    return np.array(rows)
