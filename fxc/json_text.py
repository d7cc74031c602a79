"""The JSON spellings fxc writes with sorted keys, each encoder made once.

Why one module: the manifest, its stream, the content ids, the cache's keys and entries,
the build's states and its index each need one of these spellings, and each had made its
own `json.JSONEncoder` with the same options (`json.dumps` with options makes a new encoder
at every call, a tenth of encoding a small value). One definition keeps the spellings
that must agree (an id is the hash of the very text the manifest writes) from drifting.
"""

from __future__ import annotations

import json

#: Sorted keys, compact separators, UTF-8 as is: how the manifest spells a value, and the
#: text a content id or a cache key is the hash of.
canonical = json.JSONEncoder(sort_keys=True, ensure_ascii=False, separators=(",", ":")).encode

#: The same with non-ASCII escaped: the cache's entries and the build's states, files read
#: back by fxc only (kept as they were written before this module).
compact_ascii = json.JSONEncoder(sort_keys=True, separators=(",", ":")).encode

#: Sorted keys with json's own separators (", ", ": "): the build index, a line per
#: document that a person or grep reads.
sorted_keys = json.JSONEncoder(sort_keys=True).encode
