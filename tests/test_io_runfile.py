"""Run file (granfab.run/1): round trip, canonical bytes, resume, refusal of bad files."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
from granfab_dem import runfile
from granfab_dem.errors import FileFormatError, InputError, UnstableError
from granfab_dem.runfile import (
    RunStatus,
    RunWriter,
    checkpoint_path,
    open_run,
    run_digest,
)

SCENE = 'name = "tiny"\n[particles]\nn = 4\n'
THETA = np.linspace(0.0, np.pi, 9)


def output(k: int) -> tuple[dict, dict]:
    """Deterministic, non-trivial data of output point k."""
    rng = np.random.Generator(np.random.PCG64(100 + k))
    series = {
        "time": 1e-3 * k,
        "step": 10 * k,
        "stress": rng.normal(size=3),
        "Z": 4.0 + rng.normal(),
        "n_contacts": int(rng.integers(0, 100)),
        "fabric": rng.normal(size=3),
    }
    hist = {"contacts_dir": rng.random(8), "force_pdf": rng.random(5)}
    return series, hist


def snapshot(k: int) -> dict:
    rng = np.random.Generator(np.random.PCG64(200 + k))
    return dict(
        positions=rng.random((4, 2)),
        radii=rng.random(4),
        velocities=rng.normal(size=(4, 2)),
        spins=rng.normal(size=4),
        cell=np.array([[1.0, 0.1], [0.0, 1.2]]),
        contacts=np.array([[0, 1], [1, 3]]),
        contact_forces=rng.random((2, 2)),
    )


def state(k: int) -> tuple[dict, dict]:
    return {"x": np.arange(8.0) * k, "ids": np.arange(3) + k}, {
        "step": 10 * k,
        "rng": {"state": {"state": 2**120 + k, "inc": 12345}, "has_uint32": 0},
        "time": 1e-3 * k + 1e-19,
    }


def write_outputs(w: RunWriter, start: int, stop: int) -> None:
    for k in range(start, stop):
        series, hist = output(k)
        w.append(series, hist)
        if k % 2 == 0:
            w.write_snapshot(k, **snapshot(k))
        w.write_checkpoint(*state(k))


def write_run(path: Path, n: int = 5) -> Path:
    with RunWriter(path, scene_text=SCENE, seed=7, attrs={"n_particles": 4}) as w:
        w.set_hist_edges(theta_edges=THETA, force_edges=np.linspace(0, 4, 6))
        write_outputs(w, 0, n)
    return path


def bytes_without_created(path: Path) -> bytes:
    with h5py.File(path, "r") as f:
        created = f.attrs["created"]
    created = created.encode() if isinstance(created, str) else created
    data = path.read_bytes()
    assert data.count(created) == 1
    return data.replace(created, b"#" * len(created))


def test_round_trip_values_and_attrs(tmp_path):
    path = write_run(tmp_path / "run.h5")
    with open_run(path) as r:
        assert r.attrs["schema"] == "granfab.run/1"
        assert r.status is RunStatus.COMPLETE
        assert r.scene_text == SCENE and r.seed == 7 and r.attrs["n_particles"] == 4
        for key in ("granfab_version", "numpy_version", "numba_version", "h5py_version"):
            assert r.attrs[key]
        assert r.n_outputs == 5
        assert r.series_names == sorted(output(0)[0])
        for name in output(0)[0]:
            expect = np.array([output(k)[0][name] for k in range(5)])
            np.testing.assert_array_equal(r.series(name), expect)
        assert r.series("n_contacts").dtype == np.int64
        np.testing.assert_array_equal(r.hist("theta_edges"), THETA)
        np.testing.assert_array_equal(
            r.hist("contacts_dir"), np.array([output(k)[1]["contacts_dir"] for k in range(5)])
        )
        assert r.units("stress") == "Pa" and r.units("theta_edges") == "rad"
        assert r.snapshot_indices == [0, 2, 4]
        snap = r.snapshot(2)
        for key, value in snapshot(2).items():
            np.testing.assert_array_equal(snap[key], value)
        arrays, attrs = r.checkpoint()
        ref_arrays, ref_attrs = state(4)
        assert attrs == ref_attrs  # 128-bit int and float round-trip exactly
        for key, value in ref_arrays.items():
            np.testing.assert_array_equal(arrays[key], value)
            assert arrays[key].dtype == value.dtype
        with pytest.raises(InputError, match="stress_q"):
            r.series("stress_q")
        with pytest.raises(InputError, match="0, 2, 4"):
            r.snapshot(1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5"]  # no sidecar, no temp


def test_same_data_same_bytes_except_created(tmp_path, monkeypatch):
    monkeypatch.setattr(runfile, "_now", lambda: "2026-01-01T00:00:00+00:00")
    a = write_run(tmp_path / "a.h5")
    monkeypatch.setattr(runfile, "_now", lambda: "2027-06-30T12:34:56+00:00")
    b = write_run(tmp_path / "b.h5")
    assert a.read_bytes() != b.read_bytes()
    assert bytes_without_created(a) == bytes_without_created(b)
    assert run_digest(a) == run_digest(b)


def test_digest_sees_a_one_ulp_change(tmp_path):
    a = write_run(tmp_path / "a.h5")
    b = write_run(tmp_path / "b.h5")
    with h5py.File(b, "r+") as f:
        x = f["series/Z"][()]
        x[3] = np.nextafter(x[3], np.inf)
        f["series/Z"][...] = x
    assert run_digest(a) != run_digest(b)


def run_killed_writer(out: Path, body: str) -> None:
    """Run a writer of ``out`` (edges set) and then ``body`` in a subprocess; body must SIGKILL."""
    script = textwrap.dedent(
        f"""
        import os, signal, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from granfab_dem import runfile
        from test_io_runfile import (RunWriter, SCENE, THETA, np, output, snapshot, state,
                                     write_outputs)
        w = RunWriter({str(out)!r}, scene_text=SCENE, seed=7, attrs={{"n_particles": 4}})
        w.set_hist_edges(theta_edges=THETA, force_edges=np.linspace(0, 4, 6))
        """
    ) + textwrap.dedent(body)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == -9, proc.stderr.decode()


def test_resume_after_kill_is_bitwise_identical(tmp_path):
    """A writer killed (SIGKILL) mid-run is resumed from its sidecar; final bytes match."""
    (tmp_path / "ref").mkdir()
    ref = write_run(tmp_path / "ref" / "run.h5")
    out = tmp_path / "run.h5"
    run_killed_writer(
        out,
        """
        write_outputs(w, 0, 3)
        w.append(*output(3))          # written after the last checkpoint: must be redone
        os.kill(os.getpid(), signal.SIGKILL)
        """,
    )
    assert not out.exists()
    assert checkpoint_path(out).is_file()
    with open_run(checkpoint_path(out)) as ck:
        assert ck.status is RunStatus.RUNNING and ck.n_outputs == 3
    with RunWriter.resume(out, scene_text=SCENE, seed=7) as w:
        arrays, attrs = w.resumed_checkpoint
        assert attrs == state(2)[1] and w.n_outputs == 3
        np.testing.assert_array_equal(arrays["x"], state(2)[0]["x"])
        w.set_hist_edges(theta_edges=THETA)  # same edges again: allowed
        write_outputs(w, 3, 5)
    assert bytes_without_created(out) == bytes_without_created(ref)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref", "run.h5"]


def test_resume_refuses_changed_scene_or_missing_checkpoint(tmp_path):
    out = tmp_path / "run.h5"
    with pytest.raises(InputError, match="nothing to resume"):
        RunWriter.resume(out)
    w = RunWriter(out, scene_text=SCENE, seed=7)
    write_outputs(w, 0, 1)
    w.abandon()
    with pytest.raises(InputError, match="scene"):
        RunWriter.resume(out, scene_text=SCENE + "x = 1\n")
    with pytest.raises(InputError, match="seed"):
        RunWriter.resume(out, seed=8)
    RunWriter(out, scene_text=SCENE, seed=7).abandon()  # a fresh start drops the old sidecar
    assert not checkpoint_path(out).exists()


def test_unstable_inside_context_leaves_valid_partial_file(tmp_path):
    out = tmp_path / "run.h5"
    with pytest.raises(UnstableError):
        with RunWriter(out, scene_text=SCENE, seed=1) as w:
            write_outputs(w, 0, 3)
            raise UnstableError("overlap too large", step=123, method="dem")
    with open_run(out) as r:
        assert r.status is RunStatus.UNSTABLE and "step 123" in r.message
        assert r.n_outputs == 3 and r.series("time").shape == (3,)
    assert not checkpoint_path(out).exists()
    with pytest.raises(InputError, match="did not complete"):
        open_run(out, require_complete=True)


def test_interrupt_keeps_sidecar_and_resumes(tmp_path):
    out = tmp_path / "run.h5"
    with pytest.raises(KeyboardInterrupt):
        with RunWriter(out, scene_text=SCENE, seed=7, attrs={"n_particles": 4}) as w:
            w.set_hist_edges(theta_edges=THETA, force_edges=np.linspace(0, 4, 6))
            write_outputs(w, 0, 2)
            raise KeyboardInterrupt
    with open_run(out) as r:
        assert r.status is RunStatus.INTERRUPTED
    with RunWriter.resume(out) as w:
        write_outputs(w, 2, 5)
    ref = write_run(tmp_path / "ref.h5")
    assert run_digest(out) == run_digest(ref)


def test_append_must_keep_names_and_shapes(tmp_path):
    w = RunWriter(tmp_path / "run.h5", scene_text=SCENE, seed=1)
    w.append({"time": 0.0, "stress": np.zeros(3)})
    with pytest.raises(ValueError, match="missing"):
        w.append({"time": 1.0})
    with pytest.raises(ValueError, match="shape"):
        w.append({"time": 1.0, "stress": np.zeros(2)})
    with pytest.raises(ValueError, match="dtype"):
        w.append({"time": 1.0, "stress": np.array(["a", "b", "c"])})
    with pytest.raises(ValueError, match="hist"):
        w.append({"time": 1.0, "stress": np.zeros(3)}, hist={"h": np.ones(3)})
    with pytest.raises(ValueError, match="shape"):
        w.write_snapshot(0, positions=np.zeros((3, 2)), radii=np.ones(4), cell=np.eye(2))
    with pytest.raises(ValueError, match="reserved"):
        RunWriter(tmp_path / "other.h5", scene_text="", seed=1, attrs={"status": "x"})
    w.append({"time": 1, "stress": np.ones(3)})  # an int fills a float series
    w.close()
    with open_run(tmp_path / "run.h5") as r:
        np.testing.assert_array_equal(r.series("time"), [0.0, 1.0])


def _h5_with_schema(path: Path, schema: str | None) -> Path:
    with h5py.File(path, "w") as f:
        if schema is not None:
            f.attrs["schema"] = schema
        f.create_dataset("x", data=np.arange(3))
    return path


@pytest.mark.parametrize(
    ("schema", "pattern"),
    [
        (None, "not a granfab.run file"),
        ("granfab.drive/1", "granfab.drive file, not a granfab.run file"),
        ("granfab.run/2", "newer granfab"),
        ("granfab.run/x", "malformed"),
    ],
)
def test_foreign_or_newer_hdf5_refused(tmp_path, schema, pattern):
    path = _h5_with_schema(tmp_path / "foreign.h5", schema)
    with pytest.raises(FileFormatError, match=pattern) as info:
        open_run(path)
    assert str(path) in str(info.value)


def test_truncated_and_non_hdf5_refused(tmp_path):
    good = write_run(tmp_path / "run.h5")
    data = good.read_bytes()
    for cut in (len(data) // 2, 3000, 100):
        bad = tmp_path / f"cut{cut}.h5"
        bad.write_bytes(data[:cut])
        with pytest.raises(FileFormatError, match="truncated or corrupt") as info:
            open_run(bad)
        assert str(bad) in str(info.value)
    text = tmp_path / "scene.toml"
    text.write_text(SCENE)
    with pytest.raises(FileFormatError, match="not an HDF5 file"):
        open_run(text)
    with pytest.raises(InputError, match="not found"):
        open_run(tmp_path / "missing.h5")
    with pytest.raises(InputError, match="folder"):
        open_run(tmp_path)


def test_group_missing_refused(tmp_path):
    path = _h5_with_schema(tmp_path / "bare.h5", "granfab.run/1")
    with pytest.raises(FileFormatError, match="missing root attribute"):
        open_run(path)


def test_working_file_is_hidden_until_close(tmp_path):
    out = tmp_path / "run.h5"
    w = RunWriter(out, scene_text=SCENE, seed=1)
    w.append({"time": 0.0})
    names = [p.name for p in tmp_path.iterdir()]
    assert names and all(n.startswith(".run.h5.") and n.endswith(".tmp") for n in names)
    w.close()
    assert os.listdir(tmp_path) == ["run.h5"]


def test_kill_during_checkpoint_keeps_previous_checkpoint(tmp_path):
    """SIGKILL while the new sidecar is being written: the old sidecar survives and resumes."""
    out = tmp_path / "run.h5"
    run_killed_writer(
        out,
        """
        write_outputs(w, 0, 2)
        w.append(*output(2))
        w.write_snapshot(2, **snapshot(2))
        def die(*args, **kwargs):
            os.kill(os.getpid(), signal.SIGKILL)
        runfile._write_checkpoint_group = die     # dies after the copy, before the rename
        w.write_checkpoint(*state(2))
        """,
    )
    with open_run(checkpoint_path(out)) as ck:
        assert ck.n_outputs == 2 and ck.checkpoint()[1] == state(1)[1]
    with RunWriter.resume(out) as w:
        write_outputs(w, 2, 5)
    (tmp_path / "ref").mkdir()
    assert run_digest(out) == run_digest(write_run(tmp_path / "ref" / "run.h5"))


def test_output_folder_missing_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="folder does not exist"):
        RunWriter(tmp_path / "no" / "run.h5", scene_text=SCENE, seed=1)


def test_resume_with_changed_engine_warns(tmp_path):
    out = tmp_path / "run.h5"
    w = RunWriter(out, scene_text=SCENE, seed=7)
    write_outputs(w, 0, 1)
    w.abandon()
    with open_run(out.with_name("run.h5.ckpt")) as ck:
        assert ck.attrs["engine_digest"] == runfile.engine_digest()
    with h5py.File(checkpoint_path(out), "r+") as f:
        f.attrs["engine_digest"] = "0123456789abcdef"
    with pytest.warns(RuntimeWarning, match="engine's code changed"):
        RunWriter.resume(out).abandon()
