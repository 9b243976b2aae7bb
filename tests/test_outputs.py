"""Safe output folders (optimize/outputs.py): every refusal of ``prepare`` with its message, the
DIR / DIR.partial / DIR.prev life cycle, recovery from a crash inside ``finish``, and the atomic writers
on a simulated failure and on a really full (tmpfs) disk. No JAX."""

import errno
import json
import os
from pathlib import Path

import pytest
from _tmpfs import tmpfs

from optimize import outputs
from optimize.outputs import OutputError, prepare

SPEC_A = "a1b2c3d4e5f6" + "0" * 52
SPEC_B = "ffee99887766" + "1" * 52


def run_once(out, text, *, spec=SPEC_A, command="sweep", **kw):
    """One complete run that writes ``result.txt`` = ``text``."""
    run = prepare(out, command=command, spec_hash=spec, spec_summary="E in [1, 2] x 3", **kw)
    outputs.atomic_write_text(run.path("result.txt"), text)
    run.finish()
    return run


def listing(folder):
    return sorted(os.listdir(folder))


# ------------------------------------------------------------------------------------------------ refusals

def test_resume_and_overwrite_exclude_each_other(tmp_path):
    with pytest.raises(OutputError, match="^--resume and --overwrite exclude each other$"):
        prepare(tmp_path / "res", command="sweep", spec_hash=SPEC_A, resume=True, overwrite=True)
    assert listing(tmp_path) == []


def test_out_is_a_file_or_a_dangling_link(tmp_path):
    (tmp_path / "res").write_text("x")
    with pytest.raises(OutputError, match=r"^--out .*res is a file, not a folder$"):
        prepare(tmp_path / "res", command="sweep", spec_hash=SPEC_A)
    (tmp_path / "link").symlink_to(tmp_path / "missing")
    with pytest.raises(OutputError, match=r"--out .*link is a file, not a folder \(a symbolic link to the missing"):
        prepare(tmp_path / "link", command="sweep", spec_hash=SPEC_A, overwrite=True)
    assert listing(tmp_path) == ["link", "res"]


def test_out_under_proc_is_not_writable():
    # os.access says /proc is writable for root; only the probe finds out
    with pytest.raises(OutputError, match=r"^cannot write to /proc: .*needed for --out /proc/nope/x"):
        prepare("/proc/nope/x", command="sweep", spec_hash=SPEC_A)


def test_out_on_a_read_only_filesystem(tmp_path):
    with tmpfs(tmp_path / "ro", "ro,size=64k") as ro:
        with pytest.raises(OutputError, match=f"^cannot write to {ro}: Read-only file system"):
            prepare(ro / "results" / "deep", command="sweep", spec_hash=SPEC_A)


def test_read_only_parent_by_mode(tmp_path):
    parent = tmp_path / "locked"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        try:  # root ignores the mode on most filesystems: then writing really works, and prepare must allow it
            (parent / "probe").touch()
            (parent / "probe").unlink()
            writable = True
        except PermissionError:
            writable = False
        if writable:
            run = prepare(parent / "res", command="sweep", spec_hash=SPEC_A)
            assert run.work.is_dir()
        else:
            with pytest.raises(OutputError, match=f"^cannot write to {parent}: Permission denied"):
                prepare(parent / "res", command="sweep", spec_hash=SPEC_A)
    finally:
        parent.chmod(0o755)


def test_out_under_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match=r"cannot write to .*f: Not a directory"):
        prepare(tmp_path / "f" / "res", command="sweep", spec_hash=SPEC_A)


def test_out_must_name_a_folder():
    with pytest.raises(OutputError, match="must name a folder of its own"):
        prepare(".", command="sweep", spec_hash=SPEC_A)


