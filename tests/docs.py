"""Tiny COLLADA documents for unit tests, written where the test asks."""

from __future__ import annotations

from pathlib import Path

NS = {
    "1.4.1": "http://www.collada.org/2005/11/COLLADASchema",
    "1.5.0": "http://www.collada.org/2008/03/COLLADASchema",
}


def collada(body: str, version: str = "1.4.1") -> str:
    return (f'<?xml version="1.0" encoding="utf-8"?>\n'
            f'<COLLADA xmlns="{NS[version]}" version="{version}">\n'
            f"<asset><created>2026-01-01T00:00:00</created>"
            f"<modified>2026-01-01T00:00:00</modified></asset>\n{body}\n</COLLADA>\n")


def write(tmp: Path, body: str, version: str = "1.4.1", name: str = "doc.dae") -> Path:
    path = tmp / name
    path.write_text(collada(body, version), encoding="utf-8")
    return path
