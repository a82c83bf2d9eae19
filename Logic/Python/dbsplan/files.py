# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Atomic file writes: every file the package writes appears complete or not at all.

    with atomic(path) as temporary:
        writer.SetFileName(str(temporary))
        ...                      # raise to give up: the temporary file is removed

The content goes to a hidden temporary name next to the final one (same
folder, so the rename cannot cross file systems) and is renamed onto it when
the block ends without an exception. vtkDBSImageWriter does the same in C++
for the image outputs.
"""
import os
from contextlib import contextmanager
from pathlib import Path


def temporary_path(final) -> Path:
    """The hidden temporary name next to `final` (same folder, same suffix)."""
    final = Path(final)
    return final.with_name(f".tmp-{os.getpid()}-{final.name}")


@contextmanager
def atomic(path):
    """Yields the temporary path to write; renames it onto `path` when the
    block succeeds, removes it when the block raises."""
    temporary = temporary_path(path)
    try:
        yield temporary
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    os.replace(temporary, path)


def write_text(text: str, path) -> Path:
    """Writes `text` (UTF-8) to `path` atomically."""
    path = Path(path)
    with atomic(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return path
