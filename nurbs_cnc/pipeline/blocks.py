"""Sample blocks aligned on k.

Vectorized stages evaluate whole blocks k = b*BLOCK .. (b+1)*BLOCK - 1. numpy's SIMD kernels of
sin, cos, arctan2 can round the last bit differently in a vector body and its scalar tail, so a
value must never depend on how long the array around it was: every stage evaluates the same
aligned blocks whoever asks (the offline chain or a node running ahead by a window).
"""
from __future__ import annotations

BLOCK = 100


def block_count(n_samples: int, block: int = BLOCK) -> int:
    """Number of blocks covering samples 0..n_samples-1."""
    return -(-int(n_samples) // block)


def block_span(b: int, n_samples: int, block: int = BLOCK) -> tuple[int, int]:
    """[k0, k1) of block ``b`` (the last block may be short)."""
    k0 = b * block
    if not 0 <= k0 < n_samples:
        raise IndexError(f"block {b} is outside the run's {block_count(n_samples, block)} blocks")
    return k0, min(k0 + block, n_samples)
