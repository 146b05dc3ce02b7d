"""The one in-memory motion type that every module of mocapfill speaks.

A :class:`Motion` is a take: point positions over time with NaN where a sample is missing.
It keeps positions in the units of the file they came from so that observed samples can be
written back bit for bit; methods that need metric scale ask for :meth:`Motion.scale_to_mm`.
Anything of the source file that must survive a write-back (parameters, analog channels,
events, residuals) lives in ``source``, an opaque object owned by the reader of that format.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

#: Kinds of point a file may hold. Only ``marker`` points are gap-filled: ``unlabelled``
#: points are unidentified trajectories, and the biomechanical outputs (angles, forces,
#: moments, powers) that Vicon stores as C3D points are not marker positions at all.
POINT_KINDS = ("marker", "unlabelled", "joint", "angle", "force", "moment", "power")
FILLABLE_KINDS = ("marker", "joint")

#: Millimetres per unit, for the length units motion files use.
MM_PER_UNIT = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}

#: The axes of a take as xarray holds it (:meth:`Motion.to_xarray`): pyomeca's ``Markers``
#: layout, homogeneous coordinates with a row of ones.
XARRAY_AXES = ("x", "y", "z", "ones")

#: What a conversion to another library's array says where that library is not installed.
NEEDS_NOTEBOOK = "Motion.{method} needs {package}, which mocapfill does not install itself: pip install 'mocapfill[notebook]'"


def normalise_units(text: str | None) -> str | None:
    """Map a file's unit string (``'mm'``, ``'Meters'``, ``'mete'``, ...) to a key of MM_PER_UNIT.

    Returns None when the string names no length unit we know, so that callers can say so.

    Examples
    --------
    >>> normalise_units("Meters"), normalise_units(" MM "), normalise_units("mete")
    ('m', 'mm', 'm')
    >>> normalise_units("furlongs") is None
    True
    """
    if text is None:
        return None
    t = str(text).strip().lower().rstrip(".")
    if t in ("mm", "millimeter", "millimeters", "millimetre", "millimetres"):
        return "mm"
    if t in ("cm", "centimeter", "centimeters", "centimetre", "centimetres"):
        return "cm"
    if t in ("m", "meter", "meters", "metre", "metres") or (len(t) >= 3 and "meters".startswith(t)):
        return "m"
    if t in ("in", "inch", "inches"):
        return "in"
    return None


def marker_name(label: str) -> str:
    """The marker name of a label, without a subject prefix: ``'Male:LSHO'`` gives ``'LSHO'``.

    Vicon and others prefix labels with the subject's name; models and users match markers
    by name, so matching ignores the prefix while files keep it.

    Examples
    --------
    >>> marker_name("Male:LSHO"), marker_name("RKNE")
    ('LSHO', 'RKNE')
    """
    return label.rsplit(":", 1)[-1].strip()


def is_unlabelled(label: str) -> bool:
    """Whether a label marks an unidentified trajectory (``*12``, ``''``, ``'*'``).

    Examples
    --------
    >>> is_unlabelled("*12"), is_unlabelled("Sub:*3"), is_unlabelled("LSHO")
    (True, True, False)
    """
    name = marker_name(label)
    return name == "" or name.startswith("*")


@dataclass(frozen=True)
class Motion:
    """A motion-capture take.

    positions: (frames, points, 3) float64, NaN for a missing sample (all three coordinates
        of a point are missing together).
    labels: one label per point, exactly as in the file (subject prefix kept).
    rate: frames per second.
    units: length unit of ``positions`` (a key of MM_PER_UNIT).
    kinds: one of POINT_KINDS per point.
    first_frame: number of the first frame in the source file (C3D and TRC count from 1 or
        from the capture's start), so that reports can name frames the way other tools do.
    source: what the reader of the source format needs to write the rest of the file back.
    info: free-form facts about the source (format, notes such as an assumed rate).

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.zeros((4, 2, 3)); pos[1:3, 0] = np.nan
    >>> take = Motion(pos, ("Sub:LSHO", "*1"), rate=100.0)
    >>> take.n_frames, take.n_points, take.duration, take.names, take.kinds
    (4, 2, 0.04, ('LSHO', '*1'), ('marker', 'unlabelled'))
    >>> take.missing[:, 0].tolist(), take.fillable.tolist()
    ([False, True, True, False], [True, False])
    >>> take.in_units("m").units, take.frames(1, 3).first_frame
    ('m', 2)
    >>> Motion(np.zeros((4, 2)), ("A", "B"), 100.0)
    Traceback (most recent call last):
    ...
    ValueError: positions must be (frames, points, 3), got (4, 2)
    """

    positions: np.ndarray
    labels: tuple[str, ...]
    rate: float
    units: str = "mm"
    kinds: tuple[str, ...] = ()
    first_frame: int = 1
    source: Any = field(default=None, compare=False, repr=False)
    info: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=np.float64)
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise ValueError(f"positions must be (frames, points, 3), got {pos.shape}")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "labels", tuple(str(x) for x in self.labels))
        if len(self.labels) != pos.shape[1]:
            raise ValueError(f"{len(self.labels)} labels for {pos.shape[1]} points")
        kinds = tuple(self.kinds) or tuple(
            "unlabelled" if is_unlabelled(lab) else "marker" for lab in self.labels
        )
        if len(kinds) != pos.shape[1] or any(k not in POINT_KINDS for k in kinds):
            raise ValueError(f"kinds must give one of {POINT_KINDS} per point")
        object.__setattr__(self, "kinds", kinds)
        if self.units not in MM_PER_UNIT:
            raise ValueError(f"unknown units {self.units!r}")
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f"frame rate must be positive, got {self.rate}")

    # --- shape -------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_points(self) -> int:
        return self.positions.shape[1]

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame's end (frames / rate)."""
        return self.n_frames / self.rate

    @property
    def names(self) -> tuple[str, ...]:
        """Marker names without subject prefixes, for matching."""
        return tuple(marker_name(lab) for lab in self.labels)

    # --- missing data ------------------------------------------------------------------
    @property
    def missing(self) -> np.ndarray:
        """(frames, points) bool: True where a sample is missing."""
        return np.isnan(self.positions).any(axis=2)

    @property
    def fillable(self) -> np.ndarray:
        """(points,) bool: points whose gaps fill methods may fill."""
        return np.array([k in FILLABLE_KINDS for k in self.kinds], dtype=bool)

    # --- identity ----------------------------------------------------------------------
    def fingerprint(self) -> str:
        """A SHA-256 (64 hex digits) of what makes this take this take: its labels, rate, units,
        first frame, frame count, which samples are missing and the observed samples' values.

        Files that describe a take sample by sample (``fill --uncertainty``'s σ file, and later
        per-gap decision files) record it, so that a file of another take with the same labels
        and length is refused instead of being read as if it were this one's. It is taken of the
        take as read, before any fill: a fill changes only missing samples, so the original
        file, read again, gives the same fingerprint. Kinds and ``source``/``info`` are left
        out: they are how a reader labelled the file, not the recording.

        Examples
        --------
        >>> import numpy as np
        >>> take = Motion(np.arange(12.0).reshape(2, 2, 3), ("A", "B"), 100.0)
        >>> take.fingerprint()[:16]
        '45217237718237ad'
        >>> take.with_positions(take.positions).fingerprint() == take.fingerprint()
        True
        >>> gappy = take.positions.copy(); gappy[1, 0] = np.nan
        >>> take.with_positions(gappy).fingerprint() == take.fingerprint()
        False
        """
        digest = hashlib.sha256(b"mocapfill take v1\0")
        head = {"labels": list(self.labels), "rate": float(self.rate).hex(), "units": self.units,
                "first_frame": int(self.first_frame), "shape": list(self.positions.shape)}
        digest.update(json.dumps(head, ensure_ascii=True, separators=(",", ":")).encode("ascii") + b"\0")
        missing = self.missing
        digest.update(np.packbits(missing).tobytes())
        digest.update(np.ascontiguousarray(self.positions[~missing], dtype="<f8").tobytes())
        return digest.hexdigest()

    # --- derived motions (copies, never views of self) ---------------------------------
    def with_positions(self, positions: np.ndarray) -> "Motion":
        """The same take with other positions (same shape), e.g. a filled or corrupted copy."""
        positions = np.array(positions, dtype=np.float64, copy=True)
        if positions.shape != self.positions.shape:
            raise ValueError(f"shape {positions.shape} differs from {self.positions.shape}")
        return replace(self, positions=positions)

    def scale_to_mm(self) -> float:
        """Millimetres per unit of ``positions``."""
        return MM_PER_UNIT[self.units]

    def in_units(self, units: str) -> "Motion":
        """A copy with positions converted to ``units`` (mm, cm, m or in)."""
        if units not in MM_PER_UNIT:
            raise ValueError(f"unknown units {units!r}")
        factor = MM_PER_UNIT[self.units] / MM_PER_UNIT[units]
        return replace(self, positions=self.positions * factor, units=units)

    def index_of(self, names: Iterable[str]) -> list[int]:
        """Point indices of marker ``names`` (prefix ignored on both sides).

        Raises KeyError listing every name that is not in the take.
        """
        lookup: dict[str, int] = {}
        for i, n in enumerate(self.names):
            lookup.setdefault(n.upper(), i)
        wanted = [marker_name(n) for n in names]
        absent = [n for n in wanted if n.upper() not in lookup]
        if absent:
            raise KeyError("not in the take: " + ", ".join(absent))
        return [lookup[n.upper()] for n in wanted]

    def select(self, indices: Sequence[int]) -> "Motion":
        """A copy holding only the points at ``indices`` (the source is dropped: a subset
        cannot be written back over the original file)."""
        idx = list(indices)
        return Motion(
            positions=self.positions[:, idx].copy(),
            labels=tuple(self.labels[i] for i in idx),
            rate=self.rate,
            units=self.units,
            kinds=tuple(self.kinds[i] for i in idx),
            first_frame=self.first_frame,
            info=dict(self.info),
        )

    def every(self, step: int) -> "Motion":
        """A copy of every ``step``-th frame from the first, at rate / step (source dropped, as
        for :meth:`frames`): the take as a slower system would have recorded it."""
        if step < 1:
            raise ValueError(f"step must be at least 1, not {step}")
        return Motion(
            positions=self.positions[::step].copy(),
            labels=self.labels,
            rate=self.rate / step,
            units=self.units,
            kinds=self.kinds,
            first_frame=self.first_frame,
            info=dict(self.info),
        )

    def frames(self, start: int, stop: int) -> "Motion":
        """A copy of frames [start, stop) (source dropped, as for :meth:`select`)."""
        return Motion(
            positions=self.positions[start:stop].copy(),
            labels=self.labels,
            rate=self.rate,
            units=self.units,
            kinds=self.kinds,
            first_frame=self.first_frame + start,
            info=dict(self.info),
        )

    # --- other libraries' arrays (the ``notebook`` extra: xarray, pandas) -------------------
    # xarray and pandas are optional (``pip install 'mocapfill[notebook]'``) and heavy, so they
    # are imported inside the methods that use them: this module is the bottom of every layer,
    # and a take is read, filled and written without either.
    def _seconds(self) -> np.ndarray:
        """(frames,) the time of each frame in seconds from the first (frame / rate), as pyomeca
        and the TRC and CSV files count it."""
        return np.arange(self.n_frames) / self.rate

    def to_xarray(self):
        """The take as an ``xarray.DataArray`` laid out as pyomeca's ``Markers``: named
        ``markers``, dims ``("axis", "channel", "time")``; axis ``x, y, z, ones`` (homogeneous
        coordinates, the ones row 1 throughout); a channel per point, named by its label as the
        file has it, its kind in the ``kind`` coordinate; time in seconds from the first frame.
        attrs: ``rate`` (Hz), ``units`` and, as pyomeca (ezc3d) counts them, from 0,
        ``first_frame`` and ``last_frame`` (this take's ``first_frame - 1`` and on). A missing
        sample is NaN in x, y and z. :meth:`from_xarray` gives the take back.

        Examples
        --------
        >>> from mocapfill import read_motion, sample_path
        >>> take = read_motion(sample_path()).frames(0, 4)
        >>> markers = take.to_xarray()
        >>> markers.name, markers.dims, markers.shape
        ('markers', ('axis', 'channel', 'time'), (4, 41, 4))
        >>> markers.axis.values.tolist(), markers.channel.values.tolist()[:2], markers.time.values.tolist()[:2]
        (['x', 'y', 'z', 'ones'], ['Male:LFWT', 'Male:RFWT'], [0.0, 0.008333333333333333])
        >>> markers.attrs
        {'first_frame': 0, 'last_frame': 3, 'rate': 120.0, 'units': 'mm'}
        >>> float(markers.sel(axis="z", channel="Male:LFWT", time=0)) == float(take.positions[0, 0, 2])
        True
        """
        try:
            import xarray as xr
        except ImportError as exc:
            raise ImportError(NEEDS_NOTEBOOK.format(method="to_xarray", package="xarray")) from exc
        data = np.ones((4, self.n_points, self.n_frames))
        data[:3] = self.positions.transpose(2, 1, 0)
        first = self.first_frame - 1
        return xr.DataArray(
            data, dims=("axis", "channel", "time"), name="markers",
            coords={"axis": list(XARRAY_AXES), "channel": list(self.labels), "time": self._seconds(),
                    "kind": ("channel", list(self.kinds))},
            attrs={"first_frame": first, "last_frame": first + self.n_frames - 1, "rate": float(self.rate),
                   "units": self.units},
        )

    @classmethod
    def from_xarray(cls, array) -> "Motion":
        """The take an ``xarray.DataArray`` in pyomeca's ``Markers`` layout holds (what
        :meth:`to_xarray` makes, or a ``pyomeca.Markers``): dims ``axis``, ``channel`` and
        ``time`` in any order, positions from axes x, y and z (ones ignored), labels from the
        channels, kinds from a ``kind`` coordinate where there is one; ``attrs["rate"]`` (Hz)
        is needed, ``attrs["units"]`` defaults to mm. The first frame is ``attrs["first_frame"]``
        (from 0, default 0) plus the frames before the first time: a slice of the array in
        time is the same slice of the take. What a file holds besides its points (a C3D's
        parameters and analog channels) is not in the array: a take from here is written as a
        new file.

        Examples
        --------
        >>> from mocapfill import read_motion, sample_path
        >>> take = read_motion(sample_path()).frames(0, 60)
        >>> back = Motion.from_xarray(take.to_xarray())
        >>> back.fingerprint() == take.fingerprint(), back.kinds == take.kinds
        (True, True)
        >>> Motion.from_xarray(take.to_xarray().isel(time=slice(20, 30))).fingerprint() == take.frames(20, 30).fingerprint()
        True
        >>> Motion.from_xarray(take.to_xarray().drop_vars("time").assign_attrs(rate=None))
        Traceback (most recent call last):
        ...
        ValueError: the array has no frame rate: set its attrs["rate"] (frames per second)
        """
        if set(array.dims) != {"axis", "channel", "time"}:
            raise ValueError(f"a take's array has dims axis, channel and time (pyomeca's Markers); "
                             f"this one has {', '.join(map(str, array.dims))}")
        array = array.transpose("time", "channel", "axis")
        axes = [str(a) for a in array["axis"].values] if "axis" in array.coords else []
        if not {"x", "y", "z"} <= set(axes):
            raise ValueError(f"the array's axis coordinate must name x, y and z; it has {axes or 'none'}")
        rate = array.attrs.get("rate")
        if rate is None:
            raise ValueError('the array has no frame rate: set its attrs["rate"] (frames per second)')
        rate = float(rate)
        units = normalise_units(array.attrs.get("units", "mm"))
        if units is None:
            raise ValueError(f"the array's units {array.attrs['units']!r} are no length unit mocapfill knows "
                             f"({', '.join(MM_PER_UNIT)})")
        skipped = 0
        if "time" in array.coords and array.sizes["time"]:
            time = np.asarray(array["time"].values, dtype=np.float64)
            skipped = int(round(time[0] * rate))
            if not np.allclose(time, (skipped + np.arange(time.size)) / rate, rtol=0.0, atol=1e-3 / rate):
                raise ValueError(f"the array's times are not one frame apart at {rate:g} Hz from {time[0]:g} s")
        kinds = tuple(str(k) for k in array["kind"].values) if "kind" in array.coords else ()
        return cls(
            positions=np.array(array.sel(axis=["x", "y", "z"]).values, dtype=np.float64),
            labels=tuple(str(c) for c in array["channel"].values),
            rate=rate, units=units, kinds=kinds,
            first_frame=int(array.attrs.get("first_frame", 0)) + 1 + skipped,
        )

    def to_pandas(self):
        """The take as a ``pandas.DataFrame``: a row per frame, indexed by time in seconds from
        the first frame (``time``, as :meth:`to_xarray` counts it), a column per point and axis
        (a ``(marker, axis)`` MultiIndex: the label as the file has it, then x, y, z), NaN where
        a sample is missing; ``attrs`` hold the rate (Hz), units and the first frame (from 0,
        as :meth:`to_xarray`'s).

        Examples
        --------
        >>> from mocapfill import read_motion, sample_path
        >>> frame = read_motion(sample_path()).frames(0, 60).to_pandas()
        >>> frame.shape, list(frame.columns.names), frame.columns[:2].tolist()
        ((60, 123), ['marker', 'axis'], [('Male:LFWT', 'x'), ('Male:LFWT', 'y')])
        >>> frame.index.name, frame.attrs["rate"], frame["Male:LFWT"].columns.tolist()
        ('time', 120.0, ['x', 'y', 'z'])
        """
        try:
            import pandas as pd
        except ImportError as exc:
            raise ImportError(NEEDS_NOTEBOOK.format(method="to_pandas", package="pandas")) from exc
        frame = pd.DataFrame(
            self.positions.reshape(self.n_frames, 3 * self.n_points).copy(),
            index=pd.Index(self._seconds(), name="time"),
            columns=pd.MultiIndex.from_product([list(self.labels), list(XARRAY_AXES[:3])], names=["marker", "axis"]),
        )
        frame.attrs.update(rate=float(self.rate), units=self.units, first_frame=self.first_frame - 1)
        return frame
