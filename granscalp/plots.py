"""Figures of a campaign (PNG and PDF in ``<out>/figures``)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from . import campaign, fabric, grading, psd, state, store  # noqa: E402


def _save(fig, folder: Path, name: str) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "pdf"):
        path = folder / f"{name}.{ext}"
        tmp = path.with_name(f".{path.stem}.tmp.{ext}")
        fig.savefig(tmp, dpi=150, bbox_inches="tight")
        tmp.replace(path)
        paths.append(path)
    plt.close(fig)
    return paths


def _completed(out: Path) -> list[tuple[dict, Path]]:
    doc = campaign.read_resolved(out)
    return [
        (run, out / run["run_id"] / state.RESULT_FILE) for run in doc["runs"] if state.product_ok(out / run["run_id"])
    ]


def _by_b(table: pd.DataFrame):
    for b, group in table.groupby("b"):
        yield b, group.sort_values("s")


def curve_label(sample: dict) -> str:
    """A legend's name of a run's grading: (s, b) of the beta curve, or the measured curve and its variant."""
    text = grading.curve_name(sample)
    if text == "beta":
        text = f"s = {sample['size_span']:g}, b = {sample['shape_b']:g}"
    variant = grading.variant_label(sample)
    return text if variant == "prototype" else f"{text}, {variant}"


def grading_curves(out: Path, runs) -> list[Path]:
    """Fig. 1: theoretical h(d) (lines) and the sampled curves (points) of every swept (s, b)."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    seen = set()
    for run, path in runs:
        sample = run["params"]["sample"]
        curve = grading.curve_for(sample)
        key = (curve_label(sample), curve.d_min, curve.d_max)
        if key in seen:
            continue
        seen.add(key)
        d = np.linspace(curve.d_min, curve.d_max, 200)
        line = ax.plot(d / curve.d_max, curve.h(d), lw=1.2, label=key[0])[0]
        diameters = 2 * store.read_snapshot_h5(path, "0000")["bodies"]["r"].to_numpy()
        ds, hs = psd.sampled_curve(diameters)
        step = max(1, len(ds) // 25)
        ax.plot(ds[::step] / curve.d_max, hs[::step], "o", ms=3, color=line.get_color())
    ax.set_xlabel(r"$d / d_{max}$")
    ax.set_ylabel(r"$h(d)$: area fraction finer than $d$")
    ax.set_title("Grading curves: theory (lines) and samples (points)")
    if max(len(key[0]) for key in seen) > 30:  # variants' names: one column beside the axes
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    else:
        ax.legend(fontsize=7, ncol=2)
    return _save(fig, out / "figures", "fig1_grading_curves")


def _shear_tables(runs):
    """(run, its reduced table's shear rows, its sample parameters) for every run."""
    for run, path in runs:
        reduced = store.read_table(path, "reduced")
        yield run, reduced[reduced["stage"] == "shear"], run["params"]["sample"]


def _series_tables(runs):
    """(run, its dense series' shear rows, its sample parameters) for every run."""
    for run, path in runs:
        dense = store.read_table(path, "series")
        yield run, dense[dense["stage"] == "shear"], run["params"]["sample"]


#: Rows of the dense series in the running mean of the q/p figure (~ a few breathing periods).
RUNNING_ROWS = 50


def qp_vs_strain(out: Path, runs) -> list[Path]:
    """q/p against axial strain for every run, from the dense series: the contact stress (faint: every row;
    solid: running mean over RUNNING_ROWS rows) and the wall stress (dashed: the same running mean)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for _run, shear, s in _series_tables(runs):
        line = ax.plot(shear["strain"], shear["qp"], lw=0.3, alpha=0.35)[0]
        smooth = shear[["qp", "wall_qp"]].rolling(RUNNING_ROWS, center=True, min_periods=1).mean()
        ax.plot(
            shear["strain"],
            smooth["qp"],
            lw=1.3,
            color=line.get_color(),
            label=f"s = {s['size_span']:g}, b = {s['shape_b']:g}, seed {s['seed']}",
        )
        ax.plot(shear["strain"], smooth["wall_qp"], "--", lw=0.8, color=line.get_color())
    start = runs[0][0]["params"]["loading"]["steady_state_start"]
    ax.axvspan(start, ax.get_xlim()[1], color="0.92", zorder=0, label="steady-state window")
    ax.set_xlabel(r"axial strain $\varepsilon_{yy}$")
    ax.set_ylabel(r"$q/p$")
    ax.set_title(f"q/p against strain (faint: every row; solid: running mean of {RUNNING_ROWS}; dashed: walls)")
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, out / "figures", "qp_vs_strain")


def _vs_s(out: Path, table: pd.DataFrame, columns: list[tuple[str, str]], name: str, title: str) -> list[Path]:
    fig, axes = plt.subplots(1, len(columns), figsize=(5.5 * len(columns), 4.2), squeeze=False)
    for ax, (col, label) in zip(axes[0], columns):
        for b, group in _by_b(table):
            ax.errorbar(
                group["s"], group[col], yerr=group.get(col + "_ci95"), marker="o", capsize=3, label=f"b = {b:g}"
            )
        ax.set_xlabel("size span $s$")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, out / "figures", name)


def strength_vs_s(out: Path, table: pd.DataFrame) -> list[Path]:
    """Fig. 3: (q/p)* against s, one series per b; error bars: 95 % intervals of the points (seed scatter
    included where a point has replicates, else the run's own autocorrelation-time error)."""
    return _vs_s(
        out,
        table,
        [("qp_star", r"$(q/p)^*$")],
        "fig3_qp_star_vs_s",
        "Steady-state shear strength (95 % intervals of the points)",
    )


def anisotropies_vs_s(out: Path, table: pd.DataFrame) -> list[Path]:
    """Fig. 5: (a) a_c and a_ln, (b) a_fn and a_ft, steady-state point means against s, one series per b,
    with 95 % intervals."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    panels = (
        (axes[0], (("a_c", "o", "-"), ("a_ln", "s", "--")), "(a) contacts and branches"),
        (axes[1], (("a_fn", "o", "-"), ("a_ft", "s", "--")), "(b) normal and tangential forces"),
    )
    for ax, quantities, title in panels:
        for name, marker, style in quantities:
            for i, (b, group) in enumerate(_by_b(table)):
                ax.errorbar(
                    group["s"],
                    group[name],
                    yerr=group.get(name + "_ci95"),
                    marker=marker,
                    ls=style,
                    color=f"C{i}",
                    capsize=3,
                    label=f"${name[0]}_{{{name[2:]}}}$, b = {b:g}",
                )
        ax.set_xlabel("size span $s$")
        ax.set_ylabel("anisotropy (steady state)")
        ax.set_title(title)
        ax.axhline(0.0, color="0.7", lw=0.5)
        ax.legend(fontsize=7, ncol=2)
    return _save(fig, out / "figures", "fig5_anisotropies_vs_s")


def eq6_check(out: Path, runs) -> list[Path]:
    """Eq. 6: (a_c + a_ln + a_fn + a_ft) / 2 against the measured q/p, every snapshot of every run."""
    fig, ax = plt.subplots(figsize=(5, 5))
    for _run, shear, s in _shear_tables(runs):
        ax.plot(shear["qp"], shear["qp_fabric"], "o", ms=3, label=f"s = {s['size_span']:g}, b = {s['shape_b']:g}")
    lo, hi = ax.get_xlim()
    ax.plot([lo, hi], [lo, hi], "k-", lw=0.8, label="eq. 6 exact")
    ax.set_xlabel(r"measured $q/p$ (contact stress)")
    ax.set_ylabel(r"$\frac{1}{2}(a_c + a_{ln} + a_{fn} + a_{ft})$")
    ax.set_title("q/p from fabric (eq. 6)")
    ax.legend(fontsize=7)
    return _save(fig, out / "figures", "eq6_qp_from_fabric")


def packing(out: Path, path: Path, key: str, name: str, title: str, forces: bool) -> list[Path]:
    """A snapshot's disks (floating ones, with 0 or 1 contact, in white) or its normal-force network."""
    snap = store.read_snapshot_h5(path, key)
    bodies, c, w = snap["bodies"], snap["contacts"], snap["walls"]
    grains = fabric.active_contacts(c)
    floating = fabric.coordination(c, bodies["id"].to_numpy())["floating"]
    fig, ax = plt.subplots(figsize=(6, 6))
    colors = np.where(floating, "white", "0.55") if not forces else "0.92"
    patches = [Circle((x, y), r) for x, y, r in bodies[["x", "y", "r"]].to_numpy()]
    ax.add_collection(PatchCollection(patches, facecolors=colors, edgecolors="0.2", linewidths=0.3))
    if forces:
        segments = np.stack([grains[["x1", "y1"]].to_numpy(), grains[["x2", "y2"]].to_numpy()], axis=1)
        widths = np.clip(0.8 * grains["fn"].to_numpy() / grains["fn"].mean(), 0.05, 4.0)
        ax.add_collection(LineCollection(segments, linewidths=widths, colors="crimson"))
    ax.plot(
        [w["x_left"], w["x_right"], w["x_right"], w["x_left"], w["x_left"]],
        [w["y_bottom"], w["y_bottom"], w["y_top"], w["y_top"], w["y_bottom"]],
        "k-",
        lw=1,
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title + (f", {floating.mean():.0%} floating (white)" if not forces else ""))
    return _save(fig, out / "figures", name)


def pareto(folder: Path, table: pd.DataFrame, tolerances, grid: list[str]) -> list[Path]:
    """Accuracy study: error95 of (q/p)* against CPU seconds per point, log-log, one marker per knob."""
    groups = list(table.groupby(grid, sort=False))
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 4.4), squeeze=False, sharey=True)
    markers = dict(zip(sorted(set(table["knob"])), "o^sDvP*Xh<>"))
    for ax, (keys, group) in zip(axes[0], groups):
        keys = keys if isinstance(keys, tuple) else (keys,)
        for knob, rows in group.groupby("knob"):
            ax.loglog(rows["cpu_point_s"], rows["error95"], markers[knob] + "-", label=knob.split(".")[-1], alpha=0.8)
            for _, row in rows[~rows["reference"]].iterrows():
                text = (
                    "null"
                    if pd.isna(row["value"])
                    else f"{row['value']:g}"
                    if isinstance(row["value"], float)
                    else str(row["value"])
                )
                ax.annotate(
                    text, (row["cpu_point_s"], row["error95"]), fontsize=6, xytext=(3, 2), textcoords="offset points"
                )
        ref = group[group["reference"]].iloc[:1]
        ax.loglog(ref["cpu_point_s"], ref["error95"], "k*", ms=12, label="reference", zorder=5)
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        for tol in tolerances:
            ax.axhline(tol, color="0.6", lw=0.8, ls="--")
        ax.set_title(", ".join(f"{g.split('.')[-1]} = {k:g}" for g, k in zip(grid, keys)))
        ax.set_xlabel("CPU time of the point, all seeds (s)")
    axes[0][0].set_ylabel("error95 of (q/p)*: |deviation| + 95 % half-width")
    axes[0][-1].legend(fontsize=7)
    return _save(fig, folder, "pareto")


