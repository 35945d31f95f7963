"""The memory a run's task needs (``granscalp.memory``): its fits recover known laws and the measured runs they
ship, (a real engine's peak against the model: ``tests/test_engine_record.py``)."""

from __future__ import annotations

import pytest

from granscalp import memory


def _points(law, cases):
    return [{"n_particles": n, "threads": t, "makes_packing": m, "peak_MB": law(n, t, m)} for n, t, m in cases]


def test_a_known_linear_law_is_recovered_and_a_term_not_varied_is_not_fitted():
    def law(n, threads, makes):
        return 250.0 + n * (0.0075 + 0.0025 * (threads - 1) + 0.0017 * makes)

    cases = [(1000, 1, False), (10000, 1, False), (70000, 1, False), (10000, 2, True), (70000, 2, False),
             (30000, 1, True), (4000, 2, True)]  # fmt: skip
    fitted = memory.fit_engine(_points(law, cases))["coefficients"]
    assert fitted == pytest.approx(
        {"base": 250.0, "per_disk": 0.0075, "per_disk_thread": 0.0025, "per_disk_making": 0.0017}, rel=1e-9
    )
    one_thread = memory.fit_engine(_points(law, [c for c in cases if c[1] == 1]))["coefficients"]
    assert set(one_thread) == {"base", "per_disk", "per_disk_making"}
    together = [(1000, 1, False), (5000, 1, False), (9000, 2, True), (20000, 2, True), (30000, 1, False)]
    with pytest.raises(ValueError, match="varying independently"):  # threads only ever with making: not separable
        memory.fit_engine(_points(law, together))


def test_the_shipped_fits_reproduce_the_measured_runs():
    """Every measured engine peak within 6 % of its fit (5.3 % shipped: the spread of one size's rows), every host
    finalization within 3 %; and the request covers every measured task with room."""
    model = memory.load()
    for p in model["engine"]:
        predicted = memory.engine_MB(model, p["n_particles"], p["threads"], p["makes_packing"])
        assert predicted == pytest.approx(p["peak_MB"], rel=0.06), p
    for p in model["host"]:
        assert memory.host_MB(model, p["contacts"]) == pytest.approx(p["peak_MB"], rel=0.03), p
    base = model["host_fit"]["coefficients"]["base"]
    for p in model["engine"]:
        request_MB = int(memory.slurm_request(base + p["peak_MB"]).rstrip("M"))
        assert request_MB >= memory.MARGIN * (base + p["peak_MB"])


def test_the_snapshots_and_the_task_peak_follow_the_run():
    model = memory.load()
    params = {"loading": {"axial_strain": 0.3, "export_interval": 0.01}, "engine": {"threads": 2}}
    assert memory.snapshots(params) == 32  # 30 exports, the compacted snapshot and the last
    peak = memory.task_MB(model, params, 70000, True)
    assert peak["task_MB"] == max(model["host_fit"]["coefficients"]["base"] + peak["engine_MB"], peak["host_MB"])
    assert peak["engine_MB"] > memory.task_MB(model, {**params, "engine": {"threads": 1}}, 70000, True)["engine_MB"]
    assert memory.slurm_request(1000.0) == "1536M"
