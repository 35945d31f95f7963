"""Files the engine writes, each under a temporary name and renamed (numpy only).

``write_json_atomic`` writes a JSON document, ``save_table_npz`` a set of named tables (each with its
columns) and a JSON ``meta`` that names the export format and the stage codes.
"""

import json
import os

import numpy as np

if __package__:  # the host's import, granscalp.yade_scripts.files
    from granscalp.yade_scripts.contract import EXPORT_FORMAT, STAGES
else:  # the engine's, by plain name beside the script in the run folder
    from contract import EXPORT_FORMAT, STAGES


def write_json_atomic(path, data):
    """Write ``data`` as JSON to ``path`` under a temporary name, then rename."""
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(data, fh, default=float)  # high-precision builds hand out mpmath numbers
    os.replace(tmp, path)


def save_table_npz(path, **tables):
    """Write named tables (name -> (columns, rows)) and a JSON ``meta`` to ``path`` under a temporary name."""
    arrays = {}
    for name, (columns, rows) in tables.items():
        if name == "meta":
            arrays["meta"] = np.array(json.dumps(dict(rows, format=EXPORT_FORMAT, stages=STAGES), default=float))
            continue
        arrays[name] = np.array(rows, dtype=float).reshape(len(rows), len(columns))
        arrays[name + "_columns"] = np.array(columns, dtype=str)
    tmp = path + ".tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
