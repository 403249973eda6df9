"""The one way to write and read files (overcooked_po.files), tried as a hostile user would."""

from __future__ import annotations

import errno
import io
import json
import os
import socket
import zipfile

import numpy as np
import pytest

from overcooked_po import files
from overcooked_po.files import ReadError, WriteError


# -- names and confinement ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ["../x", "..", ".", "", "/etc/passwd", "a/b", "a\\b", "x\0y",
                                  ".hidden", "-rf", "a\nb", "x" * 300, 7, None, ["a"]])
def test_a_name_from_data_that_is_not_one_file_name_is_refused(name, tmp_path):
    with pytest.raises(WriteError, match="name|text"):
        files.safe_name(name, "participant id")


def test_a_plain_name_passes():
    assert files.safe_name("worker_12.v2", "id") == "worker_12.v2"


@pytest.mark.parametrize("relative", ["../escape.txt", "../../x", "/abs/x", "a/../../x", "a//b"])
def test_confined_refuses_every_way_out_of_the_folder(relative, tmp_path):
    with pytest.raises(WriteError):
        files.confined(tmp_path / "out", relative)


def test_a_link_inside_the_folder_does_not_lead_writes_out(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "out" / "sub").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(WriteError, match="outside the output folder"):
        files.confined(tmp_path / "out", "sub/x.txt")
    assert files.confined(tmp_path / "out", "inner/x.txt") == tmp_path / "out" / "inner" / "x.txt"


# -- atomic writes -----------------------------------------------------------------------------
def test_a_failed_write_leaves_the_old_file_and_no_temporary_file(tmp_path):
    target = tmp_path / "scores.csv"
    target.write_text("old\n")
    with pytest.raises(RuntimeError):
        with files.atomic_write(target, "w") as f:
            f.write("half of the new")
            raise RuntimeError("killed midway")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scores.csv"]


def test_a_full_disk_gives_a_named_error_and_no_truncated_file(tmp_path, monkeypatch):
    target = tmp_path / "episode.jsonl.gz"
    real_fsync = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(WriteError, match="episode.jsonl.gz.*disk full"):
        with files.atomic_write(target, "wb", compress=True) as f:
            f.write(b"x" * 1000)
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert list(tmp_path.iterdir()) == []


def test_a_compressed_text_write_reads_back(tmp_path):
    target = tmp_path / "a.jsonl.gz"
    with files.atomic_write(target, "w", compress=True) as f:
        f.write("é\n")
    assert files.read_text(target) == "é\n"


def test_an_output_folder_that_cannot_be_created_is_named(tmp_path):
    (tmp_path / "afile").write_text("")
    with pytest.raises(WriteError, match="afile"):
        files.OutputFolder(tmp_path / "afile" / "out")
    with pytest.raises(WriteError, match="is a file"):
        files.OutputFolder(tmp_path / "afile")


# -- overwrite only what the package wrote, only once the new output is complete ---------------
def test_overwrite_never_touches_a_file_the_package_did_not_write(tmp_path):
    out = files.OutputFolder(tmp_path)
    (tmp_path / "mine.jsonl.gz").write_bytes(b"the user's own")
    with pytest.raises(WriteError, match="not written by overcooked_po"):
        with out.batch(overwrite=True, prune="*.jsonl.gz") as batch:
            batch.write("mine.jsonl.gz", b"new")
    assert (tmp_path / "mine.jsonl.gz").read_bytes() == b"the user's own"
    with out.batch(overwrite=True, prune="*.jsonl.gz") as batch:
        batch.write("p1.jsonl.gz", b"new")
    assert (tmp_path / "mine.jsonl.gz").read_bytes() == b"the user's own"


def test_an_overwrite_replaces_and_prunes_only_after_the_new_output_is_complete(tmp_path):
    out = files.OutputFolder(tmp_path)
    with out.batch() as batch:
        batch.write("a.jsonl.gz", b"a1")
        batch.write("b.jsonl.gz", b"b1")
    with pytest.raises(RuntimeError):
        with out.batch(overwrite=True, prune="*.jsonl.gz") as batch:
            batch.write("a.jsonl.gz", b"a2")
            raise RuntimeError("the second source is corrupt")
    assert (tmp_path / "a.jsonl.gz").read_bytes() == b"a1"
    assert (tmp_path / "b.jsonl.gz").read_bytes() == b"b1"
    assert not list(tmp_path.glob(".*.partial"))
    with out.batch(overwrite=True, prune="*.jsonl.gz") as batch:
        batch.write("a.jsonl.gz", b"a2")
    assert (tmp_path / "a.jsonl.gz").read_bytes() == b"a2"
    assert not (tmp_path / "b.jsonl.gz").exists()
    assert out.written() == {"a.jsonl.gz"}