def test_different_spec_refused_and_named(tmp_path):
    out = tmp_path / "res"
    run_once(out, "A")
    with pytest.raises(OutputError) as info:
        prepare(out, command="sweep", spec_hash=SPEC_B)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{out} holds the results of a different sweep (spec a1b2c3d4e5f6…: E in [1, 2] x 3; "
                              "this one is spec ffee99887766…); pass --overwrite to replace them (the old ones are "
                              f"kept as {out}.prev), or choose another --out")
    with pytest.raises(OutputError, match=r"holds the results of `jaxbeam sweep` .*not of this optimization"):
        prepare(out, command="optimize", spec_hash=SPEC_A)
    with pytest.raises(OutputError, match="different sweep"):  # --resume does not imply --overwrite
        prepare(out, command="sweep", spec_hash=SPEC_B, resume=True)
    assert listing(tmp_path) == ["res"]
    assert (out / "result.txt").read_text() == "A"


def test_foreign_files_refused(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "mine.csv").write_text("1,2\n")
    with pytest.raises(OutputError, match=rf"^{out} already holds files not written by `jaxbeam sweep` \(mine.csv\); "
                                          "pass --overwrite to replace them"):
        prepare(out, command="sweep", spec_hash=SPEC_A)
    (out / outputs.MANIFEST).write_text("{not json")
    with pytest.raises(OutputError, match=r"not written by `jaxbeam sweep` .*is not valid JSON"):
        prepare(out, command="sweep", spec_hash=SPEC_A)


def test_overwrite_replaces_foreign_files_and_keeps_them_as_prev(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "mine.csv").write_text("1,2\n")
    run = prepare(out, command="sweep", spec_hash=SPEC_A, overwrite=True)
    assert (out / "mine.csv").exists()  # nothing removed before the finish
    outputs.atomic_write_text(run.path("result.txt"), "new")
    run.finish()
    assert listing(out) == [outputs.MANIFEST, "result.txt"]
    assert (tmp_path / "res.prev" / "mine.csv").read_text() == "1,2\n"


