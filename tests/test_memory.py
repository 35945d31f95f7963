"""The memory a run's task needs (``granscalp.memory``): its fits recover known laws and the measured runs they
ship, (a real engine's peak against the model: ``tests/test_engine_record.py``)."""

from __future__ import annotations

import json

import pytest

from benchmarks import memory_points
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


def test_a_fit_fits_only_the_factors_its_points_vary_in_and_refuses_too_few_points():
    def law(n, threads, makes):
        return 240.0 + n * (0.012 + 0.001 * makes)

    two_threads = memory.fit_engine(
        _points(law, [(1000, 2, False), (10000, 2, True), (30000, 2, False), (70000, 2, True)])
    )
    assert two_threads["coefficients"] == pytest.approx({"base": 240.0, "per_disk": 0.012, "per_disk_making": 0.001})
    with pytest.raises(ValueError, match="more points than"):
        memory.fit_engine([])
    with pytest.raises(ValueError, match="more points than"):
        memory.fit_host([{"contacts": 1e5, "peak_MB": 120.0}])


def test_the_shipped_fits_reproduce_the_measured_runs_and_the_request_covers_them():
    """Every measured engine peak within 10 % of its fit, every host finalization within 5 %; the request for a
    measured task (engine with the host's base, or finalization) is above it.  The bounds are the measurements'
    own spread: the same 1,000-disk scene peaked at 266 MB on 2026-12-16 and 240 MB on 2026-12-22 (8.9 % about the
    fit shipped), and the host's 10,000-disk finalization at 196-197 MB both days with 13 % more contacts the
    second (4.9 %)."""
    model = memory.load()
    base = model["host_fit"]["coefficients"]["base"]
    for p in model["engine"]:
        predicted = memory.engine_MB(model, p["n_particles"], p["threads"], p["makes_packing"])
        assert predicted == pytest.approx(p["peak_MB"], rel=0.10), p
        assert memory.request_MB(memory.slurm_request(base + predicted)) > base + p["peak_MB"], p
    for p in model["host"]:
        predicted = memory.host_MB(model, p["contacts"])
        assert predicted == pytest.approx(p["peak_MB"], rel=0.05), p
        assert memory.request_MB(memory.slurm_request(predicted)) > p["peak_MB"], p


def test_the_task_peak_is_the_engine_with_the_host_base_or_the_finalization_whichever_is_larger():
    model = {
        "engine_fit": {"coefficients": {"base": 250.0, "per_disk": 0.01, "per_disk_thread": 0.002}},
        "host_fit": {"coefficients": {"base": 100.0, "per_contact": 2e-4}},
    }
    params = {"loading": {"axial_strain": 0.3, "export_interval": 0.01}, "engine": {"threads": 2}}
    assert memory.snapshots(params) == 32  # 30 exports, the compacted snapshot and the last
    # 10,000 disks: engine 250 + 10,000 x 0.012 = 370, with the host's base 470; finalization 100 + 2e-4 x 640,000.
    assert memory.task_MB(model, params, 10000, True) == pytest.approx(
        {"engine_MB": 370.0, "host_MB": 228.0, "task_MB": 470.0}
    )
    # 100,000 disks, one thread: engine 1,250 (1,350 with the base); finalization 100 + 2e-4 x 6.4e6 = 1,380.
    one = {**params, "engine": {"threads": 1}}
    assert memory.task_MB(model, one, 100000, False)["task_MB"] == pytest.approx(1380.0)
    assert memory.slurm_request(1000.0) == "1536M"  # 1.5e9 bytes = 1,430.5 MiB, up to 6 x 256
    assert memory.request_MB("1536M") == pytest.approx(1536 * 2**20 / 1e6)
    assert memory.request_MB("2G") == pytest.approx(2 * 2**30 / 1e6)
    assert memory.request_MB("2048") == memory.request_MB("2048M")


def test_new_points_replace_only_those_of_their_label_and_the_file_reads_back(tmp_path):
    """``benchmarks.memory_points``: a label's engine points replaced, other labels' kept (also one that starts
    with the same words), its host points kept when no host table is given; the file it writes is memory.json's."""
    shipped = json.loads(memory_points.MEMORY_FILE.read_text())
    data = {
        **shipped,
        "engine": [{**p, "label": "old"} for p in shipped["engine"]]
        + [{**shipped["engine"][0], "label": "old 2", "peak_MB": 999}],
        "host": [{**p, "label": "old"} for p in shipped["host"]],
    }
    new = [{**shipped["engine"][0], "label": "old", "peak_MB": 300}]
    merged = memory_points.merge(data, new, None, "old")
    assert [p["peak_MB"] for p in merged["engine"]] == [999, 300]
    assert merged["host"] == data["host"]
    merged = memory_points.merge(data, new, [], "old 2")
    assert len(merged["engine"]) == len(shipped["engine"]) + 1
    assert merged["host"] == data["host"]  # 'old 2' had no host points: none replaced
    path = tmp_path / "memory.json"
    path.write_text(memory_points.dumps(shipped))
    assert json.loads(path.read_text()) == shipped
