"""``np.random.default_rng((seed, tick))``, the same generator, for a fraction of the cost.

Why: the motion capture draws its noise from a generator made anew every sample from
(seed, tick), so a seed reproduces a run and no Context shares random state. ``default_rng``
spends most of its ~10 µs (and several times that inside the running hand-over: 3 % of the whole
run) hashing the two integers through a ``SeedSequence`` in Python-level code.

:class:`TickGenerator` keeps one ``Generator`` on a ``PCG64`` and, per tick, sets the bit
generator's whole state to exactly what ``default_rng((seed, tick))`` would start from: the
``SeedSequence`` hash of the entropy words (numpy's algorithm, compiled here), then PCG64's
seeding steps on 128-bit integers. Nothing else carries over between ticks (the bit generator's
buffered 32-bit word is cleared too), so every draw equals the fresh generator's bit for bit; the
tests check that against numpy on many (seed, tick) pairs and every draw the sensors make.

Constants and steps from numpy's ``SeedSequence`` (``numpy/random/bit_generator.pyx``, after
M. E. O'Neill's seed_seq) and PCG64's seeding (``pcg64.h``, ``pcg_setseq_128_srandom_r``).

The hash is a kernel in :mod:`handover_drake.kernel_mode`'s pattern (``HANDOVER_DRAKE_KERNELS=reference``
runs it uncompiled, on Python ints: the same words).
"""

from __future__ import annotations

import numpy as np

from handover_drake.kernel_mode import kernel

_POOL_SIZE = 4
_INIT_A, _MULT_A = 0x43B0D7E5, 0x931E8875
_INIT_B, _MULT_B = 0x8B51F9DD, 0x58F38DED
_MIX_MULT_L, _MIX_MULT_R = 0xCA01F9DD, 0x4973F715
_MASK32 = 0xFFFFFFFF
_MASK128 = (1 << 128) - 1
_PCG_MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341


@kernel
def seed_sequence_words(entropy, out):  # pragma: no cover (compiled)
    """``SeedSequence(entropy).generate_state(len(out))`` for uint32 words ``entropy`` (at most
    the pool size of four words), into ``out`` (int64 holding uint32 values). Integer arithmetic
    modulo 2^32, carried in int64 and masked after every product."""
    # Every value read from an array goes through int(): compiled, an int64 whose products wrap
    # modulo 2^64; uncompiled (the reference mode), a Python int, exact.  Both agree modulo 2^32,
    # all the masks keep (a numpy int64 scalar would warn of the overflow instead).
    mask = _MASK32
    pool = np.zeros(_POOL_SIZE, dtype=np.int64)
    hash_const = _INIT_A
    for i in range(_POOL_SIZE):
        value = int(entropy[i]) if i < entropy.shape[0] else 0
        value ^= hash_const  # hashmix
        hash_const = (hash_const * _MULT_A) & mask
        value = (value * hash_const) & mask
        value ^= value >> 16
        pool[i] = value
    for i_src in range(_POOL_SIZE):
        for i_dst in range(_POOL_SIZE):
            if i_src != i_dst:
                value = int(pool[i_src]) ^ hash_const  # hashmix(pool[i_src])
                hash_const = (hash_const * _MULT_A) & mask
                value = (value * hash_const) & mask
                value ^= value >> 16
                mixed = ((_MIX_MULT_L * int(pool[i_dst])) - (_MIX_MULT_R * value)) & mask  # mix
                mixed ^= mixed >> 16
                pool[i_dst] = mixed
    hash_const = _INIT_B
    for i in range(out.shape[0]):
        value = int(pool[i % _POOL_SIZE]) ^ hash_const
        hash_const = (hash_const * _MULT_B) & mask
        value = (value * hash_const) & mask
        value ^= value >> 16
        out[i] = value


def _entropy_words(seed: int, tick: int) -> list:
    """numpy's coercion of the entropy (seed, tick) to uint32 words: each integer's little-endian
    32-bit words (a zero gives one word)."""
    words = []
    for n in (seed, tick):
        if n < 0:
            raise ValueError(f"TickGenerator: seed and tick must be >= 0, got {n}")
        words.append(n & _MASK32)
        n >>= 32
        while n:
            words.append(n & _MASK32)
            n >>= 32
    return words


class TickGenerator:
    """One ``np.random.Generator`` whose state is reset to ``default_rng((seed, tick))``'s at each
    :meth:`at` (module docstring). Seeds and ticks below 2^32 take the compiled hash; larger ones
    fall back to numpy's own ``SeedSequence`` (the same result, at numpy's speed)."""

    def __init__(self):
        self._bit_generator = np.random.PCG64(0)
        self.generator = np.random.Generator(self._bit_generator)
        self._entropy = np.zeros(2, dtype=np.int64)
        self._words = np.zeros(8, dtype=np.int64)

    def at(self, seed: int, tick: int) -> np.random.Generator:
        """The generator, in the state ``np.random.default_rng((seed, tick))`` starts in."""
        if 0 <= seed <= _MASK32 and 0 <= tick <= _MASK32:
            entropy = self._entropy
            entropy[0], entropy[1] = seed, tick
            seed_sequence_words(entropy, self._words)
            w = self._words.tolist()
        else:
            words = _entropy_words(seed, tick)
            if len(words) > _POOL_SIZE:
                return np.random.default_rng((seed, tick))
            w = np.random.SeedSequence((seed, tick)).generate_state(8, np.uint32).tolist()
        # generate_state(4, uint64) is these eight words read as little-endian pairs; PCG64 takes
        # the first two as its 128-bit initial state and the last two as its stream.
        initstate = (((w[1] << 32) | w[0]) << 64) | ((w[3] << 32) | w[2])
        initseq = (((w[5] << 32) | w[4]) << 64) | ((w[7] << 32) | w[6])
        inc = ((initseq << 1) | 1) & _MASK128
        state = inc  # 0 * multiplier + inc: the first step from a zero state
        state = (state + initstate) & _MASK128
        state = (state * _PCG_MULTIPLIER + inc) & _MASK128
        self._bit_generator.state = {"bit_generator": "PCG64", "state": {"state": state, "inc": inc},
                                     "has_uint32": 0, "uinteger": 0}
        return self.generator
