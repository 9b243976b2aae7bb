"""Safe output folders for ``jaxbeam sweep`` and ``jaxbeam optimize``: the folder named by ``--out`` holds one
complete run or nothing, a run of a different spec is never overwritten silently, and no file is ever left
half-written.

The folder life cycle
---------------------
For ``--out DIR`` three sibling folders are involved (a trailing slash is dropped: ``results/`` gives
``results``, ``results.partial``, ``results.prev``):

``DIR``
    the last *complete* run, with its manifest ``DIR/.jaxbeam-run.json``.
``DIR.partial``
    the staging folder the run computes into; its manifest says ``"status": "running"``.
``DIR.prev``
    the run ``DIR`` held before the latest finish (one generation only).

1. :func:`prepare` is called before any computation. It only reads until every check has passed (see the
   refusals below), then creates ``DIR.partial`` (and any missing parents) with a manifest
   ``{"command", "spec_hash", "spec_summary", "status": "running", "started", "finished": null,
   "jaxbeam_version"}`` (times in UTC, ISO 8601), or keeps an interrupted one with ``--resume``.
2. The run writes its files into :attr:`Run.work` (:meth:`Run.path`), each one with the atomic writers of
   this module (temporary name in the same folder, ``fsync``, ``os.replace``).
3. :meth:`Run.finish` marks the manifest ``"complete"`` and rotates the folders: ``DIR.prev`` is discarded,
   ``DIR`` becomes ``DIR.prev``, ``DIR.partial`` becomes ``DIR`` — every step one rename on the same
   filesystem.

What the flags do
-----------------
*(none)*
    A new run. Refused when ``DIR`` holds the results of a different command or spec (by its manifest), or
    files without a jaxbeam manifest, or when ``DIR.partial`` holds an interrupted run. ``DIR`` holding a
    complete run of the same command and spec is allowed: the rerun replaces it at finish and the old one is
    kept as ``DIR.prev``.
``--resume``
    Continue the interrupted run in ``DIR.partial`` when its manifest has the same command and spec hash
    (:attr:`Run.resumed`; the files already there stay, and the caller skips the work they hold). Refused
    when the interrupted run is of another spec. Without ``DIR.partial``: if ``DIR`` already holds the
    complete run of this spec, :attr:`Run.already_complete` is set (the caller reports it and exits 0);
    otherwise a new run starts, with a note in :attr:`Run.notes`.
``--overwrite``
    Discard an interrupted run in ``DIR.partial`` and start again; ``DIR`` may hold anything (another spec,
    foreign files): it is kept as ``DIR.prev`` when the new run finishes, never removed before. Excludes
    ``--resume``.

Refusals raise :class:`OutputError` (a ``ValueError``) with one line the command line prints before exiting
with status 2: ``--out`` naming a file (or a dangling symbolic link); a folder that cannot be written
(``os.access`` and a real probe — create and remove a temporary file — since root ignores permission bits);
the refusals above; and ``DIR.prev`` holding files without a jaxbeam manifest (it would be deleted at the
next finish) unless ``--overwrite``. The folder checked for writing is the one that will *contain* ``DIR``
(its nearest existing ancestor when it does not exist yet): the staging folder and the rotation are
created and renamed there; with ``--resume``, ``DIR.partial`` itself is checked too.

What a crash leaves
-------------------
Every file is written to ``.NAME.<random>.tmp.SUFFIX`` in its own folder and renamed over ``NAME`` only
after a complete write and ``fsync``: a crash leaves the previous ``NAME`` (or none) and at most a stray
temporary file in ``DIR.partial``; ``DIR`` itself never holds a partial file. A crash while computing
leaves ``DIR`` untouched and the work so far in ``DIR.partial`` (continue with ``--resume``, discard with
``--overwrite``). :meth:`Run.finish` runs these steps in this order; a crash after step

1. (manifest of ``DIR.partial`` rewritten ``"complete"``, atomically) leaves ``DIR`` as it was and a finished
   ``DIR.partial``: :func:`prepare` says so, and ``--resume`` finishes it (nothing is left to compute);
2. (``DIR.prev`` renamed to ``DIR.prev.deleting``, then removed) leaves ``DIR`` and ``DIR.partial`` intact
   and maybe part of ``DIR.prev.deleting``, which the next finish removes — an old ``DIR.prev`` is either
   whole or gone, never half-deleted;
3. (``DIR`` renamed to ``DIR.prev``) leaves no ``DIR``, the old run in ``DIR.prev`` and the finished new one
   in ``DIR.partial``: ``--resume`` finishes it (it renames ``DIR.partial`` to ``DIR`` and keeps this
   ``DIR.prev``), or the user renames ``DIR.partial`` to ``DIR`` by hand;
4. (``DIR.partial`` renamed to ``DIR``) is the finished state.

An empty ``DIR`` (made by the user beforehand) is removed in step 3 instead of becoming ``DIR.prev``, so an
older ``DIR.prev`` is not replaced by nothing. The parent folder is ``fsync``-ed after the renames. Two runs
writing to the same ``--out`` at the same time are not guarded against.

The atomic writers are :mod:`jaxbeam.io.atomic`'s (re-exported here).
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import json
import os
import shutil
import tempfile
from pathlib import Path

from jaxbeam.io.atomic import atomic_savefig, atomic_write_bytes, atomic_write_json, atomic_write_text

__all__ = [
    "MANIFEST", "OutputError", "Run", "prepare", "atomic_write_text", "atomic_write_bytes",
    "atomic_write_json", "atomic_savefig", "describe_oserror",
]

#: name of the manifest file jaxbeam writes in every output folder it manages
MANIFEST = ".jaxbeam-run.json"

_RUNNING, _COMPLETE = "running", "complete"
_HASH_SHOWN = 12  # characters of a spec hash shown in messages


class OutputError(ValueError):
    """An ``--out`` folder that cannot be used as asked; the message is one line for the command line."""


def describe_oserror(err: OSError, what: str) -> str:
    """One line for the command line: ``cannot {what}: {reason}``, with the file the error names when
    ``what`` does not already name it — ``describe_oserror(e, "write results/sweep.csv")`` gives
    ``"cannot write results/sweep.csv: No space left on device"``."""
    reason = err.strerror or str(err) or type(err).__name__
    names = [os.fsdecode(n) if isinstance(n, str | bytes | os.PathLike) else str(n)
             for n in (err.filename, err.filename2) if n is not None]
    names = [n for n in names if n not in what]
    return f"cannot {what}: {reason}" + (f" ({' -> '.join(names)})" if names else "")


# ----------------------------------------------------------------------------------------------- the run folder

def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _version() -> str:
    try:
        from jaxbeam import __version__
    except ImportError:  # pragma: no cover  (optimize always sits next to jaxbeam)
        return "unknown"
    return __version__


def _short(spec_hash: str) -> str:
    return spec_hash if len(spec_hash) <= _HASH_SHOWN else spec_hash[:_HASH_SHOWN] + "…"


def _noun(command: str) -> str:
    return {"sweep": "sweep", "optimize": "optimization"}.get(command, f"`jaxbeam {command}` run")


def _spec_words(manifest: dict) -> str:
    summary = str(manifest.get("spec_summary") or "")
    if len(summary) > 60:
        summary = summary[:59] + "…"
    return f"spec {_short(str(manifest.get('spec_hash')))}" + (f": {summary}" if summary else "")


def _read_manifest(folder: Path) -> dict | str | None:
    """The manifest in ``folder``: a dict, None when there is none, or a str saying why it is unusable."""
    file = folder / MANIFEST
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError as err:
        return f"its {MANIFEST} cannot be read: {err.strerror or err}"
    try:
        manifest = json.loads(text)
    except ValueError:
        return f"its {MANIFEST} is not valid JSON"
    if not isinstance(manifest, dict) or not isinstance(manifest.get("spec_hash"), str):
        return f"its {MANIFEST} has no spec_hash"
    return manifest


def _entries(folder: Path) -> list[str]:
    try:
        return sorted(os.listdir(folder))
    except OSError as err:
        raise OutputError(f"cannot read {folder}: {err.strerror or err}") from None


def _remove(path: Path) -> None:
    """Remove a file, a symbolic link or a folder tree."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _check_writable(folder: Path, out: Path) -> None:
    """Refuse unless files can be created in ``folder`` (its nearest existing ancestor when it is missing):
    ``os.access`` alone is not enough as root, so a temporary file is created and removed."""
    probe = folder
    while not os.path.lexists(probe) and probe != probe.parent:
        probe = probe.parent
    def refuse(reason: str) -> OutputError:
        return OutputError(f"cannot write to {probe}: {reason}" + ("" if probe == out else f" (needed for --out {out})"))

    if not probe.is_dir():
        raise refuse(os.strerror(errno.ENOTDIR))
    try:
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".jaxbeam-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as err:
        raise refuse(err.strerror or str(err)) from None
    if not os.access(probe, os.W_OK | os.X_OK):
        raise refuse(os.strerror(errno.EACCES))


