"""The compile cache: shared libraries that only this user's own compile wrote.

A compiled library is loaded into the process (its constructors run), so the cache is a
place code comes from. Its trust rule:

- the directory (``$PLANNER_CACHE``, else ``~/.cache/planner``) is owned by the user and
  not writable by group or others (created ``0700``);
- a library is loaded only if it is a regular file (not a symlink) owned by the user, not
  writable by group or others, and its SHA-256 equals the digest this package recorded
  when it compiled it (``NAME.sha256`` beside it, under the same rule).

Anything else is refused with one line naming the file and what to do; nothing is
loaded. A library's digest is written before the library is renamed into place, under
a per-library lock, so a loader never sees a library without its digest.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import stat
import tempfile
from pathlib import Path

from planner.errors import CacheError

CACHE_ENV = "PLANNER_CACHE"
# part of every library's key: entries of an earlier layout (no digests) are never looked at
CACHE_FORMAT = "digest-1"
DIGEST_SUFFIX = ".sha256"
LOCK_SUFFIX = ".lock"
PRIVATE_DIR_MODE = 0o700
OTHERS_WRITE = stat.S_IWGRP | stat.S_IWOTH  # the bits the rule forbids
_CHUNK = 1 << 20  # bytes read at a time while hashing


def _label(path: Path) -> str:
    """How an error names the cache: by its variable only when the user set it."""
    if os.environ.get(CACHE_ENV):
        return f"{CACHE_ENV} {path}"
    return f"the compile cache {path} (set {CACHE_ENV} to use another directory)"


def cache_dir() -> Path:
    """The cache directory, created ``0700`` if missing; refused (:class:`CacheError`) unless
    it is a directory owned by the user and not writable by group or others."""
    root = os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "planner"
    path = Path(root)
    try:
        path.mkdir(mode=PRIVATE_DIR_MODE, parents=True, exist_ok=True)
        info = path.stat()
    except OSError as exc:
        raise CacheError(f"{_label(path)}: expected a writable directory ({exc.strerror or exc})") from None
    if info.st_uid != os.getuid():
        raise CacheError(f"{_label(path)}: owned by another user (uid {info.st_uid}); expected a directory of your own")
    if info.st_mode & OTHERS_WRITE:
        raise CacheError(
            f"{_label(path)}: writable by group or others (mode {stat.filemode(info.st_mode)}), so anyone could plant "
            f"code in it; expected a private directory (chmod go-w {path})"
        )
    return path


def _own_file(path: Path) -> bool:
    """True if ``path`` exists; CacheError unless it is a regular file of the user's that
    no one else may write."""
    try:
        info = path.lstat()
    except FileNotFoundError:
        return False
    if not stat.S_ISREG(info.st_mode):
        kind = "a symlink" if stat.S_ISLNK(info.st_mode) else "not a regular file"
        raise CacheError(f"{path}: the compile cache's entry is {kind}; expected a file this package wrote (remove it)")
    if info.st_uid != os.getuid() or info.st_mode & OTHERS_WRITE:
        raise CacheError(
            f"{path}: the compile cache's entry is owned by uid {info.st_uid} with mode "
            f"{stat.filemode(info.st_mode)}; expected a file of your own that no one else may write (remove it)"
        )
    return True


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def _digest_path(lib: Path) -> Path:
    return lib.with_name(lib.name + DIGEST_SUFFIX)


def trusted(lib: Path, *companions: Path) -> bool:
    """Whether ``lib`` (and its ``companions``, e.g. a name index) is in the cache.

    False when any is missing (to be compiled); True when all pass the trust rule and the
    library's bytes match its recorded digest; a :class:`CacheError` otherwise (a library
    this package did not write, or one changed since)."""
    if not _own_file(lib):
        return False
    present = [_own_file(p) for p in companions]
    digest = _digest_path(lib)
    if not _own_file(digest):
        raise CacheError(
            f"{lib}: the compile cache's library has no recorded digest, so this package did not compile it; "
            "refused unloaded (remove it to rebuild)"
        )
    if digest.read_text().strip() != file_digest(lib):
        raise CacheError(
            f"{lib}: the compile cache's library does not match the digest recorded when it was compiled; "
            "refused unloaded (remove it to rebuild)"
        )
    return all(present)


def write_private(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically, readable and writable by the user only."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)  # mode 0600
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def install(built: Path, lib: Path) -> None:
    """Move a freshly compiled library ``built`` into place as ``lib``, its digest recorded first."""
    os.chmod(built, stat.S_IMODE(built.stat().st_mode) & ~OTHERS_WRITE & 0o700)
    write_private(_digest_path(lib), file_digest(built) + "\n")
    os.replace(built, lib)


@contextlib.contextmanager
def lock(lib: Path):
    """Held while one process compiles ``lib``: another that needs the same library (the
    report's two workers, two solves of one robot) waits for it and loads it, instead of
    compiling it a second time on the same cores."""
    fd = os.open(lib.with_name(lib.name + LOCK_SUFFIX), os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock
