"""benchmarks/bench_full_box.py and sqp_path.py: groups, iterations, the IPOPT reference, probes."""

from __future__ import annotations

import json

from conftest import load_script

full_box = load_script("benchmarks/bench_full_box.py")
sqp_path = load_script("benchmarks/sqp_path.py")


def test_full_box_groups_count_every_draw_and_report_the_reference(tmp_path):
    out = tmp_path / "fb.json"
    assert full_box.main(["--draws", "8", "--ipopt", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    groups = doc["groups"]
    assert groups["all"]["n"] == 8
    assert sum(groups[g]["n"] for g in ("met", "not met") if g in groups) == 8
    for row in groups.values():
        assert 1 <= row["sqp_iterations_median"] <= 60
        assert 0.0 <= row["sqp_at_cap_fraction"] <= 1.0
        assert row["ipopt_iterations_median"] >= 1
        # IPOPT converges to 1e-12; sqp from the same start stops no lower than a local
        # minimum of the same cost, so it cannot lie far below
        assert row["sqp_cost_above_ipopt_median"] > -1e-3
    assert sum(groups["all"]["sqp_status"].values()) == 8


def test_blocks_of_draws_give_each_allocator_the_same_draws_in_the_same_order(tmp_path):
    docs = []
    for block in ("1", "3"):
        out = tmp_path / f"fb{block}.json"
        assert full_box.main(["--draws", "7", "--block", block, "--out", str(out)]) == 0
        docs.append(json.loads(out.read_text()))
    assert [d["block"] for d in docs] == [1, 3]
    for key in ("sqp_status", "neural_status", "sqp_iterations_median", "n"):
        assert docs[0]["groups"]["all"][key] == docs[1]["groups"]["all"][key]


def test_tighter_caps_are_timed_and_never_beat_the_converged_cost(tmp_path):
    out = tmp_path / "caps.json"
    assert full_box.main(["--draws", "6", "--caps", "5,20", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    caps = doc["caps"]
    assert list(caps) == ["5", "20", "60"]  # the default cap is always among them
    for rows in caps.values():
        assert rows["all"]["median_us"] > 0
        # every accepted iteration lowers the cost and the capped run is a prefix of the
        # converged one from the same start, so it can lie only above it
        assert rows["all"]["cost_above_converged_median"] >= 0.0
    # a longer prefix of the same descent ends no higher
    assert (caps["20"]["all"]["cost_above_converged_median"]
            <= caps["5"]["all"]["cost_above_converged_median"])
    share = doc["groups"]["all"]["sqp_at_cap_with_bound_fraction"]
    assert share is None or 0.0 <= share <= 1.0


def test_sqp_path_probes_are_prefixes_of_the_converged_descent(tmp_path):
    out = tmp_path / "path.json"
    assert sqp_path.main(["--draws", "4", "--probes", "2,6", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert list(doc["methods"]) == list(sqp_path.METHODS)
    for m in doc["methods"].values():
        assert list(m["probes"]) == ["2", "6"]
        early, late = m["probes"]["2"], m["probes"]["6"]
        assert 0 < late["n"] <= early["n"] <= 4  # only draws still iterating are probed
        for row in (early, late):
            # a stopped run is a prefix of the converged one from the same start
            assert row["cost_above_converged_median"] >= 0.0
            assert row["distance_left_median"] >= 0.0
            assert 0.0 <= row["indefinite_fraction"] <= 1.0
        assert m["converged"]["n"] == 4
        assert m["iterations_median"] >= 1
