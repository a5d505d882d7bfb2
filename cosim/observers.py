"""What watches a co-simulation run: observers called once per communication step.

As in fmpy's master, the stepping loop (:func:`cosim.master.run_cosim`) only exchanges signals;
everything it records is an observer with one signature::

    step_finished(t, plant, measurement, outputs) -> None

called after the plant stepped, with ``t`` the simulated time at the end of the step [s], the
plant, its :class:`~cosim.plant.Measurement` after the step and the FMU's outputs of that sample
by name (the references the plant just tracked). An observer may also have ``finished(run)``,
called once with the :class:`~cosim.master.CosimRun` at the end. The built-in ones:
:class:`Recorder` (``log.csv``), :class:`FootstepLog` (touch-downs), :class:`JointLimitMonitor`.
Each keeps the previous sample it needs itself (the measurement at the start of the step, the
previous outputs), so the loop hands every observer the same four arguments.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from fmu_src.nonconvex_ismpc_fmu_ports import Foot, Phase

from .plant import Measurement


class Observer(Protocol):
    def step_finished(self, t: float, plant: Any, measurement: Measurement, outputs: dict[str, float]) -> None:
        """One communication step ended at ``t`` [s]: the plant's measurement, the FMU's outputs."""


#: log.csv's measured columns, in their order
MEASURED_NAMES = ("com_x", "com_y", "com_z", "com_vx", "com_vy", "zmp_x", "zmp_y", "lfoot_x", "lfoot_y", "lfoot_z",
                  "rfoot_x", "rfoot_y", "rfoot_z", "contact_left", "contact_right", "base_z")


def measured_values(m: Measurement) -> tuple[float, ...]:
    """The values of the measured columns (``MEASURED_NAMES``) [m, m/s, 0/1], as floats."""
    # tolist: the same values as Python floats, cheaper than indexing numpy arrays element by element
    cx, cy, cz = m.com_pos.tolist()
    vx, vy, _ = m.com_vel.tolist()
    zx, zy = m.zmp.tolist()
    lx, ly, lz = m.lfoot_pos.tolist()
    rx, ry, rz = m.rfoot_pos.tolist()
    return (cx, cy, cz, vx, vy, zx, zy, lx, ly, lz, rx, ry, rz, float(m.contact_left), float(m.contact_right),
            float(m.base_pos[2]))


def measured_row(m: Measurement) -> dict[str, float]:
    """The measured columns of ``log.csv`` [m, m/s, 0/1]."""
    return dict(zip(MEASURED_NAMES, measured_values(m)))


def dcm_prediction_error(m_next: Measurement, out: dict[str, float], eta: float) -> dict[str, float]:
    """How far the plant's DCM x_u = c + c_dot / eta at the end of a sample is from the gait
    generator's LIP prediction for it (its CoM references, integrated one sample from the measured
    state) [m]: the plant-model mismatch of that sample (a push shows up here too)."""
    ex, ey = _dcm_errors(m_next, out, eta)
    return {"dcm_err_x": ex, "dcm_err_y": ey}


def _dcm_errors(m_next: Measurement, out: dict[str, float], eta: float) -> tuple[float, float]:
    """``dcm_prediction_error``'s (x, y) values."""
    # on Python floats (the same IEEE operations as on numpy scalars, without creating them)
    cx, cy, _ = m_next.com_pos.tolist()
    vx, vy, _ = m_next.com_vel.tolist()
    return (cx + vx / eta - out["com_ref_x"] - out["com_ref_vx"] / eta,
            cy + vy / eta - out["com_ref_y"] - out["com_ref_vy"] / eta)


