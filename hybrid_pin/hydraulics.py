"""Hydraulic outputs of the described cylinders: chamber pressure, flow, power, relief.

One owner of "what a cylinder's force and stroke rate mean in oil": :func:`cylinders` reads
the cylinders of a robot from its URDF records (``<hp:cylinder>``, written for each
``cylinders:`` entry of a description, so a URDF loaded without its YAML knows them), and
:func:`compute_hydraulics` turns the generalised forces and rates of the actuated strokes into
the designer's quantities. Everything is SI inside (Pa, m³/s, W); the CLI reports bar, L/min
and kW (:data:`PA_PER_BAR`, :data:`M3S_PER_LPM`, :data:`W_PER_KW`).

==============  =================================================================================
symbol          meaning
==============  =================================================================================
F               force of the cylinder = τ of its stroke joint [N]; F > 0 pushes (extends)
v               stroke rate = u̇ of its stroke joint [m/s]; v > 0 extends
A_bore          π bore² / 4, the piston [m²]
A_annulus       π (bore² − rod²) / 4, the ring around the rod [m²]
chamber         the pressurised chamber: ``bore`` when F ≥ 0 (pushing), ``rod`` when F < 0
p               its pressure [Pa], ≥ 0: F / A_bore pushing, −F / A_annulus pulling (no back
                pressure: the other chamber is at tank pressure 0)
filling         the chamber the valve fills: ``bore`` when v ≥ 0 (extending), ``rod`` when v < 0
Q               the flow the valve must supply [m³/s], ≥ 0: A_bore v extending, A_annulus |v|
                retracting
P               hydraulic power into the pressurised chamber [W]: p × (its inflow, signed)
                = F v for this ideal cylinder; > 0 the oil drives the load, < 0 the load drives
                the oil out (an overrunning load, lowering a boom: the valve throttles it). When
                the pressurised and the filling chambers differ (P < 0) the pump's own power is
                set by the circuit (counterbalance valve), not by this ideal model.
relief          ``p > relief_pressure`` (equivalently F outside [−pull, push] of
                :func:`hybrid_pin.actuators.effort_bounds`)
==============  =================================================================================

A cylinder whose stroke joint is not actuated (not in u) has no force in τ_u: it is listed by
:func:`cylinders` but left out of :func:`compute_hydraulics`.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

import numpy as np

from hybrid_pin.exceptions import MissingReferenceError, SpecError
from hybrid_pin.model_data import ModelData
from hybrid_pin.spec.hydraulic import cylinder_areas

__all__ = ["Cylinder", "CylinderState", "cylinders", "compute_hydraulics", "peak_pressures",
           "hydraulics_csv", "hydraulics_peaks", "oil_column_stiffness",
           "PA_PER_BAR", "M3S_PER_LPM", "W_PER_KW", "BULK_MODULUS"]

#: pascal per bar [Pa/bar]
PA_PER_BAR = 1.0e5
#: cubic metres per second in one litre per minute [(m³/s)/(L/min)]
M3S_PER_LPM = 1.0e-3 / 60.0
#: watt per kilowatt [W/kW]
W_PER_KW = 1.0e3
#: bulk modulus β of mineral hydraulic oil free of air [Pa] (1.4-1.8 GPa in the data sheets;
#: hoses and entrained air lower the effective value: give a measured β where known)
BULK_MODULUS = 1.4e9


@dataclass(frozen=True)
class Cylinder:
    """A described hydraulic cylinder of a robot (SI units).

    Attributes:
        name: the cylinder's name; loop: its loop; joint: its stroke joint (τ > 0 extends).
        u_index: index of ``joint`` in u (None if the stroke is not actuated).
        bore, rod: diameters [m]; area_bore, area_annulus: [m²].
        relief_pressure: [Pa]; push, pull: force limits (magnitudes) [N].
        dead_volume_bore, dead_volume_rod: [m³].
    """

    name: str
    loop: str
    joint: str
    u_index: int | None
    bore: float
    rod: float
    area_bore: float
    area_annulus: float
    relief_pressure: float
    push: float
    pull: float
    dead_volume_bore: float
    dead_volume_rod: float


@dataclass(frozen=True)
class CylinderState:
    """The hydraulic state of one cylinder at N samples (arrays of shape (N,)).

    Attributes:
        cylinder: the cylinder.
        force: F [N]; rate: v [m/s].
        chamber: ``"bore"`` or ``"rod"``, the pressurised chamber; pressure: p [Pa].
        filling: ``"bore"`` or ``"rod"``, the chamber the valve fills; flow: Q [m³/s].
        power: P [W]; relief_exceeded: p > relief.
    """

    cylinder: Cylinder
    force: np.ndarray
    rate: np.ndarray
    chamber: np.ndarray
    pressure: np.ndarray
    filling: np.ndarray
    flow: np.ndarray
    power: np.ndarray
    relief_exceeded: np.ndarray


def cylinders(robot: ModelData) -> tuple[Cylinder, ...]:
    """The described cylinders of ``robot`` (from its URDF's ``<hp:cylinder>`` records), in
    file order; empty for an arm with hand-written loops only."""
    out = []
    for rec in robot.records.cylinders:
        a_bore, a_ring = cylinder_areas(rec.bore, rec.rod)
        k = robot.u_names.index(rec.joint) if rec.joint in robot.u_names else None
        out.append(Cylinder(rec.name, rec.loop, rec.joint, k, rec.bore, rec.rod, a_bore, a_ring,
                            rec.relief_pressure, rec.push, rec.pull, rec.dead_volume_bore,
                            rec.dead_volume_rod))
    return tuple(out)


def _rows(x: np.ndarray, n: int, what: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n:
        raise ValueError(f"{what}: expected shape (n,) or (N, n) with n = {n}, got "
                         f"{np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: NaN or inf entries")
    return arr


def compute_hydraulics(robot: ModelData, tau_u: np.ndarray,
                       du: np.ndarray | None = None) -> tuple[CylinderState, ...]:
    """Pressure, flow, power and relief of every actuated cylinder (symbols: module docstring).

    Args:
        robot: the hybrid model.
        tau_u: (n,) or (N, n) generalised forces of u [N m or N], order of ``robot.u_names``
            (from the inverse dynamics or the statics).
        du: (n,) or (N, n) rates u̇ [rad/s or m/s], same shape; None: at rest (Q = P = 0).

    Returns:
        One :class:`CylinderState` per cylinder whose stroke is actuated, arrays of shape (N,)
        (N = 1 for one state).

    Raises:
        ValueError: a shape other than (n,) or (N, n), NaN or inf entries, or ``du`` of
            another shape than ``tau_u``.
    """
    n = len(robot.u_names)
    tau = _rows(tau_u, n, "tau_u")
    rate_all = np.zeros_like(tau) if du is None else _rows(du, n, "du")
    if rate_all.shape != tau.shape:
        raise ValueError(f"du: expected the shape of tau_u {tau.shape}, got {rate_all.shape}")
    out = []
    for cyl in cylinders(robot):
        if cyl.u_index is None:
            continue
        force, rate = tau[:, cyl.u_index].copy(), rate_all[:, cyl.u_index].copy()
        pushing, extending = force >= 0.0, rate >= 0.0
        pressure = np.where(pushing, force / cyl.area_bore, -force / cyl.area_annulus)
        flow = np.where(extending, cyl.area_bore * rate, -cyl.area_annulus * rate)
        inflow = np.where(pushing, cyl.area_bore * rate, -cyl.area_annulus * rate)
        out.append(CylinderState(
            cyl, force, rate, np.where(pushing, "bore", "rod"), pressure,
            np.where(extending, "bore", "rod"), flow, pressure * inflow,
            pressure > cyl.relief_pressure))
    return tuple(out)


def peak_pressures(robot: ModelData, tau_u: np.ndarray) -> dict[str, float]:
    """Largest chamber pressure [Pa] of each actuated cylinder over the rows of ``tau_u``
    ((n,) or (N, n) [N m or N]), by cylinder name: the metric ``peak_pressure:<cylinder>``."""
    return {st.cylinder.name: float(np.max(st.pressure))
            for st in compute_hydraulics(robot, tau_u)}


def hydraulics_csv(states: tuple[CylinderState, ...], index_header: str, index: np.ndarray,
                   with_flow: bool = True) -> str:
    """CSV text of :func:`compute_hydraulics` in designer units, one row per sample.

    Columns: ``index_header`` (e.g. ``pose [-]`` or ``t [s]``), then per cylinder C
    ``C chamber`` (bore/rod), ``C pressure [bar]``, ``C relief exceeded`` (0/1) and, with
    ``with_flow``, ``C filling`` (bore/rod), ``C flow [L/min]``, ``C power [kW]``.
    """
    header = [index_header]
    for st in states:
        c = st.cylinder.name
        header += [f"{c} chamber", f"{c} pressure [bar]", f"{c} relief exceeded"]
        if with_flow:
            header += [f"{c} filling", f"{c} flow [L/min]", f"{c} power [kW]"]
    buf = io.StringIO(newline="")
    writer = csv.writer(buf)
    writer.writerow(header)
    for i, x in enumerate(np.asarray(index, dtype=float)):
        row: list[str] = [repr(float(x))]
        for st in states:
            row += [str(st.chamber[i]), repr(float(st.pressure[i] / PA_PER_BAR)),
                    str(int(st.relief_exceeded[i]))]
            if with_flow:
                row += [str(st.filling[i]), repr(float(st.flow[i] / M3S_PER_LPM)),
                        repr(float(st.power[i] / W_PER_KW))]
        writer.writerow(row)
    return buf.getvalue()


def hydraulics_peaks(states: tuple[CylinderState, ...], index: np.ndarray,
                     with_flow: bool = True) -> dict[str, dict[str, object]]:
    """Per cylinder, in designer units: the largest pressure [bar], its chamber and sample
    (``index`` value), the relief [bar] and whether it is exceeded anywhere; with
    ``with_flow`` the largest flow [L/min] and the extreme powers [kW]."""
    index = np.asarray(index, dtype=float)
    out: dict[str, dict[str, object]] = {}
    for st in states:
        k = int(np.argmax(st.pressure))
        peak: dict[str, object] = {
            "max_pressure_bar": float(st.pressure[k] / PA_PER_BAR),
            "chamber_at_max": str(st.chamber[k]), "at": float(index[k]),
            "relief_bar": st.cylinder.relief_pressure / PA_PER_BAR,
            "exceeds_relief": bool(st.relief_exceeded.any())}
        if with_flow:
            peak.update(max_flow_lpm=float(np.max(st.flow) / M3S_PER_LPM),
                        max_power_kw=float(np.max(st.power) / W_PER_KW),
                        min_power_kw=float(np.min(st.power) / W_PER_KW))
        out[st.cylinder.name] = peak
    return out


def oil_column_stiffness(robot: ModelData, joint: str, stroke: float,
                         bulk_modulus: float = BULK_MODULUS) -> float:
    """Stiffness k [N/m] of a described cylinder with both chambers shut at stroke q [m].

    Each trapped oil column is a spring β A² / V: k = β (A_bore² / V_bore + A_annulus² / V_rod)
    with V_bore = A_bore q + dead_volume_bore and V_rod = A_annulus (q_max − q) +
    dead_volume_rod, q_max the stroke joint's upper limit (the cylinder's stroke). Linear about
    q: valid for strokes small against the oil columns.

    Raises:
        MissingReferenceError: ``joint`` is not the stroke joint of a described cylinder.
        SpecError: ``bulk_modulus`` not a finite number > 0, or a chamber holds no oil at q
            (q at an end of the stroke without a dead volume: the column would be rigid).
    """
    cyls = {c.joint: c for c in cylinders(robot)}
    if joint not in cyls:
        raise MissingReferenceError("--hold", joint, sorted(cyls))
    if not (np.isfinite(bulk_modulus) and bulk_modulus > 0.0):
        raise SpecError(f"--hold {joint}", bulk_modulus, "a bulk modulus β > 0 [Pa]")
    c = cyls[joint]
    q_max = float(robot.model.upperPositionLimit[robot.model.joints[
        robot.model.getJointId(joint)].idx_q])
    v_bore = c.area_bore * stroke + c.dead_volume_bore
    v_rod = c.area_annulus * (q_max - stroke) + c.dead_volume_rod
    if not (v_bore > 0.0 and v_rod > 0.0):
        raise SpecError(f"--hold {joint}", stroke, f"a stroke with oil in both chambers (bore "
                        f"{v_bore:.3g} m³, rod {v_rod:.3g} m³): give the cylinder's dead_volume")
    return bulk_modulus * (c.area_bore**2 / v_bore + c.area_annulus**2 / v_rod)
