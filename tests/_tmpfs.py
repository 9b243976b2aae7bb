"""A small real file system for disk-full tests: a tmpfs of a given size (mounting needs root, as in CI)."""

import contextlib
import subprocess

import pytest


@contextlib.contextmanager
def tmpfs(path, options: str):
    """A tmpfs mounted at ``path`` (created) with mount ``options`` (e.g. ``"size=2m"``, ``"ro,size=64k"``); the test
    is skipped, saying why, where mounting is not allowed. Unmounted (lazily, so a process still inside cannot block
    it) when the block ends."""
    path.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip() or done.returncode}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=True)
