"""Atomic writes and output-path checks (maglev_sym.files.atomic_io)."""

from __future__ import annotations

import threading

import matplotlib

matplotlib.use("Agg")
import matplotlib.figure  # noqa: E402
import pytest  # noqa: E402

from maglev_sym.files.atomic_io import (  # noqa: E402
    OutputPathError,
    atomic_savefig,
    atomic_write_text,
    atomic_writer,
    check_output_path,
)


def test_an_interrupted_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    """Kills: writing in place (open(path, 'w')), or not removing the temporary."""
    path = tmp_path / "r.csv"
    path.write_text("old\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_writer(path) as fh:
            fh.write("half a new file")
            raise KeyboardInterrupt
    assert path.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv"]


def test_concurrent_writers_never_leave_a_mixed_file(tmp_path):
    """Kills: a shared temporary name (two writers interleave into one file)."""
    path = tmp_path / "out.txt"
    texts = [f"{i}\n" * 20000 for i in range(8)]
    threads = [threading.Thread(target=atomic_write_text, args=(path, t)) for t in texts]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert path.read_text() in texts
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_written_files_are_world_readable(tmp_path):
    """Kills: keeping mkstemp's 0600 permissions."""
    path = atomic_write_text(tmp_path / "a.md", "x")
    assert path.stat().st_mode & 0o777 == 0o644


@pytest.mark.parametrize("bad, message", [
    ("", "empty file name"),
    ("/dev/null", "not a regular file"),
    ("/proc/maglev_out.csv", "cannot write in folder"),
    ("{tmp}/missing/out.csv", "does not exist"),
    ("{tmp}", "is a directory"),
    ("{tmp}/out.xyz", "extension"),
])
def test_unwritable_output_paths_are_refused_before_the_run(tmp_path, bad, message):
    with pytest.raises(OutputPathError, match=message):
        check_output_path(bad.format(tmp=tmp_path), what="--csv", suffixes=(".csv",))


def test_a_good_output_path_passes_and_leaves_nothing_behind(tmp_path):
    p = check_output_path(tmp_path / "sub" / "r.csv", suffixes=(".csv",), create_parent=True)
    assert p.parent.is_dir() and list(p.parent.iterdir()) == []


def test_savefig_refuses_an_unknown_format_and_keeps_the_old_figure(tmp_path):
    """Kills: checking the temporary's suffix instead of the target's."""
    fig = matplotlib.figure.Figure()
    fig.add_subplot().plot([0, 1], [0, 1])
    old = tmp_path / "f.xyz"
    old.write_text("keep")
    with pytest.raises(OutputPathError, match="unsupported format 'xyz'"):
        atomic_savefig(fig, old)
    assert old.read_text() == "keep"
    png = atomic_savefig(fig, tmp_path / "f.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
