"""Content digests for change detection: what a build state records of each file a
document was made from (`fxc.build.fingerprint`), and what the next build compares.

xxHash's XXH3-128 (the `xxhash` package), not SHA-256: these digests only tell whether
bytes changed since the last build, with no adversary in the loop (a build trusts its
inputs; the cache, which other processes write, keeps SHA-256). Every document a build
reads is hashed whole, so the hash is on every cold build's path: the 35 MB of the
conformance suite's 430 documents take 19 ms with hashlib's SHA-256 here (SHA-NI) and
1.3 ms with XXH3. 128 bits make an accidental collision between two versions of a file
as unlikely as SHA-256 does for this use.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

import xxhash

NAME = "xxh3_128"  # the state's key for it


def of_bytes(data: bytes) -> str:
    return xxhash.xxh3_128_hexdigest(data)


def of_parts(parts: Iterable[bytes]) -> str:
    """The digest of the parts' bytes one after the other."""
    h = xxhash.xxh3_128()
    for part in parts:
        h.update(part)
    return h.hexdigest()


def of_file(path: str | os.PathLike) -> str:
    """The digest of a file's bytes, read a megabyte at a time (an image, a large one)."""
    h = xxhash.xxh3_128()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