class Run:
    """One run's output folder, made by :func:`prepare` (see the module docstring for the life cycle).

    Attributes: ``out`` (the final folder ``DIR``), ``work`` (the staging folder ``DIR.partial`` the run
    writes into; None when ``already_complete``), ``prev`` (``DIR.prev``), ``command``, ``spec_hash``,
    ``spec_summary``, ``resumed`` (an interrupted run is continued: files already in ``work`` are kept),
    ``already_complete`` (``--resume`` found the complete run of this spec in ``DIR``: nothing to compute),
    ``notes`` (lines for the user), ``finished`` (after :meth:`finish`).
    """

    def __init__(self, out: Path, *, command: str, spec_hash: str, spec_summary: str, work: Path | None,
                 resumed: bool = False, already_complete: bool = False, notes: list[str] | None = None):
        self.out = out
        self.work = work
        self.prev = _sibling(out, ".prev")
        self.command, self.spec_hash, self.spec_summary = command, spec_hash, spec_summary
        self.resumed, self.already_complete = resumed, already_complete
        self.notes = list(notes or [])
        self.finished = False

    def __repr__(self) -> str:
        state = "already complete" if self.already_complete else "finished" if self.finished else (
            "resumed" if self.resumed else "new")
        return f"Run({self.command} {_short(self.spec_hash)} -> {self.out}, {state})"

    def _work(self) -> Path:
        if self.work is None:
            raise RuntimeError(f"{self.out} already holds the complete run of this spec; there is nothing to write")
        if self.finished:
            raise RuntimeError(f"the run in {self.out} is finished; its staging folder is gone")
        return self.work

    @staticmethod
    def _relative(name: str | os.PathLike) -> Path:
        rel = Path(name)
        if rel.is_absolute() or ".." in rel.parts or not rel.parts:
            raise ValueError(f"file name {os.fspath(name)!r} must be a relative path inside the output folder")
        return rel

    def path(self, name: str | os.PathLike) -> Path:
        """Where the run writes ``name`` now: inside the staging folder ``work``."""
        return self._work() / self._relative(name)

    def final_path(self, name: str | os.PathLike) -> Path:
        """Where ``name`` will be once the run has finished (inside ``out``), for messages."""
        return self.out / self._relative(name)

    def manifest(self, status: str, *, started: str | None = None, finished: str | None = None) -> dict:
        """The manifest of this run with ``status`` (``"running"`` or ``"complete"``)."""
        return {"command": self.command, "spec_hash": self.spec_hash, "spec_summary": self.spec_summary,
                "status": status, "started": started or _now(), "finished": finished,
                "jaxbeam_version": _version()}

    def finish(self) -> Path:
        """Mark the run complete and move it into place: ``DIR.prev`` removed, ``DIR`` → ``DIR.prev``,
        ``DIR.partial`` → ``DIR`` (the order and what a crash at each step leaves: module docstring).
        Returns ``out``."""
        work = self._work()
        old = _read_manifest(work)
        started = old.get("started") if isinstance(old, dict) else None
        atomic_write_json(work / MANIFEST, self.manifest(_COMPLETE, started=started, finished=_now()))
        doomed = _sibling(self.out, ".prev.deleting")
        if os.path.lexists(doomed):
            _remove(doomed)
        if os.path.lexists(self.out):
            if self.out.is_dir() and not self.out.is_symlink() and not os.listdir(self.out):
                os.rmdir(self.out)
            else:
                if os.path.lexists(self.prev):
                    os.rename(self.prev, doomed)
                    _remove(doomed)
                os.rename(self.out, self.prev)
        os.rename(work, self.out)
        _fsync_dir(self.out.parent)
        self.finished = True
        return self.out


