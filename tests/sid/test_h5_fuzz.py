"""Seeded fuzz of the HDF5 reader: a ``.sid.h5`` with flipped bytes is read or rejected cleanly.

Every outcome must be a good read or a :class:`SIDFormatError` naming the file, through
``read_sid``, through ``fembs info`` / ``fembs convert`` (exit code 0 or 1, one line on stderr)
and through flexsim's model loader (a model or a ``ModelFileError``). Before the writer used
the checksummed HDF5 1.10 format, about one damaged file in ten ended in an h5py
``RuntimeError`` or ``KeyError`` traceback, and some crashed the HDF5 library.
"""

from __future__ import annotations

import numpy as np
import pytest

from cli.fembs import main as fembs_main
from fembs_py.sid import SID, SIDFormatError, read_sid, write_sid
from flexsim.errors import ModelFileError
from flexsim.model import load_model
from sid_helpers import modal_model, synthetic_sid

#: Number of damaged files, and every how many of them also goes through the CLI and
#: flexsim (those are slower: argument parsing, printing, the model loader).
N_FILES = 240
EVERY = 6


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> bytes:
    """A small complete file (2 nodes, 2 modes, surface, load cases, provenance, validation)."""
    path = tmp_path_factory.mktemp("pristine") / "body.sid.h5"
    write_sid(path, synthetic_sid(0, n_points=10, n_nodes=2, nq=2))
    return path.read_bytes()


def _damaged(data: bytes, rng: np.random.Generator) -> bytes:
    """``data`` with 1-3 bytes XOR-ed with a random nonzero value at random offsets."""
    b = bytearray(data)
    for offset in rng.integers(0, len(b), rng.integers(1, 4)):
        b[int(offset)] ^= int(rng.integers(1, 256))
    return bytes(b)


def test_flipped_bytes_read_or_raise_format_error(pristine, tmp_path, capsys):
    rng = np.random.default_rng(20261218)
    outcomes = {"read": 0, "rejected": 0}
    model = modal_model(tmp_path, "body.sid.h5")
    path = tmp_path / "body.sid.h5"
    for i in range(N_FILES):
        path.write_bytes(_damaged(pristine, rng))
        try:
            assert isinstance(read_sid(path), SID)
            outcomes["read"] += 1
            readable = True
        except SIDFormatError as exc:
            assert str(exc).startswith(f"{path}: "), exc
            outcomes["rejected"] += 1
            readable = False
        if i % EVERY:
            continue
        out = tmp_path / "copy.sid.h5"
        for argv in (["info", "--check", str(path)], ["convert", str(path), str(out)]):
            code = fembs_main(argv)
            err = capsys.readouterr().err
            if readable:
                assert code in (0, 1) and "error" not in err, (argv, err)  # 1: a failed --check
            else:
                assert code == 1 and err.startswith(f"fembs: error: {path}: "), (argv, err)
                assert err.count("\n") == 1, err
        if not readable:
            assert not out.exists()
        out.unlink(missing_ok=True)
        try:
            load_model(model)
            assert readable
        except ModelFileError as exc:
            assert not readable and "cannot read the SID file" in str(exc), exc
    # The checksums catch nearly every flip (measured: 1467 of 1500 over three seeds);
    # the rest fall on unused bytes. Both outcomes must occur for the test to mean anything.
    assert outcomes["rejected"] > 0.8 * N_FILES and outcomes["read"] > 0, outcomes


def test_damaged_object_is_named_not_called_missing(pristine, tmp_path):
    # A flipped byte in a checksummed object header: the link exists, the object does not open.
    import h5py

    path = tmp_path / "body.sid.h5"
    path.write_bytes(pristine)
    with h5py.File(path, "r") as f:
        address = h5py.h5o.get_info(f["body/Ke"].id).addr
    data = bytearray(pristine)
    data[address + 8] ^= 0xFF  # inside the header, before its checksum
    path.write_bytes(bytes(data))
    with pytest.raises(SIDFormatError, match=r"body\.sid\.h5: group 'body/Ke' cannot be read: the "
                                             r"file is damaged"):
        read_sid(path)


def test_flipped_data_byte_is_caught_by_the_checksum(pristine, tmp_path):
    # Without a checksum a flipped mantissa byte would silently change the stiffness.
    import h5py

    path = tmp_path / "body.sid.h5"
    path.write_bytes(pristine)
    with h5py.File(path, "r") as f:
        offset = f["body/Ke/m0"].id.get_chunk_info(0).byte_offset
    data = bytearray(pristine)
    data[offset + 3] ^= 0x10
    path.write_bytes(bytes(data))
    with pytest.raises(SIDFormatError, match=r"dataset 'body/Ke/m0' cannot be read: the file is "
                                             r"damaged"):
        read_sid(path)
