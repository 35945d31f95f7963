"""Engine exports -> pandas tables -> one HDF5 file per run (and back).

Contact table columns (one row per contact, SI units):

=============  ==============================================================
id1, id2       body ids (0-3 are the walls: left, right, bottom, top)
x1, y1, x2, y2 centres (m); for a wall, the contact point stands for it
r1, r2         radii (m); 0 for a wall
nx, ny         unit contact normal, from body 1 to body 2
lx, ly         branch vector x2 - x1 (m)
fx, fy         total contact force on body 2 (N): normal + viscous + tangential
fn             normal force f . n (N), > 0 in compression
ft             tangential force f . t (N), t = (-ny, nx)
overlap        penetration depth (m)
wall           1 for a grain-wall contact, else 0
=============  ==============================================================

Body table: id, x, y, r (m), vx, vy (m/s), wz (rad/s).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

N_WALLS = 4
CONTACT_COLUMNS = [
    "id1",
    "id2",
    "x1",
    "y1",
    "x2",
    "y2",
    "r1",
    "r2",
    "nx",
    "ny",
    "lx",
    "ly",
    "fx",
    "fy",
    "fn",
    "ft",
    "overlap",
    "wall",
]
BODY_COLUMNS = ["id", "x", "y", "r", "vx", "vy", "wz"]
STAGES = ("placement", "compaction", "shear", "deposition")


def contacts_frame(raw: np.ndarray) -> pd.DataFrame:
    """Contact table from the engine's raw contact array (see module doc)."""
    raw = np.asarray(raw, dtype=float).reshape(-1, 17)
    id1, id2 = raw[:, 0], raw[:, 1]
    x1, x2 = raw[:, 2:4].copy(), raw[:, 4:6].copy()
    normal = raw[:, 8:10]
    point = raw[:, 10:12]
    f_normal, f_tangent = raw[:, 12:14], raw[:, 14:16]
    wall1, wall2 = id1 < N_WALLS, id2 < N_WALLS
    x1[wall1] = point[wall1]
    x2[wall2] = point[wall2]
    force = f_normal + f_tangent
    tangent = np.column_stack([-normal[:, 1], normal[:, 0]])
    branch = x2 - x1
    table = {
        "id1": id1.astype(np.int64),
        "id2": id2.astype(np.int64),
        "x1": x1[:, 0],
        "y1": x1[:, 1],
        "x2": x2[:, 0],
        "y2": x2[:, 1],
        "r1": raw[:, 6],
        "r2": raw[:, 7],
        "nx": normal[:, 0],
        "ny": normal[:, 1],
        "lx": branch[:, 0],
        "ly": branch[:, 1],
        "fx": force[:, 0],
        "fy": force[:, 1],
        "fn": np.einsum("ij,ij->i", force, normal),
        "ft": np.einsum("ij,ij->i", force, tangent),
        "overlap": raw[:, 16],
        "wall": (wall1 | wall2).astype(np.int64),
    }
    return pd.DataFrame(table, columns=CONTACT_COLUMNS)


def bodies_frame(raw: np.ndarray) -> pd.DataFrame:
    frame = pd.DataFrame(np.asarray(raw, dtype=float).reshape(-1, 7), columns=BODY_COLUMNS)
    frame["id"] = frame["id"].astype(np.int64)
    return frame


def read_snapshot(path: Path) -> dict:
    """One exported snapshot as {'contacts', 'bodies', 'walls', 'strain', 'step', 'time', 'stage'}."""
    with np.load(path) as z:
        meta = z["meta"]
        walls = z["walls"]
        return {
            "contacts": contacts_frame(z["contacts"]),
            "bodies": bodies_frame(z["bodies"]),
            "walls": {
                "x_left": walls[0, 0],
                "x_right": walls[1, 0],
                "y_bottom": walls[2, 0],
                "y_top": walls[3, 0],
                "f_left": walls[0, 1],
                "f_right": walls[1, 1],
                "f_bottom": walls[2, 1],
                "f_top": walls[3, 1],
            },
            "index": int(meta[0]),
            "step": int(meta[1]),
            "time": float(meta[2]),
            "strain": float(meta[3]),
            "stage": STAGES[int(meta[4])],
        }


