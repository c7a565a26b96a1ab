"""Atomic writes, schema checks and the trajectory file round trip."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from hybridnav.errors import HybridNavError
from hybridnav.io.hdf5 import append_rows, atomic_h5, create_appendable, open_checked
from hybridnav.io.provenance import provenance

PROV = provenance("a: 1\n", 7)


def test_atomic_write_publishes_with_schema_and_provenance(tmp_path: Path) -> None:
    path = tmp_path / "out.h5"
    with atomic_h5(path, "hybridnav.test", 1, PROV) as f:
        f.create_dataset("x", data=np.arange(3))
        assert not path.exists()
    with open_checked(path, "hybridnav.test", 1) as f:
        assert f.attrs["seed"] == 7
        assert f.attrs["config_yaml"] == "a: 1\n"
        for key in ("hybridnav_version", "git_commit", "created_utc"):
            assert key in f.attrs
        np.testing.assert_array_equal(f["x"][()], np.arange(3))
    assert list(tmp_path.iterdir()) == [path]


def test_interrupted_write_leaves_the_old_file_intact(tmp_path: Path) -> None:
    path = tmp_path / "out.h5"
    with atomic_h5(path, "hybridnav.test", 1, PROV) as f:
        f.create_dataset("x", data=[1.0])

    class Boom(Exception):
        pass

    def interrupted() -> None:
        with atomic_h5(path, "hybridnav.test", 1, PROV) as f:
            f.create_dataset("x", data=[2.0])
            raise Boom

    with pytest.raises(Boom):
        interrupted()
    with open_checked(path, "hybridnav.test", 1) as f:
        assert f["x"][0] == 1.0
    assert list(tmp_path.iterdir()) == [path]


def test_appendable_datasets_grow_in_blocks(tmp_path: Path) -> None:
    with h5py.File(tmp_path / "a.h5", "w") as f:
        d = create_appendable(f, "pose", (3,), np.float64, "m")
        append_rows(d, np.ones((5, 3)))
        append_rows(d, np.zeros((2, 3)))
        assert d.shape == (7, 3)
        assert d.maxshape == (None, 3)
        assert d.attrs["units"] == "m"


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: None, "no such file"),
        (lambda p: p.write_bytes(b"not hdf5 at all"), "not a readable HDF5 file"),
        (lambda p: h5py.File(p, "w").close(), "schema: expected hybridnav.test, got none"),
    ],
    ids=["missing", "garbage", "no-schema"],
)
def test_bad_files_give_one_line_errors(tmp_path: Path, make, message: str) -> None:
    path = tmp_path / "bad.h5"
    make(path)
    with pytest.raises(HybridNavError, match=message), open_checked(path, "hybridnav.test", 1):
        pass


def test_newer_schema_version_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "new.h5"
    with atomic_h5(path, "hybridnav.test", 3, PROV):
        pass
    with (
        pytest.raises(
            HybridNavError,
            match=r"schema hybridnav.test v3 is newer than this hybridnav reads \(v1\)",
        ),
        open_checked(path, "hybridnav.test", 1),
    ):
        pass


def test_truncated_file_is_a_user_error(tmp_path: Path) -> None:
    path = tmp_path / "t.h5"
    with atomic_h5(path, "hybridnav.test", 1, PROV) as f:
        f.create_dataset("x", data=np.arange(100000))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    with pytest.raises(HybridNavError, match=r"t\.h5"), open_checked(path, "hybridnav.test", 1):
        pass


def test_trajectory_reader_rejects_damaged_layout(tmp_path: Path) -> None:
    from hybridnav.io.trajectory import SCHEMA, SCHEMA_VERSION, read_trajectory

    path = tmp_path / "trajectory.h5"
    with atomic_h5(path, SCHEMA, SCHEMA_VERSION, PROV) as f:
        f.create_group("events")
    with pytest.raises(HybridNavError, match=r"trajectory.h5: groups /events and /plans"):
        read_trajectory(path)
