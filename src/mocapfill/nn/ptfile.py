"""Reading the files ``torch.save`` writes, without torch: plain types, and numpy arrays for tensors.

The model files (:mod:`mocapfill.nn.modelfile`, :mod:`mocapfill.nn.bidir`) are ``torch.save``
dictionaries of plain types and tensors. A fill only reads them, and importing torch to do so
cost about 2 s of a short take's fill (issue #42), four times the rest of reading and running
the networks. This module reads them with the standard library's ``zipfile`` and ``pickle`` and
numpy.

Why not a library: the one torch-free reader found on PyPI (``ptloader``, 2026) is a few
kilobytes from a single author with no record yet, its refusals are its own, and this code sits
where a file of unknown origin is opened: the allow-list below is the whole of what it trusts,
and it is short enough to read. safetensors reads its own format, not ``torch.save``'s.

The format (PyTorch 1.6 and later; mocapfill has always written it): a zip archive of one
folder ``<name>/`` holding ``data.pkl``, a pickle of the saved object, ``byteorder`` (``little``
or ``big``; little where absent) and one record ``data/<key>`` per storage, its raw bytes. In
the pickle a storage is a persistent id ``('storage', torch.<Type>Storage, key, location,
numel)`` and a tensor ``torch._utils._rebuild_tensor_v2(storage, storage_offset, size, stride,
requires_grad, backward_hooks[, metadata])``: here an array of ``size`` read from the storage at
``storage_offset`` with ``stride`` (in elements), copied (tensors sharing a storage become arrays
that do not). Every location is read onto the CPU, as ``torch.load(map_location="cpu")`` does.

What is refused (:class:`PtFileError`): any global but ``collections.OrderedDict``, the tensor
rebuild and the storage types numpy holds (float 16/32/64, signed 8-64 bit, uint8, bool; not
bfloat16 nor complex), so that a crafted pickle cannot call anything; a storage record that is
missing, compressed (``torch.save`` stores them: a compressed one could be a zip bomb) or not
``numel`` elements long; a tensor that reaches outside its storage; the archive layouts before
1.6. ``torch.load(weights_only=True)`` allows a little more (sets, ``torch.Size``, devices,
parameters, ...): nothing a mocapfill file holds.

Examples
--------
>>> import io, tempfile, torch
>>> from pathlib import Path
>>> path = Path(tempfile.mkdtemp()) / "w.pt"
>>> w = torch.arange(6.0).reshape(2, 3)
>>> torch.save({"w": w.t(), "row": w[1], "n": 3}, path)  # a transposed view, a slice of one storage
>>> with open(path, "rb") as fh:
...     read = read_torch_file(fh)
>>> read["w"].tolist(), read["row"].tolist(), read["n"], read["w"].dtype
([[0.0, 3.0], [1.0, 4.0], [2.0, 5.0]], [3.0, 4.0, 5.0], 3, dtype('float32'))
>>> read_torch_file(io.BytesIO(b"not a zip archive"))
Traceback (most recent call last):
...
mocapfill.nn.ptfile.PtFileError: not a torch.save zip archive
"""

from __future__ import annotations

import pickle
import sys
import zipfile
from collections import OrderedDict
from typing import BinaryIO, NamedTuple

import numpy as np

#: The storage types numpy holds, by the name ``torch.save`` pickles them under (``torch.<name>``).
STORAGE_DTYPES = {
    "FloatStorage": "f4", "DoubleStorage": "f8", "HalfStorage": "f2",
    "LongStorage": "i8", "IntStorage": "i4", "ShortStorage": "i2", "CharStorage": "i1",
    "ByteStorage": "u1", "BoolStorage": "?",
}


class PtFileError(ValueError):
    """A file this reader refuses: not a ``torch.save`` zip archive, damaged, or holding more
    than plain types and tensors.

    Examples
    --------
    >>> issubclass(PtFileError, ValueError)
    True
    """


class _StorageType(NamedTuple):
    """What a ``torch.<Type>Storage`` global reads as: its element type. A named tuple: neither
    callable nor open to pickle's BUILD, so the pickle can do nothing with it but name a storage."""
    name: str
    dtype: str


class _Storage(NamedTuple):
    """A storage's elements (1-D), as the persistent id that names it reads."""
    data: np.ndarray


