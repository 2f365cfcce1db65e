"""Atomic writes: a file appears whole or not at all, an output folder likewise.

A file is written to a temporary name in its own folder, flushed to disk and renamed over the
target (`os.replace`). An output folder is built in a temporary sibling folder and renamed into
place when complete; an earlier output folder of this tool at the same place is replaced, any
other existing folder is refused (so `--out .` cannot wipe a working directory). While a command
builds it, the folder is locked (`.<name>.lock` beside it, an advisory `flock` released when the
process ends): a second command writing to the same place stops at once with exit 2 instead of
replacing the first one's results.
"""

from __future__ import annotations

import errno
import fcntl
import os
import secrets
import shutil
import signal
import threading
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import IO

from .errors import InputError

#: the file that marks a folder as an output folder of codesign (safe to replace)
MARKER = ".codesign-output"
TEMP_TAG = ".tmp-"
LOCK_SUFFIX = ".lock"
#: the longest file name most file systems take (bytes)
NAME_MAX = 255
#: room left in a name for the temporary and lock decorations
_DECORATION = len(f"..{TEMP_TAG}") + 8


def _stem(target: Path) -> str:
    """The target's name, cut so that a decorated sibling name stays within NAME_MAX."""
    name = target.name
    while len(os.fsencode(name)) > NAME_MAX - _DECORATION:
        name = name[:-1]
    return name


#: the signals whose handlers raise (KeyboardInterrupt, Terminated) held back by an atomic step
_DEFERRED = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Ctrl-C and SIGTERM that arrive inside the block are raised when it ends (main thread;
    elsewhere Python runs no handlers): the exception their handlers raise then never falls
    between creating a temporary file and the `try` that removes it, or inside a rename."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous: dict[int, object] = {}
    for sig in _DEFERRED:
        handler = signal.getsignal(sig)
        if callable(handler):  # not SIG_IGN / SIG_DFL / set outside Python: left alone
            previous[sig] = signal.signal(sig, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in caught:
            signal.raise_signal(sig)


def _temp_name(target: Path) -> Path:
    return target.with_name(f".{_stem(target)}{TEMP_TAG}{secrets.token_hex(4)}")


@contextmanager
def open_atomic(path: str | Path, mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """Open a temporary file beside `path`; on a clean exit it replaces `path`.

    mode is "w" (text) or "wb" (binary). On an exception the temporary file is removed and
    `path` is left as it was.
    """
    if mode not in ("w", "wb"):
        raise ValueError("mode must be 'w' or 'wb'")
    path = Path(path)
    tmp = _temp_name(path)
    with signals_deferred():  # Ctrl-C or SIGTERM mid-write: raised once the write is undone
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # umask decides
            with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as fh:
                yield fh
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def write_text(path: str | Path, text: str) -> None:
    """Write text atomically (a temporary file renamed into place)."""
    with open_atomic(path, "w") as fh:
        fh.write(text)


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write bytes atomically (a temporary file renamed into place)."""
    with open_atomic(path, "wb") as fh:
        fh.write(data)


def check_replaceable(target: str | Path) -> None:
    """Raise InputError unless `target` is absent, an empty folder or an output folder of ours,
    with a name the file system takes and no file in place of a parent folder."""
    target = Path(target)
    n = len(os.fsencode(target.name))
    if n > NAME_MAX:
        raise InputError(
            f"the folder name is {n} bytes long, more than the {NAME_MAX} a file system takes "
            "(choose a shorter --out, output.dir or problem name)",
            file=_shown(target),
        )
    for parent in target.absolute().parents:
        if parent.exists() and not parent.is_dir():
            raise InputError(
                f"{parent} is a file, not a folder; choose another --out", file=str(target)
            )
    if not target.exists() and not target.is_symlink():
        return
    if not target.is_dir() or target.is_symlink():
        raise InputError("exists and is not a folder; choose another --out", file=str(target))
    if any(target.iterdir()) and not (target / MARKER).is_file():
        raise InputError(
            "exists and is not a codesign output folder (no "
            f"{MARKER}); choose another --out or remove it",
            file=str(target),
        )


def _shown(target: Path) -> str:
    text = str(target)
    return text if len(text) <= 120 else text[:60] + "..." + text[-40:]


def _cannot(target: Path, e: OSError) -> InputError:
    why = e.strerror or type(e).__name__
    if e.errno == errno.ENAMETOOLONG:
        why = "the path is too long"
    return InputError(f"cannot create the output folder here: {why}", file=_shown(target))


@contextmanager
def folder_lock(target: Path) -> Iterator[None]:
    """Hold `.<name>.lock` beside `target` (InputError naming the holder's pid if another
    process holds it). The lock file is removed when released."""
    path = target.with_name(f".{_stem(target)}{LOCK_SUFFIX}")
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise InputError(
                f"in use by pid {holder} (another codesign command is writing there); "
                "wait for it to end or choose another --out",
                file=_shown(target),
            ) from None
        try:  # its last holder may have removed the file between our open and flock
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        try:
            os.unlink(path)
        finally:
            os.close(fd)


@contextmanager
def staged_folder(target: str | Path, command: str) -> Iterator[Path]:
    """Yield a temporary sibling folder to fill; on a clean exit it becomes `target`.

    The target is locked meanwhile. On an exception (or Ctrl-C) the temporary folder is
    removed and `target` is untouched. A target that cannot be made (no permission, a file in
    the way, a read-only or special file system, a name too long) is an InputError, raised
    before the caller's work starts.
    """
    target = Path(target)
    check_replaceable(target)
    made = [p for p in target.absolute().parents if not p.exists()]  # innermost first

    def remove_made() -> None:
        for p in made:  # parents made for the target go too, if they are still empty
            try:
                p.rmdir()
            except OSError:
                break

    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        remove_made()
        raise _cannot(target, e) from None
    try:
        with ExitStack() as held:
            try:
                held.enter_context(folder_lock(target))
            except OSError as e:  # no permission, a special file system, ...
                raise _cannot(target, e) from None
            tmp = _temp_name(target)
            try:  # from before the folder exists: a signal during mkdir still removes it
                try:
                    os.mkdir(tmp)
                except OSError as e:
                    raise _cannot(target, e) from None
                (tmp / MARKER).write_text(f"{command}\n", encoding="utf-8")
                yield tmp
                with signals_deferred():
                    _swap_into_place(tmp, target)
            except BaseException:
                shutil.rmtree(tmp, ignore_errors=True)
                raise
    except BaseException:
        remove_made()  # after the lock file is gone
        raise


def _swap_into_place(tmp: Path, target: Path) -> None:
    """Rename `tmp` to `target`, moving a previous `target` aside first and deleting it after."""
    check_replaceable(target)
    if not target.exists():
        os.rename(tmp, target)
        return
    old = _temp_name(target)
    os.rename(target, old)
    try:
        os.rename(tmp, target)
    except BaseException:
        os.rename(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def write_json(path: str | Path, obj: object) -> None:
    """Write `obj` as indented JSON, atomically."""
    import json

    write_text(path, json.dumps(obj, indent=2, default=float) + "\n")
