"""Shards: a deterministic K-th of N of a cohort, by student key (no ROS).

A student is in shard K of N when the sha256 of their key, read as a number, is K - 1 modulo N:
the same key is in the same shard on every machine and in every run, whatever else is in the
cohort folder, and the shards of 1..N are disjoint and cover the cohort.
"""
from __future__ import annotations

import hashlib
import re
from typing import Iterable, List, Tuple

__all__ = ["parse_shard", "shard_of", "in_shard", "select"]


def parse_shard(text: str) -> Tuple[int, int]:
    """(K, N) of 'K/N' with 1 <= K <= N; ValueError otherwise."""
    m = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", str(text))
    if not m:
        raise ValueError("--shard %r: expected K/N, like 1/4" % (text,))
    k, n = int(m.group(1)), int(m.group(2))
    if n < 1 or not 1 <= k <= n:
        raise ValueError("--shard %s: K must be from 1 to N (N >= 1), got K = %d, N = %d" % (text, k, n))
    return k, n


def shard_of(key: str, n: int) -> int:
    """The shard (1..n) of a student key."""
    return int(hashlib.sha256(key.encode("utf-8")).hexdigest(), 16) % n + 1


def in_shard(key: str, k: int, n: int) -> bool:
    return shard_of(key, n) == k


def select(items: Iterable, k: int, n: int, key=lambda s: s.key) -> List:
    """The items of shard k of n, in their order."""
    return [s for s in items if in_shard(key(s), k, n)]
