"""Engine exports -> pandas tables -> one HDF5 file per run (and back).

Contact table columns (one row per contact, SI units):

=============  ==============================================================
id1, id2       body ids (0-3 are the walls: left, right, bottom, top; a periodic cell has none)
x1, y1, x2, y2 centres (m); for a wall, the contact point stands for it; in a periodic cell body 1 is
               in the cell and body 2 is the image it touches
r1, r2         radii (m); 0 for a wall
nx, ny         unit contact normal, from body 1 to body 2
lx, ly         branch vector x2 - x1 (m)
fx, fy         contact force on body 2 (N) as the law applied it: normal (its viscous part
               included) + tangential
fn             normal force f . n (N), > 0 in compression
ft             tangential force f . t (N), t = (-ny, nx)
overlap        penetration depth (m)
wall           1 for a grain-wall contact, else 0
=============  ==============================================================

Body table: id, x, y, r (m), vx, vy (m/s), wz (rad/s), fx, fy (N: YADE's total force on the body, from its
force container: the independent check of the exported contact forces).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from .errors import EngineError
from .yade_scripts import contract

N_WALLS = 4
#: Columns of the host's contact frame (granscalp.store.contacts_frame): branch vector l, force on body 2 and its
#: normal and tangential parts, a wall flag; built from the engine's SNAPSHOT_CONTACT_COLUMNS.
CONTACT_FRAME_COLUMNS = [
    *contract.SNAPSHOT_CONTACT_COLUMNS[:10],  # ids, centres, radii, unit normal: as the engine wrote them
    *("lx", "ly", "fx", "fy", "fn", "ft", "overlap", "wall"),
]
#: The engine's tables and stages, by name: one definition shared with the engine (yade_scripts/contract.py).
BODY_COLUMNS = list(contract.BODY_COLUMNS)
STAGES = contract.STAGES
ENGINE_CONTACT_COLUMNS = contract.SNAPSHOT_CONTACT_COLUMNS
ENGINE_WALL_COLUMNS = contract.WALL_COLUMNS
EXPORT_FORMAT = contract.EXPORT_FORMAT


def _named(z, name: str, required: tuple[str, ...], path: Path) -> dict[str, np.ndarray]:
    """The columns of table ``name`` of an engine file, by name; a one-line error naming the file if any is missing."""
    if name not in z or f"{name}_columns" not in z:
        raise EngineError(f"{path}: expected a table '{name}' with its column names, got none")
    columns = [str(c) for c in z[f"{name}_columns"]]
    data = np.asarray(z[name], dtype=float)
    if data.ndim != 2 or data.shape[1] != len(columns):
        raise EngineError(f"{path}: expected {len(columns)} columns in table '{name}', got shape {data.shape}")
    missing = [c for c in required if c not in columns]
    if missing:
        raise EngineError(f"{path}: expected columns {', '.join(missing)} in table '{name}', got {', '.join(columns)}")
    return {c: data[:, columns.index(c)] for c in columns}


def _meta(z, path: Path) -> dict:
    if "meta" not in z:
        raise EngineError(f"{path}: expected a 'meta' record, got none (an engine file of another version?)")
    meta = json.loads(str(z["meta"]))
    if meta.get("format") != EXPORT_FORMAT:
        raise EngineError(f"{path}: expected export format {EXPORT_FORMAT}, got {meta.get('format')!r}")
    return meta


def contacts_frame(raw: dict[str, np.ndarray], first_grain: int = N_WALLS) -> pd.DataFrame:
    """Contact table (see module doc) from the engine's named contact columns; bodies below ``first_grain`` are
    walls (none in a periodic cell, whose grains start at 0)."""
    id1, id2 = raw["id1"], raw["id2"]
    x1 = np.column_stack([raw["x1"], raw["y1"]])
    x2 = np.column_stack([raw["x2"], raw["y2"]])
    normal = np.column_stack([raw["nx"], raw["ny"]])
    point = np.column_stack([raw["cx"], raw["cy"]])
    wall1, wall2 = id1 < first_grain, id2 < first_grain
    x1[wall1] = point[wall1]
    x2[wall2] = point[wall2]
    force = np.column_stack([raw["fnx"] + raw["ftx"], raw["fny"] + raw["fty"]])
    tangent = np.column_stack([-normal[:, 1], normal[:, 0]])
    branch = x2 - x1
    table = {
        "id1": id1.astype(np.int64),
        "id2": id2.astype(np.int64),
        "x1": x1[:, 0],
        "y1": x1[:, 1],
        "x2": x2[:, 0],
        "y2": x2[:, 1],
        "r1": raw["r1"],
        "r2": raw["r2"],
        "nx": normal[:, 0],
        "ny": normal[:, 1],
        "lx": branch[:, 0],
        "ly": branch[:, 1],
        "fx": force[:, 0],
        "fy": force[:, 1],
        "fn": np.einsum("ij,ij->i", force, normal),
        "ft": np.einsum("ij,ij->i", force, tangent),
        "overlap": raw["overlap"],
        "wall": (wall1 | wall2).astype(np.int64),
    }
    return pd.DataFrame(table, columns=CONTACT_FRAME_COLUMNS)


def read_snapshot(path: Path) -> dict:
    """One exported snapshot as {'contacts', 'bodies', 'walls', 'strain', 'step', 'time', 'stage', 'stress_yade'}."""
    path = Path(path)
    with np.load(path) as z:
        meta = _meta(z, path)
        contacts = contacts_frame(_named(z, "contacts", ENGINE_CONTACT_COLUMNS, path), meta.get("first_grain", N_WALLS))
        bodies = pd.DataFrame(_named(z, "bodies", tuple(BODY_COLUMNS), path), columns=BODY_COLUMNS)
        walls = _named(z, "walls", ENGINE_WALL_COLUMNS, path)
    if len(walls["position"]) != N_WALLS:
        raise EngineError(f"{path}: expected {N_WALLS} rows in table 'walls', got {len(walls['position'])}")
    bodies["id"] = bodies["id"].astype(np.int64)
    names = ("left", "right", "bottom", "top")
    positions = ("x_left", "x_right", "y_bottom", "y_top")
    return {
        "contacts": contacts,
        "bodies": bodies,
        "walls": {
            **{pos: float(walls["position"][k]) for k, pos in enumerate(positions)},
            **{f"f_{name}": float(walls["force"][k]) for k, name in enumerate(names)},
        },
        "index": int(meta["index"]),
        "step": int(meta["step"]),
        "time": float(meta["time"]),
        "strain": float(meta["strain"]),
        "stage": str(meta["stage"]),
        "stress_yade": [float(v) for v in meta["stress_yade"]],
        "boundary": str(meta.get("boundary", "walls")),
    }


def read_snapshots(run_dir: Path) -> list[dict]:
    """All snapshots of a run folder, in export order."""
    return [read_snapshot(p) for p in sorted((run_dir / contract.SNAPSHOT_FOLDER).glob(contract.SNAPSHOT_GLOB))]


#: What the host needs of the dense series (the engine script's HISTORY_COLUMNS names every column it writes;
#: the host keeps them all and requires these).
HISTORY_REQUIRED = (
    ("stage", "step", "stage_step", "time", "strain", "sxx", "syy", "sxy")
    + tuple(f"{kind}_{wall}" for kind, walls in (("x", ("left", "right")), ("y", ("bottom", "top"))) for wall in walls)
    + tuple(f"f_{wall}" for wall in ("left", "right", "bottom", "top"))
)


def read_history(run_dir: Path) -> tuple[dict[str, pd.DataFrame], dict]:
    """The run's dense series and, when the scene tracked energy, its energy table (J); and the file's meta.

    Stage codes become names (from the file's own list of stages).
    """
    path = Path(run_dir) / contract.HISTORY_FILE
    with np.load(path) as z:
        meta = _meta(z, path)
        history = pd.DataFrame(_named(z, "history", HISTORY_REQUIRED, path))
        energy = _named(z, "energy", (), path)
    stages = meta["stages"]
    history["stage"] = [stages[int(v)] for v in history["stage"]]
    for col in ("step", "stage_step", "n_contacts"):
        if col in history:
            history[col] = history[col].astype(np.int64)
    tables = {"history": history}
    if energy:
        frame = pd.DataFrame(energy)
        frame["stage"] = [stages[int(v)] for v in frame.pop("stage")]
        tables["energy"] = frame
    return tables, meta


def _write_frame(group: h5py.Group, name: str, frame: pd.DataFrame) -> None:
    if "stage" in frame:
        frame = frame.assign(stage=frame["stage"].map(STAGES.index))
    data = frame.to_numpy(dtype=float)
    dset = group.create_dataset(name, data=data, compression="gzip", compression_opts=4, shuffle=True)
    dset.attrs["columns"] = json.dumps(list(frame.columns))


def _read_frame(dset: h5py.Dataset) -> pd.DataFrame:
    columns = json.loads(dset.attrs["columns"])
    frame = pd.DataFrame(dset[()], columns=columns)
    for col in ("id", "id1", "id2", "wall", "step", "index", "stage_step", "n_contacts"):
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
            g.attrs["stress_yade"] = json.dumps(snap.get("stress_yade"))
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
            "stress_yade": json.loads(g.attrs["stress_yade"]) if "stress_yade" in g.attrs else None,
        }