def _rebuild_tensor(storage, storage_offset, size, stride, requires_grad, backward_hooks, metadata=None):
    """``torch._utils._rebuild_tensor_v2``: the array of ``size`` at ``storage_offset`` with
    ``stride`` (elements) in ``storage``, checked to lie inside it, as a new C-ordered array."""
    if not isinstance(storage, _Storage):
        raise PtFileError("a tensor without a storage")
    if not (isinstance(size, tuple) and isinstance(stride, tuple) and len(size) == len(stride)):
        raise PtFileError("a tensor's size and stride do not match")
    numbers = (storage_offset, *size, *stride)
    if any(isinstance(n, bool) or not isinstance(n, int) or n < 0 for n in numbers):
        raise PtFileError("a tensor's size, stride or offset is not a count")
    if not isinstance(requires_grad, bool) or not isinstance(backward_hooks, dict):
        raise PtFileError("a tensor's flags are damaged")
    data = storage.data
    if 0 in size:
        return np.zeros(size, data.dtype)
    last = storage_offset + sum((n - 1) * s for n, s in zip(size, stride))
    if last >= data.size:
        raise PtFileError(f"a tensor reaches element {last} of a storage of {data.size}")
    view = np.lib.stride_tricks.as_strided(data[storage_offset:], shape=size,
                                           strides=tuple(s * data.itemsize for s in stride), writeable=False)
    return np.array(view, order="C")


class _Unpickler(pickle.Unpickler):
    """pickle's unpickler with every global refused but the allow-list, and storages read from the archive."""

    def __init__(self, fh, archive: zipfile.ZipFile, prefix: str, byteorder: str) -> None:
        super().__init__(fh)
        self.archive, self.prefix, self.byteorder = archive, prefix, byteorder
        self.storages: dict[str, _Storage] = {}

    def find_class(self, module: str, name: str):
        if module == "collections" and name == "OrderedDict":
            return OrderedDict
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            return _rebuild_tensor
        if module == "torch" and name in STORAGE_DTYPES:
            return _StorageType(name, STORAGE_DTYPES[name])
        raise PtFileError(f"refused: the file calls {module}.{name}")

    def persistent_load(self, pid):
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"):
            raise PtFileError("a persistent id that is not a storage")
        _, kind, key, _location, numel = pid
        if not isinstance(kind, _StorageType) or not isinstance(key, str) \
                or isinstance(numel, bool) or not isinstance(numel, int) or numel < 0:
            raise PtFileError("a damaged storage id")
        if key not in self.storages:
            native = np.dtype(kind.dtype)
            dtype = native if self.byteorder == sys.byteorder else native.newbyteorder()
            try:
                info = self.archive.getinfo(f"{self.prefix}data/{key}")
            except KeyError:
                raise PtFileError(f"storage {key} is missing") from None
            if info.compress_type != zipfile.ZIP_STORED or info.file_size != numel * dtype.itemsize:
                raise PtFileError(f"storage {key} is not {numel} elements of {kind.name}")
            data = np.frombuffer(self.archive.read(info), dtype)
            self.storages[key] = _Storage(data if dtype is native else data.astype(native))
        storage = self.storages[key]
        if storage.data.dtype.kind != np.dtype(kind.dtype).kind or storage.data.size != numel:
            raise PtFileError(f"storage {key} is named twice, differently")
        return storage


def read_torch_file(fh: BinaryIO) -> object:
    """The object ``torch.save`` wrote to the file ``fh`` (open for reading, binary), its
    tensors numpy arrays; :class:`PtFileError` if it is not one this reader takes (see the
    module's docstring), or whatever ``zipfile`` and ``pickle`` raise for a damaged one.

    Examples
    --------
    >>> import io, pickle, zipfile
    >>> buffer = io.BytesIO()
    >>> with zipfile.ZipFile(buffer, "w") as z:  # a crafted archive: its pickle calls os.system
    ...     z.writestr("x/data.pkl", b"cos\\nsystem\\n(S'echo crafted'\\ntR.")
    >>> read_torch_file(buffer)
    Traceback (most recent call last):
    ...
    mocapfill.nn.ptfile.PtFileError: refused: the file calls os.system
    """
    try:
        archive = zipfile.ZipFile(fh)
    except zipfile.BadZipFile:
        raise PtFileError("not a torch.save zip archive") from None
    with archive:
        names = archive.namelist()
        prefix = names[0].split("/", 1)[0] + "/" if names and "/" in names[0] else ""
        if not prefix or f"{prefix}data.pkl" not in names:
            raise PtFileError("a zip archive without a torch.save pickle")
        if archive.getinfo(f"{prefix}data.pkl").compress_type != zipfile.ZIP_STORED:
            raise PtFileError("a compressed pickle (torch.save stores it)")
        byteorder = archive.read(f"{prefix}byteorder").decode("ascii", "replace") \
            if f"{prefix}byteorder" in names else "little"
        if byteorder not in ("little", "big"):
            raise PtFileError(f"byte order {byteorder[:20]!r}")
        with archive.open(f"{prefix}data.pkl") as pkl:
            return _Unpickler(pkl, archive, prefix, byteorder).load()
