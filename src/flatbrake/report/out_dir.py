"""Write a command's output folder in one go: complete files or none, and only this run's files.

The rule for an ``--out`` folder (README, "Output folders"):

* every entry is first written into a temporary folder next to the target; a target that
  does not exist yet is that folder renamed (one atomic step);
* into an existing target, each entry this run produces replaces the old one atomically
  (a file by :func:`os.replace`, a folder by two renames);
* an entry flatbrake writes into such a folder (``known``) that this run does not produce
  (``plots.png`` of an earlier run when this one has none) is removed;
* anything else in the folder is left alone: flatbrake never deletes a file it does not write;
* on any error the temporary folder is removed and the target is unchanged.

Folders are made with :func:`os.mkdir`, so they follow the umask like ``mkdir`` does (0755
under the usual umask 022; :func:`tempfile.mkdtemp` would give 0700); the files are
written by ordinary ``open`` and follow it too (0644).
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Callable, Collection
from pathlib import Path

__all__ = ["write_folder"]


def _temp_dir(parent: Path, name: str) -> Path:
    for _ in range(100):
        path = parent / f".{name}.tmp-{secrets.token_hex(4)}"
        try:
            os.mkdir(path)  # mode 0o777 minus the umask, as mkdir(1)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free temporary name for {parent / name}")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def write_folder(out_dir: str | Path, write: Callable[[Path], Collection[str]],
                 known: Collection[str]) -> Path:
    """Write an output folder by the rule of this module.

    Parameters
    ----------
    out_dir : str or Path
        The target folder (created with its parents if missing).
    write : callable
        ``write(folder)`` writes the entries into the (empty) folder and returns their names.
    known : collection of str
        Every top-level entry this kind of output can hold; the ones ``write`` did not
        produce are removed from an existing target.

    Returns
    -------
    Path
        The absolute target.

    Raises
    ------
    NotADirectoryError
        If ``out_dir`` exists and is not a folder.
    """
    out = Path(out_dir).expanduser().absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"--out {out} exists and is not a directory")
    tmp = _temp_dir(out.parent, out.name)
    try:
        names = list(write(tmp))
        if not out.exists():
            os.rename(tmp, out)
            return out
        for name in names:
            src, dst = tmp / name, out / name
            if src.is_dir():
                if dst.exists() or dst.is_symlink():
                    os.rename(dst, tmp / f".old-{name}")
                os.rename(src, dst)
            else:
                os.replace(src, dst)
        for name in sorted(set(known) - set(names)):
            _remove(out / name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out
