"""Writers of realistic tracker exports, for the format tests and benchmarks.

Each writes what the system's own exporter writes (header rows, units, gaps as blank
cells or QTM's zeros), from positions in metres; the readers must give the points back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

UNIT_SCALE = {"m": 1.0, "mm": 1000.0, "cm": 100.0}
MOTIVE_UNITS = {"m": "Meters", "mm": "Millimeters", "cm": "Centimeters"}


def _cells(values: np.ndarray, digits: int = 6) -> list[str]:
    return ["" if not np.isfinite(v) else f"{v:.{digits}f}" for v in values]


def write_motive(
    path: Path,
    times: np.ndarray,
    markers: dict[str, np.ndarray],
    unit: str = "mm",
    rigid: dict[str, np.ndarray] | None = None,
) -> None:
    """Motive 1.23 CSV: markers (and rigid bodies: quaternion rotation then position)."""
    scale = UNIT_SCALE[unit]
    rigid = rigid or {}
    types, names, ids, kinds, axes = (
        ["", "Type"],
        ["", "Name"],
        ["", "ID"],
        ["", ""],
        ["Frame", "Time (Seconds)"],
    )
    for k, name in enumerate(rigid):
        for kind, letters in (("Rotation", "XYZW"), ("Position", "XYZ")):
            for a in letters:
                types.append("Rigid Body")
                names.append(name)
                ids.append(f"{k + 1}")
                kinds.append(kind)
                axes.append(a)
        types.append("Rigid Body")
        names.append(name)
        ids.append(f"{k + 1}")
        kinds.append("Mean Marker Error")
        axes.append("")
    for k, name in enumerate(markers):
        for a in "XYZ":
            types.append("Marker")
            names.append(name)
            ids.append(f"M{k}")
            kinds.append("Position")
            axes.append(a)
    lines = [
        "Format Version,1.23,Take Name,take,Take Notes,,Capture Frame Rate,100.000000,"
        "Export Frame Rate,100.000000,Capture Start Time,2026-12-15 01.00.00.000 AM,"
        f"Total Frames in Take,{len(times)},Total Exported Frames,{len(times)},"
        f"Rotation Type,Quaternion,Length Units,{MOTIVE_UNITS[unit]},Coordinate Space,Global",
        "",
        ",".join(types),
        ",".join(names),
        ",".join(ids),
        ",".join(kinds),
        ",".join(axes),
    ]
    for i, t in enumerate(times):
        row = [str(i), f"{t:.6f}"]
        for pose in rigid.values():
            quat, pos = pose[i, 3:7], pose[i, :3] * scale
            row += _cells(quat, 9) + _cells(pos) + ["0.000100"]
        for pts in markers.values():
            row += _cells(pts[i] * scale)
        lines.append(",".join(row))
    path.write_text("\n".join(lines) + "\n")


def write_vicon(path: Path, markers: dict[str, np.ndarray], rate: float = 100.0) -> None:
    """Nexus CSV with a Devices block first, then Trajectories (mm)."""
    names = list(markers)
    n = len(next(iter(markers.values())))
    lines = [
        "Devices",
        "1000",
        ",,Force Plate 1 - Force,,",
        "Frame,Sub Frame,Fx,Fy,Fz",
        ",,N,N,N",
        "1,0,0.1,0.2,0.3",
        "1,1,0.1,0.2,0.3",
        "",
        "Trajectories",
        f"{rate:g}",
        ",," + ",".join(f"Robot:{m},," for m in names),
        "Frame,Sub Frame" + ",X,Y,Z" * len(names),
        ",," + ",".join(["mm"] * 3 * len(names)),
    ]
    for i in range(n):
        row = [str(i + 1), "0"]
        for m in names:
            row += _cells(markers[m][i] * 1000.0)
        lines.append(",".join(row))
    path.write_text("\r\n".join(lines) + "\r\n")


def write_qtm(path: Path, times: np.ndarray, markers: dict[str, np.ndarray]) -> None:
    """QTM 3D TSV (mm) with the Frame/Time column row; gaps as QTM's 0.000."""
    names = list(markers)
    head = [
        f"NO_OF_FRAMES\t{len(times)}",
        "NO_OF_CAMERAS\t8",
        f"NO_OF_MARKERS\t{len(names)}",
        "FREQUENCY\t100",
        "NO_OF_ANALOG\t0",
        "ANALOG_FREQUENCY\t0",
        "DESCRIPTION\t--",
        "TIME_STAMP\t2026-12-15, 01:00:00.000\t1234.5",
        "DATA_INCLUDED\t3D",
        "MARKER_NAMES\t" + "\t".join(names),
        "TRAJECTORY_TYPES\t" + "\t".join(["Measured"] * len(names)),
        "Frame\tTime\t" + "\t".join(f"{m} {a}" for m in names for a in "XYZ"),
    ]
    lines = list(head)
    for i, t in enumerate(times):
        row = [str(i + 1), f"{t:.5f}"]
        for m in names:
            p = markers[m][i]
            row += ["0.000"] * 3 if not np.isfinite(p).all() else [f"{v * 1000:.6f}" for v in p]
        lines.append("\t".join(row))
    path.write_text("\n".join(lines) + "\n")


def write_trc(
    path: Path, times: np.ndarray, markers: dict[str, np.ndarray], unit: str = "mm"
) -> None:
    """OpenSim TRC 4 (X/Y/Z)."""
    names = list(markers)
    scale = UNIT_SCALE[unit]
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"100.00\t100.00\t{len(times)}\t{len(names)}\t{unit}\t100.00\t1\t{len(times)}",
        "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names),
        "\t\t" + "\t".join(f"X{k + 1}\tY{k + 1}\tZ{k + 1}" for k in range(len(names))),
        "",
    ]
    for i, t in enumerate(times):
        row = [str(i + 1), f"{t:.5f}"]
        for m in names:
            row += _cells(markers[m][i] * scale)
        lines.append("\t".join(row))
    path.write_text("\n".join(lines) + "\n")


def write_c3d(
    path: Path, markers: dict[str, np.ndarray], rate: float = 100.0, unit: str = "mm"
) -> None:
    """C3D by ezc3d (float storage); gaps written as NaN (ezc3d's residual -1)."""
    import ezc3d

    c3d = ezc3d.c3d()
    names = list(markers)
    n = len(next(iter(markers.values())))
    data = np.zeros((4, len(names), n))
    for k, m in enumerate(names):
        data[:3, k, :] = (markers[m] * UNIT_SCALE[unit]).T
        data[3, k, :] = 1.0
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    c3d["data"]["points"] = data
    c3d.add_parameter("POINT", "UNITS", unit)
    c3d.write(str(path))


def write_parquet(
    path: Path, times: np.ndarray, points: np.ndarray, unit: str = "m", feather: bool = False
) -> None:
    """t, x, y, z columns, unit in the schema metadata."""
    import pyarrow as pa
    import pyarrow.feather as pf
    import pyarrow.parquet as pq

    table = pa.table(
        {
            "t": times,
            "x": points[:, 0] * UNIT_SCALE[unit],
            "y": points[:, 1] * UNIT_SCALE[unit],
            "z": points[:, 2] * UNIT_SCALE[unit],
        },
        metadata={"units": unit},
    )
    if feather:
        pf.write_feather(table, str(path))
    else:
        pq.write_table(table, str(path))


def write_npy(path: Path, times: np.ndarray, points: np.ndarray) -> None:
    """(N, 4) t, x, y, z in metres."""
    np.save(path, np.column_stack([times, points]))
