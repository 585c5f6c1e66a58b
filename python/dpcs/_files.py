"""Files written finished or not at all: beside the target under a temporary name, then renamed
(the tables of :mod:`dpcs.study` and :mod:`dpcs.series`)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, Callable


def _finished_file(path: Path, write: Callable[[Any], None], *, text: bool) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "w" if text else "wb", **({"newline": ""} if text else {})) as f:
            write(f)
        # mkstemp makes the file private (0600); a table is an ordinary output file.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
