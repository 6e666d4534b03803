"""TickGenerator against numpy's default_rng((seed, tick)): the same draws, bit for bit."""

import numpy as np
import pytest

from handover_drake.sensing.tick_generator import TickGenerator, seed_sequence_words

DRAWS = [("random", ()), ("standard_normal", ((2, 3),)), ("integers", (2, 9)), ("standard_normal", (3,)),
         ("integers", (2,)), ("random", (5,)), ("integers", (0, 2**40))]
"""Every kind of draw the sensors make (and a 32-bit buffered one: integers below 2^32)."""


def _pairs():
    rng = np.random.default_rng(2026)
    pairs = [(0, 0), (0, 1), (1, 0), (7, 123456), (2**32 - 1, 2**32 - 1), (2**32, 5), (3, 2**40),
             (2**64 + 3, 1), (12345678901234567890, 3)]
    return pairs + [tuple(map(int, p)) for p in rng.integers(0, 2**32, (500, 2))]


def test_every_draw_equals_a_fresh_default_rng():
    """Reusing one generator across ticks leaves nothing behind: after each reset every draw
    equals that of a fresh default_rng((seed, tick)), for small, 32-bit-edge and big seeds and
    ticks (the big ones through numpy's own SeedSequence)."""
    generator = TickGenerator()
    for seed, tick in _pairs():
        fresh, reused = np.random.default_rng((seed, tick)), generator.at(seed, tick)
        for name, args in DRAWS:
            np.testing.assert_array_equal(getattr(reused, name)(*args), getattr(fresh, name)(*args),
                                          err_msg=f"{name} at {(seed, tick)}")


def test_compiled_hash_equals_seed_sequence():
    """The compiled SeedSequence hash equals numpy's generate_state word for word, also for
    fewer and more words than PCG64 asks for."""
    words = np.zeros(12, dtype=np.int64)
    for seed, tick in _pairs()[:100]:
        if seed > 2**32 - 1 or tick > 2**32 - 1:
            continue
        seed_sequence_words(np.array([seed, tick], dtype=np.int64), words)
        np.testing.assert_array_equal(words, np.random.SeedSequence((seed, tick)).generate_state(12))


def test_negative_entropy_is_refused():
    with pytest.raises(ValueError, match=">= 0"):
        TickGenerator().at(-1, 0)
