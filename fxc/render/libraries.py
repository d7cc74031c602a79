"""The shared libraries a render worker has mapped: what draws its frames besides fxc's
own code (Mesa's driver, LLVM, the GL and Vulkan loaders, numpy's and the texture
decoder's native parts). A preview batch records them and keys its earlier images on
them (`fxc.preview_reuse`)."""

from __future__ import annotations

import os


def mapped_libraries() -> list[str]:
    """This process's mapped shared libraries, sorted; empty where there is no /proc."""
    found: set[str] = set()
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="surrogateescape") as f:
            for line in f:
                fields = line.split(None, 5)
                path = fields[5].strip() if len(fields) == 6 else ""
                if path.startswith("/") and ".so" in os.path.basename(path):
                    found.add(path)
    except OSError:
        return []
    return sorted(found)