def test_no_usable_input_leaves_the_old_output_intact(tmp_path):
    out = files.OutputFolder(tmp_path)
    out.write("a.jsonl.gz", b"a1")
    with pytest.raises(WriteError, match="nothing to write"):
        with out.batch(overwrite=True, prune="*"):
            pass
    assert (tmp_path / "a.jsonl.gz").read_bytes() == b"a1"


def test_without_overwrite_an_existing_file_is_refused_before_any_work(tmp_path):
    out = files.OutputFolder(tmp_path)
    out.write("a.txt", "1")
    with pytest.raises(WriteError, match="--overwrite"):
        out.write("a.txt", "2")
    assert (tmp_path / "a.txt").read_text() == "1"
    out.write("a.txt", "2", overwrite=True)
    assert (tmp_path / "a.txt").read_text() == "2"


def test_two_sources_mapping_to_one_name_are_refused(tmp_path):
    out = files.OutputFolder(tmp_path)
    with pytest.raises(WriteError, match="twice"):
        with out.batch() as batch:
            batch.write("p.jsonl.gz", b"1")
            batch.write("p.jsonl.gz", b"2")
    assert not (tmp_path / "p.jsonl.gz").exists()


# -- reading: regular files only, without blocking ---------------------------------------------
def test_a_fifo_is_refused_by_name_without_blocking(tmp_path):
    fifo = tmp_path / "kitchen.layout"
    os.mkfifo(fifo)
    with pytest.raises(ReadError, match="kitchen.layout.*FIFO"):
        files.read_bytes(fifo, "kitchen")


def test_special_files_and_bad_links_are_named(tmp_path):
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "dangling").symlink_to(tmp_path / "missing")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(tmp_path / "sock"))
    try:
        with pytest.raises(ReadError, match="loop of links"):
            files.read_bytes(tmp_path / "loop")
        with pytest.raises(ReadError, match="link to a missing file"):
            files.read_bytes(tmp_path / "dangling")
        with pytest.raises(ReadError, match="socket"):
            files.read_bytes(tmp_path / "sock")
        with pytest.raises(ReadError, match="device"):
            files.read_bytes("/dev/zero")
        with pytest.raises(ReadError, match="folder"):
            files.read_bytes(tmp_path)
        (tmp_path / "ok").write_text("x")
        good, problems = files.regular_files(sorted(tmp_path.iterdir()), "episode")
        assert good == [tmp_path / "ok"]
        assert len(problems) == 3
    finally:
        sock.close()


def test_a_file_over_the_size_limit_is_refused(tmp_path):
    (tmp_path / "big").write_bytes(b"x" * 1001)
    with pytest.raises(ReadError, match="1001 bytes"):
        files.read_bytes(tmp_path / "big", max_bytes=1000)


def test_a_gzip_bomb_is_refused_before_it_is_inflated_past_the_limit(tmp_path):
    import gzip

    (tmp_path / "bomb.gz").write_bytes(gzip.compress(b"\0" * (8 << 20)))
    with pytest.raises(ReadError, match="decompressed"):
        files.read_text(tmp_path / "bomb.gz", max_bytes=1 << 20)


# -- nesting depth ----------------------------------------------------------------------------
def test_deep_json_and_toml_give_a_named_error_not_a_recursion_error(tmp_path):
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ReadError, match="deep.json.*deep"):
        files.read_json(tmp_path / "deep.json", "config")
    (tmp_path / "deep.toml").write_text("a = " + "[" * 100_000 + "]" * 100_000)
    with pytest.raises(ReadError, match="deep.toml.*deep"):
        files.read_toml(tmp_path / "deep.toml", "config")
    (tmp_path / "tables.toml").write_text("[" + ".".join(["t"] * 100) + "]\nx = 1\n")
    with pytest.raises(ReadError, match="deep"):
        files.read_toml(tmp_path / "tables.toml", "config")


def test_json_refuses_non_finite_numbers_with_the_line():
    with pytest.raises(ReadError, match="NaN"):
        files.parse_json('{"x": NaN}', "header")
    with pytest.raises(ReadError, match="1e999"):
        files.parse_json('{"x": 1e999}', "header")
    with pytest.raises(ReadError, match="line 2"):
        files.parse_json('{"x":\n oops}', "header")
    assert files.parse_json('{"x": NaN}', "h", allow_nan=True)["x"] != 0