def _sibling(out: Path, suffix: str) -> Path:
    return out.with_name(out.name + suffix)


def prepare(out: str | os.PathLike, *, command: str, spec_hash: str, spec_summary: str = "",
            resume: bool = False, overwrite: bool = False) -> Run:
    """Check ``--out`` before any computation and make the staging folder of a run (module docstring).

    ``command`` is the subcommand (``"sweep"``, ``"optimize"``); ``spec_hash`` identifies what is computed (two
    runs with the same command and hash produce the same results); ``spec_summary`` is a short human line kept
    in the manifest and shown in refusals. Returns a :class:`Run`; raises :class:`OutputError` with one line
    for the command line when the folder cannot be used as asked, before anything is created or removed.
    """
    if not isinstance(command, str) or not command:
        raise ValueError(f"command must be a non-empty str, got {command!r}")
    if not isinstance(spec_hash, str) or not spec_hash:
        raise ValueError(f"spec_hash must be a non-empty str, got {spec_hash!r}")
    if resume and overwrite:
        raise OutputError("--resume and --overwrite exclude each other")
    out = Path(out)  # drops a trailing slash
    if out.name in ("", ".", ".."):
        raise OutputError(f"--out {out} must name a folder of its own (not '.', '..' or '/'), e.g. --out results")
    partial, prev = _sibling(out, ".partial"), _sibling(out, ".prev")
    noun = _noun(command)
    refuse_tail = f"pass --overwrite to replace them (the old ones are kept as {prev}), or choose another --out"

    for path in (out, partial):
        if os.path.lexists(path) and not path.is_dir() and not (path == partial and overwrite):
            link = f" (a symbolic link to the missing {os.readlink(path)})" if path.is_symlink() else ""
            if path == out:
                raise OutputError(f"--out {out} is a file, not a folder{link}")
            raise OutputError(f"{partial} is a file, not a folder{link}; remove it, pass --overwrite to discard it, "
                              "or choose another --out")

    def same(manifest) -> bool:
        return (isinstance(manifest, dict) and manifest.get("command") == command
                and manifest.get("spec_hash") == spec_hash)

    notes: list[str] = []
    # ---- DIR: what a finish would move to DIR.prev
    out_manifest = _read_manifest(out) if out.is_dir() else None
    out_entries = _entries(out) if out.is_dir() else []
    out_complete = same(out_manifest) and out_manifest.get("status") == _COMPLETE
    # resuming this very run (started with --overwrite, or beside foreign files): DIR was already judged when it began
    continuing = resume and partial.is_dir() and same(_read_manifest(partial))
    if out_entries and not overwrite and not continuing and not same(out_manifest):
        if isinstance(out_manifest, dict):
            if out_manifest.get("command") == command:
                raise OutputError(f"{out} holds the results of a different {noun} ({_spec_words(out_manifest)}; "
                                  f"this one is spec {_short(spec_hash)}); {refuse_tail}")
            raise OutputError(f"{out} holds the results of `jaxbeam {out_manifest.get('command')}` "
                              f"({_spec_words(out_manifest)}), not of this {noun}; {refuse_tail}")
        why = f"; {out_manifest}" if isinstance(out_manifest, str) else ""
        shown = ", ".join(out_entries[:3]) + (", …" if len(out_entries) > 3 else "")
        raise OutputError(f"{out} already holds files not written by `jaxbeam {command}` ({shown}{why}); "
                          f"{refuse_tail}")
    if out_entries and os.path.lexists(prev) and not overwrite and not continuing:
        prev_manifest = _read_manifest(prev) if prev.is_dir() else None
        if not isinstance(prev_manifest, dict) and (not prev.is_dir() or _entries(prev)):
            raise OutputError(f"{prev} holds files not written by jaxbeam, and a finished run replaces it; move it "
                              "away, or pass --overwrite to discard it")

    # ---- DIR.partial: an interrupted run
    resumed = already_complete = False
    discard_partial = False
    if os.path.lexists(partial):
        part_manifest = _read_manifest(partial) if partial.is_dir() else None
        if overwrite:
            discard_partial = True
            notes.append(f"discarding the interrupted run in {partial}")
        elif not same(part_manifest):
            what = (f"of a different spec ({_spec_words(part_manifest)}; this one is spec {_short(spec_hash)})"
                    if isinstance(part_manifest, dict) and part_manifest.get("command") == command else
                    f"of `jaxbeam {part_manifest.get('command')}` ({_spec_words(part_manifest)})"
                    if isinstance(part_manifest, dict) else
                    f"not of jaxbeam ({part_manifest or f'no {MANIFEST}'})")
            raise OutputError(f"the interrupted run in {partial} is {what}; pass --overwrite to discard it, or choose "
                              "another --out")
        elif not resume:
            done = part_manifest.get("status") == _COMPLETE
            raise OutputError(
                f"{'a finished' if done else 'an interrupted'} run of this {noun} is in {partial}"
                + (" (it was not moved into place)" if done else "")
                + f"; pass --resume to {'finish' if done else 'continue'} it or --overwrite to start again")
        else:
            resumed = True
            if part_manifest.get("status") == _COMPLETE:
                notes.append(f"the run in {partial} had finished computing; moving it into place")
            else:
                notes.append(f"resuming the interrupted run in {partial}")
    elif resume:
        if out_complete:
            already_complete = True
            notes.append(f"{out} already holds the complete results of this {noun} (finished "
                         f"{out_manifest.get('finished')}); nothing to do")
        else:
            notes.append(f"nothing to resume in {out}; starting a new run")
    if out_entries and not already_complete:
        notes.append(f"{out} holds earlier results; they will be kept as {prev} when this run finishes")

    if already_complete:
        return Run(out, command=command, spec_hash=spec_hash, spec_summary=spec_summary, work=None,
                   already_complete=True, notes=notes)

    # ---- every check passed: now write
    _check_writable(out.parent, out)
    if resumed:
        _check_writable(partial, out)
    run = Run(out, command=command, spec_hash=spec_hash, spec_summary=spec_summary, work=partial,
              resumed=resumed, notes=notes)
    if discard_partial:
        _remove(partial)
    if resumed:
        old = _read_manifest(partial)
        atomic_write_json(partial / MANIFEST, run.manifest(_RUNNING, started=old.get("started")))
    else:
        partial.parent.mkdir(parents=True, exist_ok=True)
        partial.mkdir()
        atomic_write_json(partial / MANIFEST, run.manifest(_RUNNING))
    return run
