"""Counter-based random numbers: Philox4x32-10, a pure function of (key, counter).

Every random number in the project is a function of (root seed, run index,
stream, tick), never of how many numbers were drawn before it. A run is
then bit-identical alone, in any chunk, on any worker, skipped ticks and
faults included, with no generator state to carry or to ship to a cluster.

Philox4x32 with 10 rounds is the counter-based generator of Salmon, Moraes,
Dror and Shaw, "Parallel random numbers: as easy as 1, 2, 3" (SC'11); it
passes TestU01's BigCrush. The tests check it against the Random123
known-answer vectors.

Word layout used here: key = (seed low 32 bits, seed high 32 bits); counter =
(tick low, tick high, stream, run). Streams 0-2 are the accelerometer
channels, :data:`STREAM_TIMING` the sample-time jitter, and
:data:`STREAM_DISPERSION` + j the campaign dispersion j.

The same source runs interpreted and under ``numba.njit``: every value is a
non-negative integer below 2^32, every product is masked to 32 bits at once
and only non-negative values are shifted, so Python's exact integers and
numba's wrapping int64 agree bit for bit (a wrapped int64 product keeps the
low 64 bits of the exact one; ``& 0xFFFFFFFF`` after ``>> 32`` discards the
sign extension).
"""

from __future__ import annotations

import math

_M32 = 0xFFFFFFFF
_MUL0 = 0xD2511F53
_MUL1 = 0xCD9E8D57
_WEYL0 = 0x9E3779B9
_WEYL1 = 0xBB67AE85
_TWO_PI = 2.0 * math.pi
_INV_2_53 = 1.0 / 9007199254740992.0

#: Stream id of the sample-time jitter draws.
STREAM_TIMING = 1000
#: First stream id of the campaign dispersions (dispersion j uses this + j).
STREAM_DISPERSION = 2000


def philox4x32(c0: int, c1: int, c2: int, c3: int, k0: int, k1: int
               ) -> tuple[int, int, int, int]:
    """Philox4x32-10 of one counter block (all words unsigned 32-bit integers).

    Parameters
    ----------
    c0, c1, c2, c3 : int
        Counter words.
    k0, k1 : int
        Key words.

    Returns
    -------
    tuple of int
        Four output words.
    """
    for _ in range(10):
        p0 = _MUL0 * c0
        p1 = _MUL1 * c2
        hi0 = (p0 >> 32) & _M32
        lo0 = p0 & _M32
        hi1 = (p1 >> 32) & _M32
        lo1 = p1 & _M32
        c0 = hi1 ^ c1 ^ k0
        c1 = lo1
        c2 = hi0 ^ c3 ^ k1
        c3 = lo0
        k0 = (k0 + _WEYL0) & _M32
        k1 = (k1 + _WEYL1) & _M32
    return c0, c1, c2, c3


def uniform_pair(seed: int, run: int, stream: int, counter: int) -> tuple[float, float]:
    """Two independent uniforms in (0, 1) for (seed, run, stream, counter).

    Each has 53 random bits and is offset by half an ulp, so neither is 0 or 1
    (``log`` of it is finite).

    Parameters
    ----------
    seed : int
        Root seed, 0 <= seed < 2^64.
    run : int
        Run index, 0 <= run < 2^32.
    stream : int
        Stream id, 0 <= stream < 2^32.
    counter : int
        Tick (or draw index), 0 <= counter < 2^64.
    """
    w0, w1, w2, w3 = philox4x32(counter & _M32, (counter >> 32) & _M32, stream & _M32,
                                run & _M32, seed & _M32, (seed >> 32) & _M32)
    # 27 + 26 bits per double, as in NumPy's random_standard_uniform from 32-bit words
    a = ((w0 >> 5) * 67108864 + (w1 >> 6) + 0.5) * _INV_2_53
    b = ((w2 >> 5) * 67108864 + (w3 >> 6) + 0.5) * _INV_2_53
    return a, b


def uniform(seed: int, run: int, stream: int, counter: int) -> float:
    """One uniform in (0, 1) (the first of :func:`uniform_pair`)."""
    return uniform_pair(seed, run, stream, counter)[0]


def normal(seed: int, run: int, stream: int, counter: int) -> float:
    """A standard normal variate: Box-Muller on :func:`uniform_pair` (cosine branch).

    Box, G. E. P. and Muller, M. E. (1958), Ann. Math. Statist. 29, 610.
    """
    u1, u2 = uniform_pair(seed, run, stream, counter)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)
