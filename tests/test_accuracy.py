"""The accuracy-cost study: knobs one at a time, deviations, the cost model and the price of a tolerance."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

from granscalp import accuracy, config, sweep
from granscalp.config import ConfigError

from .conftest import REST, invoke

STUDY = {
    "campaign": {"name": "acc"},
    "sample": {"n_particles": 150, "size_span": 0.5},
    "loading": {"axial_strain": 0.02, "export_interval": 0.01, "steady_state_start": 0.01, "inertial_number": 2e-3},
    "compaction": {"max_steps": 300000, "unbalanced_force": REST},
    "execution": {"jobs": 2},
    "accuracy": {
        "knobs": {
            "sample.n_particles": [100, 150],
            "loading.inertial_number": [4e-3, 2e-3],
            "loading.inertial_diameter": ["mean", "max"],
        },
        "tolerances": [0.05, 0.02],
    },
    "sweep": {"grid": {"s": [0.5]}, "replicates": 2},
}


def _with(**changes):
    raw = json.loads(json.dumps(STUDY))
    for dotted, value in changes.items():
        node = raw
        *parents, last = dotted.split("/")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    return raw


def test_knobs_become_one_at_a_time_rows_around_the_reference():
    cfg = config.from_dict(_with())
    runs = sweep.expand(cfg)
    # reference + one other value per knob (3 knobs), times 2 seeds
    assert len(runs) == (1 + 3) * 2
    differing = []
    for run in runs:
        setting = accuracy.setting_of(
            run.params,
            cfg.accuracy.knobs,
            {"sample.n_particles": 150, "loading.inertial_number": 2e-3, "loading.inertial_diameter": "mean"},
        )
        differing.append(setting)
    assert sorted(set(differing), key=str) == sorted(
        {
            ("reference", None),
            ("sample.n_particles", 100),
            ("loading.inertial_number", 4e-3),
            ("loading.inertial_diameter", "max"),
        },
        key=str,
    )


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"accuracy/knobs/sample.n_particles": [100, 200]},
            "accuracy.knobs.sample.n_particles: expected the base value 150",
        ),
        (
            {"accuracy/knobs/loading.inertial_numbr": [1e-3, 2e-3]},
            "accuracy.knobs.loading.inertial_numbr: unknown parameter",
        ),
        ({"accuracy/knobs/engine.build": ["double", "quad"]}, "accuracy.knobs.engine.build[1]: expected one of"),
        ({"accuracy/knobs/engine.build": ["double"]}, "accuracy.knobs.engine.build: expected a list of at least 2"),
        ({"accuracy/tolerances": [0.01, -1]}, "accuracy.tolerances[1]: expected a number > 0"),
        ({"sweep/zip": {"material.friction": [0.3, 0.4]}}, "sweep.zip: expected nothing with accuracy.knobs"),
        ({"sweep/grid": {"s": [0.5], "loading.inertial_number": [2e-3]}}, "expected a parameter not in sweep.grid"),
    ],
)
def test_bad_knobs_are_refused_in_one_line_naming_the_key(changes, message):
    with pytest.raises(ConfigError) as exc:
        config.from_dict(_with(**changes))
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)


def test_the_cost_model_recovers_known_exponents():
    rng = np.random.default_rng(3)
    n = rng.choice([200, 400, 800], 60)
    i = rng.choice([1e-3, 2e-3, 4e-3], 60)
    kappa = rng.choice([1e3, 1e4, 3e4], 60)
    ratio = rng.choice([1.4, 3.1], 60)
    cap = rng.choice([0.15, 0.25], 60)
    build = rng.choice(["double", "longdouble"], 60)
    t = 2e-4 * n**1.1 * i**-0.9 * kappa**0.45 * ratio**0.8 * cap**-1.0 * np.where(build == "longdouble", 1.9, 1.0)
    costs = pd.DataFrame(
        {
            "n_particles": n,
            "inertial_mean": i,
            "stiffness_level": kappa,
            "size_span": np.where(ratio > 2, 0.8, 0.2),
            "d_mean_over_d_min": ratio,
            "timestep_cap": cap,
            "build": build,
            "stopped_by_target": False,
            "cpu_shear_s": t * np.exp(rng.normal(0, 0.01, 60)),
        }
    )
    model = accuracy.cost_model(costs).set_index("term")
    assert model.loc["N", "exponent"] == pytest.approx(1.1, abs=0.02)
    assert model.loc["I (on the mean diameter)", "exponent"] == pytest.approx(-0.9, abs=0.02)
    assert model.loc["kappa", "exponent"] == pytest.approx(0.45, abs=0.02)
    assert model.loc["s, through d_mean / d_min", "exponent"] == pytest.approx(0.8, abs=0.03)
    assert model.loc["time-step factor c", "exponent"] == pytest.approx(-1.0, abs=0.03)
    assert model.loc["precision longdouble (factor, log)", "factor"] == pytest.approx(1.9, rel=0.02)
    assert model.loc["N", "stderr"] < 0.02
    predicted = accuracy.predicted_costs(costs, accuracy.cost_model(costs))
    assert np.allclose(predicted, costs["cpu_shear_s"], rtol=0.05)


def test_a_tolerance_is_priced_with_the_seeds_it_needs_counting_any_measured_bias():
    table = pd.DataFrame(
        {
            "s": [0.2] * 4,
            "knob": ["sample.n_particles"] * 3 + ["loading.inertial_number"],
            "value": [200, 400, 800, 4e-3],
            "reference": [False, True, False, False],
            "point": ["a", "b", "c", "d"],
            "n_particles": [200, 400, 800, 400],
            "cpu_total_s": [10.0, 20.0, 40.0, 5.0],
            "cpu_point_s": [30.0, 60.0, 120.0, 15.0],
            "qp_star_sd_seeds": [0.02, 0.012, 0.01, 0.016],
            "deviation": [0.03, 0.004, 0.0, 0.019],
            "error95": [0.08, 0.04, 0.03, 0.05],
        }
    )
    priced = accuracy.price(table, [0.02], ["s"]).iloc[0]
    # N = 200 is off by 0.03 > 0.02: out.  N = 400 and I = 4e-3 share one N: their sd is pooled.
    pooled = math.sqrt((0.012**2 + 0.016**2) / 2)

    def seeds(sd, budget):  # fewest seeds whose 95 % half-width t_{0.975, n-1} sd / sqrt(n) fits the budget
        return next(n for n in range(2, 999) if stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n) <= budget)

    k, m, q = seeds(pooled, 0.02 - 0.004), seeds(0.01, 0.02), seeds(pooled, 0.02 - 0.019)
    assert priced["reference_seeds"] == k
    assert priced["reference_cpu_s"] == pytest.approx(20.0 * k)
    assert priced["priced_cpu_s"] == pytest.approx(min(20.0 * k, 40.0 * m, 5.0 * q))
    assert priced["measured_setting"] == "none"


@pytest.mark.slow
def test_a_tiny_study_runs_end_to_end(tmp_path, yade_available):
    path = tmp_path / "acc.yaml"
    path.write_text(yaml.safe_dump(STUDY))
    out = tmp_path / "study"
    result = invoke("accuracy", str(path), "--out", str(out))
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "accuracy" / "accuracy.csv")
    points = pd.read_csv(out / "points.csv")
    assert len(table) == 6  # 3 knobs x 2 values
    assert (table["n_replicates"] == 2).all()
    for _, rows in table.groupby("knob"):
        best = rows.iloc[-1]
        assert best["deviation"] == 0.0
        other = rows.iloc[0]
        assert other["deviation"] == pytest.approx(other["qp_star"] - best["qp_star"])
        assert other["deviation_ci95"] == pytest.approx(math.hypot(other["qp_star_ci95"], best["qp_star_ci95"]))
    assert set(table["qp_star"].round(12)) <= set(points["qp_star"].round(12))
    costs = pd.read_csv(out / "accuracy" / "costs.csv")
    assert len(costs) == 8
    assert (costs["cpu_total_s"] > costs["cpu_shear_s"]).all(), "every run pays for the packing it used"
    # Runs sharing a packing are charged its one compaction: the maker's own time.
    for _, group in costs.groupby("packing_key"):
        assert len(set(group["cpu_compaction_s"])) == 1
    # I on d_max shears slower by d_max / d_mean, exactly, seed for seed.
    for seed in (1, 2):
        rates = {}
        for run_dir in out.glob(f"s0.5_*seed{seed}-*"):
            params = json.loads((run_dir / "params.json").read_text())
            info = json.loads((run_dir / "engine.json").read_text())
            if params["sample"]["n_particles"] == 150 and params["loading"]["inertial_number"] == 2e-3:
                rates[params["loading"]["inertial_diameter"]] = (info["strain_rate"], np.asarray(params["diameters"]))
        (r_mean, d), (r_max, _) = rates["mean"], rates["max"]
        assert r_mean / r_max == pytest.approx(d.max() / d.mean(), rel=1e-9)
    model = pd.read_csv(out / "accuracy" / "cost_model.csv").set_index("term")
    assert {"N", "I (on the mean diameter)"} <= set(model.index)
    assert (out / "accuracy" / "pareto.png").is_file()
    assert (out / "accuracy" / "pareto.pdf").is_file()
    priced = pd.read_csv(out / "accuracy" / "price.csv")
    assert list(priced["tolerance"]) == [0.05, 0.02]
    before = (out / "accuracy" / "accuracy.csv").read_bytes()
    again = invoke("accuracy", str(path), "--out", str(out), "--reduce-only")
    assert again.exit_code == 0, again.output
    assert (out / "accuracy" / "accuracy.csv").read_bytes() == before