# -- declared array sizes ----------------------------------------------------------------------
def test_a_declared_shape_beyond_the_memory_limit_is_refused_before_allocation():
    with pytest.raises(ReadError, match="needs 1600000000 bytes"):
        files.check_array_memory((200_000_000,), "float64", "trials.pickle")
    with pytest.raises(ReadError, match="shape"):
        files.check_array_memory((-1, 3), "float64", "x")
    with pytest.raises(ReadError, match="needs"):  # overflow of a C int64 product
        files.check_array_memory((2**40, 2**40), "uint8", "x")
    assert files.check_array_memory((3, 4), "float32", "x") == 48


def _npz_bytes(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def test_npz_reads_arrays_back(tmp_path):
    w = np.arange(12, dtype=np.float32).reshape(3, 4)
    (tmp_path / "c.npz").write_bytes(_npz_bytes({"W0": w, "F": np.asfortranarray(w)}))
    got = files.load_npz(tmp_path / "c.npz", "checkpoint")
    np.testing.assert_array_equal(got["W0"], w)
    np.testing.assert_array_equal(got["F"], w)


def _bomb(path, megabytes: int) -> None:
    """An .npz of one deflated array of ``megabytes`` MiB of zeros (about 1/1000 on disk)."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (megabytes << 17,)})
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        with z.open("W0.npy", "w", force_zip64=True) as m:
            m.write(header.getvalue())
            chunk = b"\0" * (1 << 20)
            for _ in range(megabytes):
                m.write(chunk)


def test_an_npz_that_inflates_past_the_limit_is_refused_before_inflating(tmp_path):
    _bomb(tmp_path / "bomb.npz", 16)
    with pytest.raises(ReadError, match="bomb.npz.*more than the 1048576"):
        files.load_npz(tmp_path / "bomb.npz", "checkpoint", max_array_bytes=1 << 20)


@pytest.mark.slow
def test_a_1_5_mb_npz_that_inflates_to_1_5_gb_is_refused_before_inflating(tmp_path):
    _bomb(tmp_path / "bomb.npz", 1430)
    assert (tmp_path / "bomb.npz").stat().st_size < 3 << 20
    with pytest.raises(ReadError, match="bomb.npz.*more than"):
        files.load_npz(tmp_path / "bomb.npz", "checkpoint")


def test_an_npz_whose_header_lies_about_its_size_is_refused(tmp_path):
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (10**9,)})
    path = tmp_path / "lie.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("W0.npy", header.getvalue() + b"\0" * 64)
    with pytest.raises(ReadError, match="needs 8000000000 bytes"):
        files.load_npz(path, "checkpoint")


def test_an_npz_of_python_objects_is_refused(tmp_path):
    buf = io.BytesIO()
    np.savez(buf, meta=np.array([{"a": 1}], dtype=object))
    (tmp_path / "o.npz").write_bytes(buf.getvalue())
    with pytest.raises(ReadError, match="Python objects"):
        files.load_npz(tmp_path / "o.npz")


def test_the_manifest_is_json_of_names(tmp_path):
    out = files.OutputFolder(tmp_path)
    out.write("x/y.txt", "1")
    assert json.loads((tmp_path / files.MANIFEST).read_text()) == {"files": ["x/y.txt"]}


def test_written_files_get_the_permissions_open_would_give_or_keep_the_old_ones(tmp_path):
    """An atomic write is not left owner-only (a temporary file's 0o600): a new file gets
    0o666 less the umask, as ``open`` gives it, and a replaced file keeps its mode; the
    episode writer's files the same."""
    import stat

    from overcooked_po.data import EpisodeWriter
    from overcooked_po.layouts import load

    def mode(path) -> int:
        return stat.S_IMODE(path.stat().st_mode)

    old = os.umask(0o027)
    try:
        files.write_text(tmp_path / "new.txt", "a")
        assert mode(tmp_path / "new.txt") == 0o640
        os.umask(0o022)
        files.write_bytes(tmp_path / "new.txt", b"b")  # replaced: keeps its mode
        assert mode(tmp_path / "new.txt") == 0o640
        (tmp_path / "shared.txt").write_text("x")
        os.chmod(tmp_path / "shared.txt", 0o664)
        files.write_text(tmp_path / "shared.txt", "y")
        assert mode(tmp_path / "shared.txt") == 0o664
        files.write_text(tmp_path / "fresh.txt", "z")
        assert mode(tmp_path / "fresh.txt") == 0o644
        kitchen = load("cramped_room")
        with EpisodeWriter(tmp_path / "ep.jsonl", kitchen, kitchen.initial_state(),
                           participant="p1", atomic=True):
            pass
        assert mode(tmp_path / "ep.jsonl") == 0o644
    finally:
        os.umask(old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep.jsonl", "fresh.txt", "new.txt",
                                                          "shared.txt"]