def read_snapshots(run_dir: Path) -> list[dict]:
    """All snapshots of a run folder, in export order."""
    return [read_snapshot(p) for p in sorted((run_dir / "snapshots").glob("snap_*.npz"))]


HISTORY_COLUMNS = [
    "step",
    "time",
    "strain",
    "x_left",
    "x_right",
    "y_bottom",
    "y_top",
    "f_left",
    "f_right",
    "f_bottom",
    "f_top",
]


def read_history(run_dir: Path) -> dict[str, pd.DataFrame]:
    """The run's wall history and, when the scene tracked energy, its energy table (J)."""
    with np.load(run_dir / "history.npz") as z:
        tables = {"history": pd.DataFrame(z["history"].reshape(-1, len(HISTORY_COLUMNS)), columns=HISTORY_COLUMNS)}
        names = [str(n) for n in z["energy_names"]] if "energy_names" in z else []
        if names:
            tables["energy"] = pd.DataFrame(z["energy"].reshape(-1, len(names)), columns=names)
    return tables


def _write_frame(group: h5py.Group, name: str, frame: pd.DataFrame) -> None:
    if "stage" in frame:
        frame = frame.assign(stage=frame["stage"].map(STAGES.index))
    data = frame.to_numpy(dtype=float)
    dset = group.create_dataset(name, data=data, compression="gzip", compression_opts=4, shuffle=True)
    dset.attrs["columns"] = json.dumps(list(frame.columns))


def _read_frame(dset: h5py.Dataset) -> pd.DataFrame:
    columns = json.loads(dset.attrs["columns"])
    frame = pd.DataFrame(dset[()], columns=columns)
    for col in ("id", "id1", "id2", "wall", "step", "index"):
        if col in frame:
            frame[col] = frame[col].astype(np.int64)
    if "stage" in frame:
        frame["stage"] = [STAGES[int(v)] for v in frame["stage"]]
    return frame


def write_run(path: Path, attrs: dict, snapshots: list[dict], tables: dict[str, pd.DataFrame]) -> None:
    """Write a run's HDF5 under a temporary name, then rename it into place.

    ``attrs`` values that are not numbers or strings are stored as JSON text.
    """
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as h5:
        for key, value in attrs.items():
            h5.attrs[key] = value if isinstance(value, (int, float, str)) else json.dumps(value)
        snaps = h5.create_group("snapshots")
        for snap in snapshots:
            g = snaps.create_group(f"{snap['index']:04d}")
            for key in ("strain", "step", "time", "stage"):
                g.attrs[key] = snap[key]
            g.attrs["walls"] = json.dumps({k: float(v) for k, v in snap["walls"].items()})
            _write_frame(g, "contacts", snap["contacts"])
            _write_frame(g, "bodies", snap["bodies"])
        for name, frame in tables.items():
            _write_frame(h5, name, frame)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_attrs(path: Path) -> dict:
    """A run HDF5's attributes, JSON values decoded."""
    out = {}
    with h5py.File(path, "r") as h5:
        for key, value in h5.attrs.items():
            if isinstance(value, bytes):
                value = value.decode()
            if isinstance(value, str) and value[:1] in "[{":
                value = json.loads(value)
            out[key] = value.item() if hasattr(value, "item") else value
    return out


def read_table(path: Path, name: str) -> pd.DataFrame:
    """A run-level table ('reduced', 'history' or 'energy') from a run HDF5."""
    with h5py.File(path, "r") as h5:
        return _read_frame(h5[name])


def snapshot_strains(path: Path) -> list[tuple[str, float, str]]:
    """(key, axial strain, stage) of every snapshot in a run HDF5."""
    with h5py.File(path, "r") as h5:
        return [(k, float(g.attrs["strain"]), str(g.attrs["stage"])) for k, g in h5["snapshots"].items()]


def read_snapshot_h5(path: Path, key: str) -> dict:
    """One snapshot (contacts, bodies, walls, strain, stage) from a run HDF5."""
    with h5py.File(path, "r") as h5:
        g = h5["snapshots"][key]
        return {
            "contacts": _read_frame(g["contacts"]),
            "bodies": _read_frame(g["bodies"]),
            "walls": json.loads(g.attrs["walls"]),
            "strain": float(g.attrs["strain"]),
            "stage": str(g.attrs["stage"]),
            "step": int(g.attrs["step"]),
        }