class Recorder:
    """Column store of the run, one row per sample, written as ``log.csv``: the sample's start
    time ``t`` [s] and the measurement there, the FMU's outputs of the sample and the DCM
    prediction error at its end.

    ``columns`` (name -> the column's values, floats, in the order the names first appeared) is
    complete whenever it is read. Rows with the names of the row before (every sample of a run) are
    kept as rows and moved into the columns when they are read: one tuple per sample instead of an
    append per value."""

    def __init__(self, initial: Measurement | None = None, sampling_time: float = 0.0, eta: float = 1.0) -> None:
        self._columns: dict[str, list[float]] = {}
        self._names: tuple[str, ...] = ()  # the names of the pending rows
        self._rows: list[tuple[float, ...]] = []  # rows not in the columns yet, values in _names order
        self._m, self._h, self._eta, self._k = initial, sampling_time, eta, 0
        # the outputs' names of the samples whose rows are built as tuples directly, and those rows'
        # names (None: the next sample goes through ``add``)
        self._out_names: tuple[str, ...] | None = None
        self._step_names: tuple[str, ...] | None = None

    @property
    def columns(self) -> dict[str, list[float]]:
        """Name -> the column's values (every row added so far)."""
        self._flush()
        return self._columns

    def step_finished(self, t: float, plant: Any, measurement: Measurement, outputs: dict[str, float]) -> None:
        if self._m is None:
            raise ValueError("Recorder: recording steps needs the initial measurement (Recorder(initial, h, eta))")
        start = self._k * self._h  # as the loop counts it (t - h would round differently)
        out_names = tuple(outputs)
        if out_names == self._out_names and self._names is self._step_names:
            # the row ``add`` would build from the merged dictionary, as one tuple (no dictionary of ~100
            # names per sample): the outputs have the names of the sample before, whose row showed that
            # none of them is a measured or a DCM column's (each name is a column of its own, in order)
            ex, ey = _dcm_errors(measurement, outputs, self._eta)
            self._rows.append((start, *measured_values(self._m), *map(float, outputs.values()), ex, ey))
        else:
            self.add({"t": start, **measured_row(self._m), **outputs,
                      **dcm_prediction_error(measurement, outputs, self._eta)})
            separate = ("t", *MEASURED_NAMES, *out_names, "dcm_err_x", "dcm_err_y") == self._names
            self._out_names, self._step_names = (out_names, self._names) if separate else (None, None)
        self._m, self._k = measurement, self._k + 1

    def add(self, row: dict[str, float]) -> None:
        """Add a row: each value, as a float, to the column of its name (a new name starts a column)."""
        values = tuple(map(float, row.values()))
        names = tuple(row)
        if names != self._names:
            self._flush()
            self._names = names
        self._rows.append(values)

    def _flush(self) -> None:
        """Move the pending rows into the columns (column by column, in row order)."""
        if not self._rows:
            return
        cols = self._columns
        for name, values in zip(self._names, zip(*self._rows)):
            col = cols.get(name)
            if col is None:
                cols[name] = list(values)
            else:
                col.extend(values)
        self._rows = []

    def array(self, name: str) -> np.ndarray:
        return np.asarray(self.columns.get(name, []), dtype=float)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()), []))

    def write_csv(self, path: Path) -> None:
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names]) if names else np.zeros((0, 0))
        np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.9g")


@dataclass
class Footstep:
    t: float  # touch-down time [s]
    x: float  # commanded footstep [m]
    y: float
    foot: str
    region_kind: int  # RegionKind of the sub-region in the QP at touch-down (selected or fallback's)
    fallback_qp: int  # FallbackQP of the QP that gave it (docs/fmu.md)
    measured: tuple[float, float]  # where the plant's sole actually is [m]
    adapted: bool = False  # its single support was shortened by the step-timing adaptation


class FootstepLog:
    """Touch-downs: a sample whose phase goes from single to double support lands the previous
    sample's next footstep; it is logged at the sample's start with the sole's measured position
    there."""

    def __init__(self, initial: Measurement | None = None, sampling_time: float = 0.0) -> None:
        self.footsteps: list[Footstep] = []
        self._m, self._h, self._k = initial, sampling_time, 0
        self._prev: dict[str, float] | None = None

    def step_finished(self, t: float, plant: Any, measurement: Measurement, outputs: dict[str, float]) -> None:
        prev, m = self._prev, self._m
        if prev is not None and prev["phase"] == Phase.single and outputs["phase"] == Phase.double:
            swing = "right" if prev["support_foot"] == Foot.left else "left"
            sole = m.rfoot_pos if swing == "right" else m.lfoot_pos
            self.footsteps.append(Footstep(self._k * self._h, prev["next_footstep_x"], prev["next_footstep_y"], swing,
                                           int(prev["used_region_kind"]), int(prev["fallback_qp"]),
                                           (float(sole[0]), float(sole[1])), prev["timing_adapted"] == 1))
        self._prev, self._m, self._k = outputs, measurement, self._k + 1


class JointLimitMonitor:
    """The largest joint-limit excess [rad] until a fall, its DoF and when [s]
    (``plant.joint_limit_violation()``; an upright robot only, like the obstacle clearance)."""

    def __init__(self) -> None:
        self.worst: tuple[float, str, float | None] = (0.0, "", None)

    def step_finished(self, t: float, plant: Any, measurement: Measurement, outputs: dict[str, float]) -> None:
        if not plant.fallen:
            excess, dof = plant.joint_limit_violation()
            if excess > self.worst[0]:
                self.worst = (excess, dof, t)
