"""Class 1 of issue 11: files we write never damage what is there. Every writer (CSV,
Markdown, PNG, Parquet, text, bags and their recovery) goes through output.py's rules:
atomic over regular files or absent paths, through symlinks to their target, streamed to
devices and FIFOs, a directory refused up front, nothing left behind on failure."""
import errno
import os
import signal
import stat
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from rpr_flex_ros import cli, output
from rpr_flex_ros.bag import recover
from rpr_flex_ros.study import plots, report
from rpr_flex_ros.bag.writer import BagWriter
from rpr_flex_ros.commands import simulate as simulate_cmd
from rpr_flex_ros.errors import RprFlexError
from rpr_flex_ros.sweep import store


@pytest.fixture(scope="module")
def short_run():
    from rpr_flex_ros.model import params
    from rpr_flex_ros.model.solver import simulate
    return simulate(params.load("1rpr"), 0.05, 1000.0)


@pytest.fixture(scope="module")
def cut_bag(tmp_path_factory, good_bag):
    """A bag cut in half (a killed recorder): what recovery reads."""
    path = tmp_path_factory.mktemp("cut") / "cut.mcap"
    path.write_bytes(good_bag.read_bytes()[:good_bag.stat().st_size // 2])
    return path


def _bag(path):
    with BagWriter(path, overwrite=True) as bag:
        ch = bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for k in range(200):
            bag.write(ch, b"\x00\x01\x00\x00" + k.to_bytes(8, "little"), log_time=k)


WRITERS = {
    "CSV (simulate)": lambda p, ctx: simulate_cmd.write_csv(str(p), ctx["run"]),
    "Markdown report": lambda p, ctx: report.write(p, "| a |\n" * 4000),
    "PNG figure": lambda p, ctx: plots.time_figure(
        [("x", np.linspace(0, 1, 50), np.sin(np.linspace(0, 6, 50)))], "y", "t", str(p)),
    "Parquet rows": lambda p, ctx: store._write([{"point": k, "v": float(k)}
                                                 for k in range(2000)], Path(p)),
    "text": lambda p, ctx: output.write_text(p, "x" * 20000),
    "recovered bag": lambda p, ctx: recover.recover(ctx["cut"], p, overwrite=True),
    "bag": lambda p, ctx: _bag(p),
}


@pytest.fixture
def ctx(short_run, cut_bag):
    return {"run": short_run, "cut": cut_bag}


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("writer", WRITERS)
def test_a_directory_is_refused_up_front(tmp_path, ctx, writer):
    target = tmp_path / "out"
    target.mkdir()
    (target / "kept").write_text("precious")
    with pytest.raises(RprFlexError, match="directory"):
        WRITERS[writer](target, ctx)
    assert _entries(tmp_path) == ["out"] and _entries(target) == ["kept"]


@pytest.mark.parametrize("writer", WRITERS)
def test_a_symlink_is_written_through_to_its_target(tmp_path, ctx, writer):
    (tmp_path / "real").write_text("old")
    os.chmod(tmp_path / "real", 0o640)
    (tmp_path / "link").symlink_to("real")
    (tmp_path / "dangling").symlink_to("new")
    for name in ("link", "dangling"):
        WRITERS[writer](tmp_path / name, ctx)
        assert (tmp_path / name).is_symlink()
    assert (tmp_path / "real").read_bytes() != b"old"
    assert (tmp_path / "new").stat().st_size > 100 and (tmp_path / "real").stat().st_size > 100
    umask = os.umask(0)
    os.umask(umask)
    # the replaced file keeps its permissions; a new one gets the umask's, as open() would
    assert stat.S_IMODE((tmp_path / "real").stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "new").stat().st_mode) == 0o666 & ~umask
    assert _entries(tmp_path) == ["dangling", "link", "new", "real"]


@pytest.mark.parametrize("writer", WRITERS)
def test_a_fifo_is_streamed_to_and_stays_a_fifo(tmp_path, ctx, writer):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    try:
        WRITERS[writer](fifo, ctx)
    finally:
        # a writer that failed before opening leaves the reader waiting in open(): open and
        # close the write end without blocking until the reader is done (a blocking open here
        # hung in CI when the reader finished just after the writer had closed)
        while reader.is_alive():
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:  # ENXIO: the reader is not in open(), not yet or no longer
                pass
            reader.join(0.05)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert len(got[0]) > 100 and _entries(tmp_path) == ["pipe"]


def _device(tmp_path: Path, name: str, minor: int) -> Path:
    """A private node of /dev/null (minor 3) or /dev/full (minor 7) in tmp_path."""
    path = tmp_path / name
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except PermissionError:
        pytest.skip("creating a device node needs root (CAP_MKNOD)")
    return path


@pytest.mark.parametrize("writer", WRITERS)
def test_a_device_is_streamed_to_never_replaced(tmp_path, ctx, writer):
    null = _device(tmp_path, "null", 3)
    WRITERS[writer](null, ctx)
    full = _device(tmp_path, "full", 7)  # every write: ENOSPC
    with pytest.raises(RprFlexError, match="No space left"):
        WRITERS[writer](full, ctx)
    for dev in (null, full):
        assert stat.S_ISCHR(os.lstat(dev).st_mode)
    assert _entries(tmp_path) == ["full", "null"]


@pytest.fixture
def tiny_fs(tmp_path):
    """A 64 KiB tmpfs, filled to its last 4 KiB: a full disk for real (root only)."""
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("mounting a tmpfs needs root (CAP_SYS_ADMIN)")
    try:
        (mnt / "target").write_bytes(b"precious" * 512)  # 4 KiB
        with open(mnt / "filler", "wb") as f:
            try:
                while os.statvfs(mnt).f_bavail * os.statvfs(mnt).f_frsize > 4096:
                    f.write(b"\0" * 4096)
                    f.flush()
            except OSError:
                pass
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


@pytest.mark.parametrize("writer", WRITERS)
def test_a_full_disk_keeps_the_old_file_and_leaves_no_part(tiny_fs, ctx, writer):
    with pytest.raises(RprFlexError, match="No space left|MiB free"):
        WRITERS[writer](tiny_fs / "target", ctx)
    assert (tiny_fs / "target").read_bytes() == b"precious" * 512
    assert _entries(tiny_fs) == ["filler", "target"]


def test_an_error_while_writing_removes_the_temporary_file(tmp_path):
    (tmp_path / "a.txt").write_text("old")
    with pytest.raises(ZeroDivisionError):
        with output.open_output(tmp_path / "a.txt") as fh:
            fh.write("half")
            1 / 0
    assert (tmp_path / "a.txt").read_text() == "old" and _entries(tmp_path) == ["a.txt"]


def _child(args, cwd, fsize=None, stdout=subprocess.PIPE):
    def limits():
        if fsize is not None:  # writes past fsize bytes fail with EFBIG: a full disk
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            import resource
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
    return subprocess.run([sys.executable, "-m", "rpr_flex_ros.cli", *args], cwd=cwd,
                          stdout=stdout, stderr=subprocess.PIPE, text=True, preexec_fn=limits,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
                          timeout=300)


def test_simulate_on_a_file_size_limit_exits_2_and_keeps_the_old_csv(tmp_path):
    # RLIMIT_FSIZE stands in for a full disk without root; the old run.csv stays whole.
    (tmp_path / "run.csv").write_text("precious")
    run = _child(["simulate", "-m", "1rpr", "--duration", "0.1", "-o", "run.csv"], tmp_path,
                 fsize=4096)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "run.csv" in lines[0] and os.strerror(errno.EFBIG) in lines[0]
    assert (tmp_path / "run.csv").read_text() == "precious"
    assert _entries(tmp_path) == ["run.csv"]


def test_simulate_dash_streams_the_csv_to_stdout(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "-m", "1rpr", "--duration", "0.002", "-o", "-"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("t_s,x_p_m") and len(out) == 1 + 3
    assert _entries(tmp_path) == []


def test_a_link_to_a_process_fd_is_written_to_not_replaced(tmp_path):
    # /dev/stdout is such a link (-> /proc/self/fd/1); a private one keeps the test from
    # touching the machine's /dev.
    (tmp_path / "stdout").symlink_to("/proc/self/fd/1")
    run = _child(["simulate", "-m", "1rpr", "--duration", "0.002", "-o",
                  str(tmp_path / "stdout")], tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("t_s,x_p_m") and len(run.stdout.splitlines()) == 4
    assert os.readlink(tmp_path / "stdout") == "/proc/self/fd/1"
    assert _entries(tmp_path) == ["stdout"]


def test_simulate_refuses_a_directory_before_the_run(tmp_path, one_line):
    assert cli.main(["simulate", "-m", "1rpr", "-o", str(tmp_path)]) == 2
    assert "is a directory" in one_line() and _entries(tmp_path) == []


def test_a_bag_replacing_another_leaves_it_whole_until_finished(tmp_path):
    old = tmp_path / "run.mcap"
    _bag(old)
    before = old.read_bytes()
    bag = BagWriter(old, overwrite=True, chunk_size=1024, flush_period=0.0)
    ch = bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for k in range(100):
        bag.write(ch, b"\x00\x01\x00\x00" + k.to_bytes(8, "little"), log_time=k)
    assert old.read_bytes() == before  # a reader sees the old bag until finish()
    bag.finish()
    assert old.read_bytes() != before and _entries(tmp_path) == ["run.mcap"]
    assert recover.scan(old).intact and recover.scan(old).messages == 100


def test_a_recording_that_fails_keeps_what_it_recorded_and_nothing_empty(tmp_path,
                                                                       monkeypatch):
    import rpr_flex_ros.bag.writer as writer_mod
    calls = {"n": 0}
    counted = writer_mod._Counted

    class Failing:  # the file of the bag: ENOSPC from the 40th write on
        def __init__(self, fh):
            self.inner = counted(fh)

        def write(self, data):
            calls["n"] += 1
            if calls["n"] >= 40:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return self.inner.write(data)

        def __getattr__(self, name):
            return getattr(self.inner, name)

    monkeypatch.setattr(writer_mod, "_Counted", Failing)
    for name, messages in (("empty.mcap", 0), ("some.mcap", 300)):
        calls["n"] = 0 if messages else 10 ** 9  # the empty one fails at its header
        bag = None
        with pytest.raises(RprFlexError, match="No space left"):
            bag = BagWriter(tmp_path / name, chunk_size=1024, flush_period=0.0)
            ch = bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
            calls["n"] = 0
            for k in range(messages):
                bag.write(ch, b"\x00\x01\x00\x00" + k.to_bytes(8, "little"), log_time=k)
        if bag is not None:
            bag.finish()  # after the error: closes, raises nothing more
    assert _entries(tmp_path) == ["some.mcap"]  # the empty one is gone
    assert 0 < recover.scan(tmp_path / "some.mcap").messages < 300