def test_empty_out_folder_is_used(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    run_once(out, "A")
    assert (out / "result.txt").read_text() == "A"
    assert listing(tmp_path) == ["res"]  # an empty folder is not kept as res.prev


def test_foreign_prev_refused(tmp_path):
    out = tmp_path / "res"
    run_once(out, "A")
    (tmp_path / "res.prev").mkdir()
    (tmp_path / "res.prev" / "keep.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"res.prev holds files not written by jaxbeam, and a finished run "
                                          "replaces it"):
        prepare(out, command="sweep", spec_hash=SPEC_A)


# -------------------------------------------------------------------------------------------------- life cycle

def test_new_run_manifest_and_paths(tmp_path):
    out = str(tmp_path / "res") + "/"  # a trailing slash: the siblings are res.partial, res.prev
    run = prepare(out, command="sweep", spec_hash=SPEC_A, spec_summary="grid 3x3")
    assert run.out == tmp_path / "res" and run.work == tmp_path / "res.partial"
    assert not run.resumed and not run.already_complete and run.notes == []
    running = json.loads((run.work / outputs.MANIFEST).read_text())
    assert running["status"] == "running" and running["finished"] is None
    assert (running["command"], running["spec_hash"], running["spec_summary"]) == ("sweep", SPEC_A, "grid 3x3")
    assert run.path("sweep.csv") == tmp_path / "res.partial" / "sweep.csv"
    assert run.final_path("sweep.csv") == tmp_path / "res" / "sweep.csv"
    with pytest.raises(ValueError, match="must be a relative path inside"):
        run.path("../escape.csv")
    assert run.finish() == tmp_path / "res"
    done = json.loads((tmp_path / "res" / outputs.MANIFEST).read_text())
    assert done["status"] == "complete" and done["started"] == running["started"] and done["finished"]
    assert set(done) == {"command", "spec_hash", "spec_summary", "status", "started", "finished", "jaxbeam_version"}
    assert listing(tmp_path) == ["res"]
    with pytest.raises(RuntimeError, match="is finished"):
        run.path("x")


def test_same_spec_rerun_keeps_one_previous_run(tmp_path):
    out = tmp_path / "res"
    run_once(out, "1")
    second = run_once(out, "2")
    assert any("kept as" in note for note in second.notes)
    assert (out / "result.txt").read_text() == "2"
    assert (tmp_path / "res.prev" / "result.txt").read_text() == "1"
    run_once(out, "3")
    assert (out / "result.txt").read_text() == "3"
    assert (tmp_path / "res.prev" / "result.txt").read_text() == "2"
    assert listing(tmp_path) == ["res", "res.prev"]


def test_interrupted_run_refused_then_resumed(tmp_path):
    out = tmp_path / "res"
    first = prepare(out, command="sweep", spec_hash=SPEC_A)
    outputs.atomic_write_text(first.path("chunk-0.done"), "ok")
    started = json.loads((first.work / outputs.MANIFEST).read_text())["started"]
    # ... the process dies here: no finish
    with pytest.raises(OutputError, match=rf"^an interrupted run of this sweep is in {out}.partial; pass --resume to "
                                          "continue it or --overwrite to start again$"):
        prepare(out, command="sweep", spec_hash=SPEC_A)
    with pytest.raises(OutputError, match=rf"^the interrupted run in {out}.partial is of a different spec "
                                          r"\(spec a1b2c3d4e5f6….*; pass --overwrite to discard it"):
        prepare(out, command="sweep", spec_hash=SPEC_B, resume=True)
    run = prepare(out, command="sweep", spec_hash=SPEC_A, resume=True)
    assert run.resumed and run.work == first.work
    assert run.path("chunk-0.done").read_text() == "ok"
    assert json.loads((run.work / outputs.MANIFEST).read_text())["started"] == started
    outputs.atomic_write_text(run.path("chunk-1.done"), "ok")
    run.finish()
    assert listing(out) == [outputs.MANIFEST, "chunk-0.done", "chunk-1.done"]


def test_overwrite_discards_an_interrupted_run(tmp_path):
    out = tmp_path / "res"
    first = prepare(out, command="sweep", spec_hash=SPEC_B)
    outputs.atomic_write_text(first.path("stale.txt"), "old")
    run = prepare(out, command="sweep", spec_hash=SPEC_A, overwrite=True)
    assert not run.resumed
    assert listing(run.work) == [outputs.MANIFEST]
    assert json.loads((run.work / outputs.MANIFEST).read_text())["spec_hash"] == SPEC_A


def test_resume_of_a_complete_run_does_nothing(tmp_path):
    out = tmp_path / "res"
    run_once(out, "A")
    run = prepare(out, command="sweep", spec_hash=SPEC_A, resume=True)
    assert run.already_complete and not run.resumed and run.work is None
    assert "already holds the complete results of this sweep" in run.notes[0]
    assert listing(tmp_path) == ["res"]
    with pytest.raises(RuntimeError, match="nothing to write"):
        run.finish()


def test_resume_with_nothing_to_resume_starts_fresh(tmp_path):
    run = prepare(tmp_path / "res", command="optimize", spec_hash=SPEC_A, resume=True)
    assert not run.resumed and not run.already_complete and run.work.is_dir()
    assert run.notes == [f"nothing to resume in {tmp_path / 'res'}; starting a new run"]


def test_crash_inside_finish_is_recoverable(tmp_path, monkeypatch):
    out = tmp_path / "res"
    run_once(out, "old")
    run = prepare(out, command="sweep", spec_hash=SPEC_A)
    outputs.atomic_write_text(run.path("result.txt"), "new")
    real_rename = os.rename

    def crash_on_the_last_step(src, dst):
        if Path(src) == run.work:
            raise OSError(errno.EIO, "Input/output error", str(src))
        real_rename(src, dst)

    monkeypatch.setattr(os, "rename", crash_on_the_last_step)
    with pytest.raises(OSError, match="Input/output error"):
        run.finish()
    monkeypatch.undo()
    # step 3 done, step 4 not: no res, the old run in res.prev, the finished new one in res.partial
    assert listing(tmp_path) == ["res.partial", "res.prev"]
    with pytest.raises(OutputError, match=r"^a finished run of this sweep is in .*res.partial .*pass --resume to "
                                          "finish it"):
        prepare(out, command="sweep", spec_hash=SPEC_A)
    again = prepare(out, command="sweep", spec_hash=SPEC_A, resume=True)
    assert again.resumed and "had finished computing" in again.notes[0]
    again.finish()
    assert (out / "result.txt").read_text() == "new"
    assert (tmp_path / "res.prev" / "result.txt").read_text() == "old"
    assert listing(tmp_path) == ["res", "res.prev"]


# ------------------------------------------------------------------------------------------------ atomic writers

def test_atomic_writers_leave_no_temporary_files(tmp_path):
    target = tmp_path / "a.txt"
    outputs.atomic_write_text(target, "héllo\n")
    outputs.atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    outputs.atomic_write_json(tmp_path / "c.json", {"x": [1.5, None]})
    assert listing(tmp_path) == ["a.txt", "b.bin", "c.json"]
    assert target.read_text(encoding="utf-8") == "héllo\n"
    assert json.loads((tmp_path / "c.json").read_text()) == {"x": [1.5, None]}
    plain = tmp_path / "plain"
    plain.write_text("")
    assert target.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777  # the umask, not mkstemp's 0o600


@pytest.mark.parametrize("failing", ["replace", "fsync"])
def test_atomic_write_failure_keeps_the_previous_content(tmp_path, monkeypatch, failing):
    target = tmp_path / "a.txt"
    target.write_text("previous")

    def fail(*_):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(os, failing, fail)
    with pytest.raises(OSError, match="Input/output error"):
        outputs.atomic_write_text(target, "new content")
    monkeypatch.undo()
    assert target.read_text() == "previous"
    assert listing(tmp_path) == ["a.txt"]


def test_atomic_write_json_rejects_nan(tmp_path):
    with pytest.raises(ValueError, match=r"\['rows'\]\[1\]\['mass'\] is nan"):
        outputs.atomic_write_json(tmp_path / "r.json", {"rows": [{"mass": 1.0}, {"mass": float("nan")}]})
    with pytest.raises(ValueError, match=r"\[0\] is inf"):
        outputs.atomic_write_json(tmp_path / "r.json", [float("inf")])
    assert listing(tmp_path) == []


def test_atomic_savefig(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    target = tmp_path / "plot.png"
    outputs.atomic_savefig(fig, target, dpi=30)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    outputs.atomic_savefig(fig, tmp_path / "plot.svg")
    assert b"<svg" in (tmp_path / "plot.svg").read_bytes()[:500]
    before = target.read_bytes()
    with pytest.raises(ValueError):
        outputs.atomic_savefig(fig, target, format="no-such-format")
    assert target.read_bytes() == before
    assert listing(tmp_path) == ["plot.png", "plot.svg"]


def test_disk_full_for_real(tmp_path):
    with tmpfs(tmp_path / "small", "size=1m") as small:
        target = small / "sweep.csv"
        target.write_text("previous\n")
        with pytest.raises(OSError) as info:
            outputs.atomic_write_bytes(target, b"x" * 2_000_000)
        assert info.value.errno == errno.ENOSPC
        assert target.read_text() == "previous\n"
        assert listing(small) == ["sweep.csv"]
        assert outputs.describe_oserror(info.value, f"write {target}") == (
            f"cannot write {target}: No space left on device")


def test_describe_oserror():
    err = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "results.partial/sweep.csv")
    assert outputs.describe_oserror(err, "write results/sweep.csv") == (
        "cannot write results/sweep.csv: No space left on device (results.partial/sweep.csv)")
    assert outputs.describe_oserror(err, "write results.partial/sweep.csv") == (
        "cannot write results.partial/sweep.csv: No space left on device")
    assert outputs.describe_oserror(OSError("odd"), "finish results") == "cannot finish results: odd"


def test_an_interrupted_overwrite_run_is_resumed_not_refused(tmp_path):
    out = tmp_path / "res"
    run_once(out, "A", spec=SPEC_A)
    first = prepare(out, command="sweep", spec_hash=SPEC_B, overwrite=True)  # interrupted: never finished
    (first.work / "chunk.bin").write_bytes(b"done")
    run = prepare(out, command="sweep", spec_hash=SPEC_B, resume=True)  # as the interrupt message says
    assert run.resumed and (run.work / "chunk.bin").read_bytes() == b"done"
    run.finish()
    assert json.loads((out / ".jaxbeam-run.json").read_text())["spec_hash"] == SPEC_B
    assert json.loads((tmp_path / "res.prev" / ".jaxbeam-run.json").read_text())["spec_hash"] == SPEC_A