def comparison(out: Path):
    """``compare.build``'s table and gradings where the campaign has a prototype and variants, else None."""
    from . import compare
    from .errors import CampaignError

    try:
        return compare.build(out)
    except CampaignError:
        return None


#: ``plot_campaign``'s default: look the comparison up (a caller that has it passes it, or None: there is none).
LOOK_UP = "look up"


def plot_campaign(out: Path, pictured: int | None = None, compared=LOOK_UP) -> list[Path]:
    """Every figure of the campaign in ``out``, the packing and force pictures of its first ``pictured`` runs (None:
    of every run); ``compared``: :func:`comparison`'s result where the caller has it.  Returns the files written."""
    from . import points

    out = Path(out)
    runs = _completed(out)
    if not runs:
        return []
    table = points.build(out)
    paths = grading_curves(out, runs) + qp_vs_strain(out, runs)
    if compared is LOOK_UP:
        compared = comparison(out)
    if compared is not None:  # a grading campaign: each variant against its prototype, not (q/p)* against s
        table_c, gradings = compared
        for name, entries in gradings.items():
            paths += compare_gradings(out / "figures", name, entries)
        paths += compare_strength(out / "figures", table_c)
    else:
        paths += strength_vs_s(out, table)
        if "a_c" in table and table["a_c"].notna().any():
            paths += anisotropies_vs_s(out, table)
    if "a_c" in table and table["a_c"].notna().any():
        paths += eq6_check(out, runs)
    for run, path in runs[:pictured]:
        s = run["params"]["sample"]
        label = f"s = {s['size_span']:g}, b = {s['shape_b']:g}"
        keys = store.snapshot_strains(path)
        paths += packing(
            out, path, keys[0][0], f"fig2_packing_{run['run_id']}", f"End of compaction, {label}", forces=False
        )
        paths += packing(
            out,
            path,
            keys[-1][0],
            f"fig4_forces_{run['run_id']}",
            f"Normal forces at axial strain {keys[-1][1]:.2f}, {label}",
            forces=True,
        )
    return paths


