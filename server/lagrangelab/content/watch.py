"""Which lessons and systems of a course changed: polling file stamps, for the edit loop.

``lagrangelab serve --reload-content`` streams these changes to the open pages
(``GET /api/dev/content-events``), which reload themselves when their own lesson or system
file is saved. Polling the modification times and sizes of the course's few dozen files is
cheap and works on every filesystem (network shares, containers) where inotify may not.

>>> import tempfile, pathlib
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> watch = ContentWatch(root)
>>> _ = (root / "01-a.md").write_text("---\\nslug: a\\n---\\n")
>>> sorted(watch.poll())
['01-a.md']
>>> watch.poll()
[]
"""

from __future__ import annotations

import os
from pathlib import Path

from ..systems.yaml_loader import relative

__all__ = ["ContentWatch"]

PATTERNS = ("*.md", "*.yaml", "*.yml")


class ContentWatch:
    """Remembers the (mtime, size) of every lesson and YAML file under ``root``;
    :meth:`poll` returns the files (relative to ``root``) added, changed or removed
    since the last poll."""

    def __init__(self, root: Path | str):
        self.root = Path(root)
        self._stamps = self._scan()

    def _scan(self) -> dict[str, tuple[int, int]]:
        base = self.root.parent if self.root.is_file() else self.root
        out: dict[str, tuple[int, int]] = {}
        if not base.is_dir():
            return out
        for pattern in PATTERNS:
            for f in base.rglob(pattern):
                try:
                    st = os.stat(f)
                except OSError:  # removed while we looked
                    continue
                out[relative(f, self.root)] = (st.st_mtime_ns, st.st_size)
        return out

    def poll(self) -> list[str]:
        now = self._scan()
        changed = sorted(
            {k for k in now if self._stamps.get(k) != now[k]} | (self._stamps.keys() - now.keys())
        )
        self._stamps = now
        return changed