def compare_gradings(folder: Path, name: str, entries: list[tuple[str, dict]]) -> list[Path]:
    """``gradings_<name>``: percent passing against sieve size (log axis), the engineers' convention: the
    prototype and each variant as simulated (solid) and the paper's beta curve fitted to each (dashed)."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for label, sample in entries:
        curve = grading.curve_for(sample)
        d = np.geomspace(curve.d_min, curve.d_max, 300)
        line = ax.plot(d * 1e3, 100.0 * curve.h(d), lw=1.6, label=label)[0]
        fit = grading.fit_beta(curve)
        beta = psd.BetaCurve(fit["s"], fit["a"], fit["b"], fit["d_max"])
        db = np.geomspace(beta.d_min, beta.d_max, 300)
        ax.plot(
            db * 1e3,
            100.0 * beta.h(db),
            "--",
            lw=1.0,
            color=line.get_color(),
            label=f"  beta fit: s = {fit['s']:.2f}, a = {fit['a']:.2f}, b = {fit['b']:.2f}",
        )
    ax.set_xscale("log")
    ax.set_xlabel("sieve size (mm)")
    ax.set_ylabel("percent passing by mass (%)")
    ax.set_ylim(0, 100)
    ax.grid(True, which="both", alpha=0.3)
    name_ = grading.curve_name(entries[0][1])
    ax.set_title(f"Gradings of {'the beta curve' if name_ == 'beta' else name_}")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return _save(fig, folder, f"gradings_{name}")


def compare_strength(folder: Path, table: pd.DataFrame) -> list[Path]:
    """(q/p)* of the prototype and of each variant with their 95 % intervals (seed scatter included)."""
    fig, ax = plt.subplots(figsize=(6.5, 0.6 + 0.55 * (len(table) + 1) * max(1, table["material"].nunique())))
    labels, means, halves, colors = [], [], [], []
    for _, group in table.groupby("material", sort=False):
        first = group.iloc[0]
        labels.append(f"{first['curve']}: prototype")
        means.append(first["qp_star_prototype"])
        halves.append(first["qp_star_prototype_ci95"])
        colors.append("k")
        for _, row in group.iterrows():
            labels.append(row["variant"])
            means.append(row["qp_star_variant"])
            halves.append(row["qp_star_variant_ci95"])
            colors.append("tab:red" if row["significant"] else "tab:blue")
    y = np.arange(len(labels))[::-1]
    for yi, m, h, c in zip(y, means, halves, colors):
        ax.errorbar(m, yi, xerr=h, fmt="o", color=c, capsize=3)
    ax.axvline(means[0], color="k", lw=0.8, ls=":")
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_xlabel(r"$(q/p)^*$ with 95 % interval (red: differs significantly from the prototype)")
    ax.set_title("Steady-state strength of each grading")
    return _save(fig, folder, "qp_star_by_variant")
