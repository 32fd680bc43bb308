"""The documentation in the repository stays true to the code."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tiltbench

ROOT = Path(tiltbench.__file__).parent.parent


def test_parameters_doc_is_current():
    """docs/parameters.md is generated from the dataclasses; a changed default must show."""
    out = subprocess.run([sys.executable, str(ROOT / "docs" / "make_parameters.py"), "--check"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, "run `python docs/make_parameters.py` " + out.stderr


def test_every_parameter_has_a_documented_source():
    text = (ROOT / "docs" / "parameters.md").read_text()
    rows = [r for r in text.splitlines() if r.startswith("| `")]
    assert len(rows) > 100
    empty = [r for r in rows if r.rstrip().endswith("|  |")]
    assert empty == []


def test_docstrings_cite_files_that_exist():
    """Every ``docs/…``, ``tiltbench/…``, ``benchmarks/…`` path a docstring cites exists."""
    missing = []
    for path in (ROOT / "tiltbench").rglob("*.py"):
        for m in re.finditer(r"``((?:docs|tiltbench|benchmarks|tests)/[\w/*-]+\.\w+)``",
                             path.read_text()):
            cited = m.group(1)
            if "*" in cited:
                if not list(ROOT.glob(cited)):
                    missing.append(f"{path.name}: {cited}")
            elif not (ROOT / cited).exists():
                missing.append(f"{path.name}: {cited}")
        assert "DESIGN" not in path.read_text() and "PARAMETERS.md" not in path.read_text()
    assert missing == []


def _python_blocks(path: Path) -> list[str]:
    """The ```python blocks of a Markdown file, in order."""
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


def _run_blocks(blocks: list[str], where: str) -> None:
    namespace: dict = {"__name__": "__readme__"}
    for i, code in enumerate(blocks):
        try:
            exec(compile(code, f"{where} block {i + 1}", "exec"), namespace)  # noqa: S102
        except Exception as exc:  # pragma: no cover - the message is the point
            raise AssertionError(f"{where} block {i + 1} fails: {exc!r}\n{code}") from exc


def _pages() -> str:
    """README and every docs page, where the tables tested below live."""
    return "\n".join(p.read_text() for p in [ROOT / "README.md",
                                              *sorted((ROOT / "docs").glob("*.md"))])


def test_readme_quick_start_is_the_example_it_names():
    """The README's one snippet is examples/quickstart.py (run by tests/test_examples.py)."""
    (block,) = _python_blocks(ROOT / "README.md")
    assert block == (ROOT / "examples" / "quickstart.py").read_text().split('"""\n\n', 1)[1]


def test_readme_is_an_entrance():
    """README ≤ 250 lines; no run history; the two set-up commands."""
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert not re.search(r"session|20\d\d-\d\d-\d\d|this machine", text, flags=re.I)
    bash = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    assert bash[0].strip().endswith("tiltbench bench") and "torch==2.13.0" in bash[0]
    assert "pytest -q -n 2" in bash[1]  # what .ci/run runs
    assert "run_pytest -q -n 2 --durations" in (ROOT / ".ci" / "run").read_text()


def test_readme_and_results_page_are_their_results_files():
    out = subprocess.run([sys.executable, str(ROOT / "docs" / "make_results.py"), "--check"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_guides_state_no_run_history():
    """Guides speak of the package now: no sessions, no dated narrative."""
    found = []
    for p in sorted((ROOT / "docs").glob("*.md")):
        for k, line in enumerate(p.read_text().splitlines()):
            if re.search(r"\bsession\b|\bthis machine\b", line, flags=re.I) or \
                    (p.name != "results.md" and re.search(r"20\d\d-\d\d-\d\d", line)):
                found.append(f"{p.name}:{k + 1}: {line.strip()[:80]}")
    assert found == []


def test_measurement_logs_name_runs_not_sessions():
    """The results logs under docs/measurements record each run's date as data, and never
    tell the story of a session or of "this machine"."""
    found = []
    for p in sorted((ROOT / "docs" / "measurements").rglob("*.md")):
        for k, line in enumerate(p.read_text().splitlines()):
            if re.search(r"\bsessions?\b|\bthis machine\b", line, flags=re.I):
                found.append(f"{p.relative_to(ROOT)}:{k + 1}: {line.strip()[:80]}")
    assert found == []


def test_docs_python_blocks_run():
    for path in sorted((ROOT / "docs").glob("*.md")):
        blocks = [b for b in _python_blocks(path) if "stable_baselines3" not in b]
        _run_blocks(blocks, str(path.relative_to(ROOT)))


@pytest.mark.slow
def test_docs_training_blocks_run():
    pytest.importorskip("stable_baselines3")
    for path in sorted((ROOT / "docs").glob("*.md")):
        blocks = _python_blocks(path)
        if any("stable_baselines3" in b for b in blocks):
            _run_blocks(blocks, str(path.relative_to(ROOT)))


def test_readme_export_table_matches_its_results_file():
    """The C-export table is docs/measurements/export_c.json (benchmarks/bench_export_c.py)."""
    import json

    data = json.loads((ROOT / "docs" / "measurements" / "export_c.json").read_text())
    text = _pages()
    for vehicle, r in data["vehicles"].items():
        w, n = r["wls"], r["neural"]
        c, p = n["eq9_cost_over_teacher"]["c"], n["eq9_cost_over_teacher"]["python"]

        def e(value: float) -> str:
            return f"{value:.1e}".replace("e-0", "e-")

        row = (f"| {vehicle} | {e(w['difference_over_travel']['max'])} | "
               f"{w['c_call_us']:.1f} / {w['python_allocate_us']:.1f} | "
               f"{e(n['difference_over_travel']['max'])} | "
               f"{c['median']:.3f} / {c['p95']:.3f}; {p['median']:.3f} / {p['p95']:.3f} | "
               f"{n['c_call_us']:.1f} / {n['python_allocate_us']:.1f} |")
        assert row in text, row


def test_api_reference_builds_with_warnings_as_errors(tmp_path):
    """``mkdocs build --strict`` (mkdocs.yml): every docstring renders, every link resolves."""
    pytest.importorskip("mkdocstrings")
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d",
                          str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    page = (tmp_path / "site" / "api" / "allocators" / "index.html").read_text()
    # the reference documents the allocators, with the docstrings' cross-references as links
    assert 'id="tiltbench.allocators.wls.solve_wls"' in page
    assert 'href="#tiltbench.allocators.neural.NeuralAllocator"' in page
    assert ":class:" not in page and "``" not in page


def test_api_reference_names_every_module():
    """Each module of the package has a ``::: module`` entry in docs/api/ (nothing hidden)."""
    pages = "\n".join(p.read_text() for p in (ROOT / "docs" / "api").glob("*.md"))
    listed = set(re.findall(r"^::: ([\w.]+)$", pages, flags=re.M))
    modules = {".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
               for p in (ROOT / "tiltbench").rglob("*.py")}
    assert sorted(modules - listed) == []


def test_readme_plant_table_matches_its_results_file():
    """The model-vs-plants table is docs/measurements/plants/pvtol/results.json."""
    import json

    from tiltbench.eval.metrics import percent_change
    from tiltbench.eval.report import _fmt, _spread

    doc = json.loads((ROOT / "docs" / "measurements" / "plants" / "pvtol" /
                      "results.json").read_text())
    text = _pages()
    for sc, ch in (("pitch_steps", "psi"), ("yaw_steps", "theta")):
        by = {(r["allocator"], r["seed"]): r["metrics"]["cross_coupling_mse"][ch]
              for r in doc["runs"] if r["scenario"] == sc}
        seeds = sorted({s for _, s in by if s > 0})
        m0, s0 = by["mixer", 0], by["svd", 0]
        mp, sp = [by["mixer", k] for k in seeds], [by["svd", k] for k in seeds]
        change = _spread([percent_change(a, b) for a, b in zip(mp, sp, strict=True)])
        row = (f"| {sc} | {ch} | {_fmt(m0)} | {_fmt(s0)} | {_fmt(percent_change(m0, s0))} | "
               f"{_spread(mp)} | {_spread(sp)} | {change} |")
        assert row in text, row


def test_readme_calibrated_bench_table_matches_its_results_file():
    """The calibrated seed 000 bench table is docs/measurements/pvtol_bench.json."""
    import json

    doc = json.loads((ROOT / "docs" / "measurements" / "pvtol_bench.json").read_text())
    text = _pages()
    for r in doc["rows"]:
        kind = "tracking" if r["kind"] == "tracking" else "cross-coupling"
        row = (f"| {r['experiment']} | {r['axis']} {kind} | {r['seed_mixer']:.2f} | "
               f"{r['seed_svd']:.2f} | {r['seed_change_pct']:+.1f} | {r['mixer']:.2f} | "
               f"{r['svd']:.2f} | {r['change_pct']:+.1f} |")
        assert row in text, row
    c = doc["calibrated"]
    assert f"arm imbalance {c['arm_imbalance_m'] * 1e3:.2f} mm" in text


def test_readme_scaling_tables_match_their_results_file():
    """The How-cost-grows tables are docs/measurements/scaling.json (benchmarks/scaling.py)."""
    import json

    doc = json.loads((ROOT / "docs" / "measurements" / "scaling.json").read_text())
    text = _pages()
    g = doc["growth"]
    keys = ("piu", "wls", "qp", "sqp", "neural", "solve_wls", "daqp")
    for r in doc["allocators"]["pvtol"] + doc["allocators"]["seed_vehicles"]:
        cells = [f"{r[k]:.0f}" if r.get(k) is not None else "–" for k in keys]
        assert f"| {r['vehicle']} | {r['n_u']} | " + " | ".join(cells) + " |" in text
    slopes = " | ".join(f"{g['allocators'][k]:.2f}" if k in g["allocators"] else "–"
                        for k in keys)
    assert f"(log-log slope, time ∝ n_u^s) | | {slopes} |" in text
    for v, rows in doc["envs"].items():
        at = {r["num_envs"]: r["env_steps_per_s"] for r in rows}
        assert (f"| {v} | {at[1]:,.0f} | {at[256]:,.0f} | {at[4096]:,.0f} | {at[65536]:,.0f} | "
                f"{g['envs'][v]['us_per_env_step']:.2f} |") in text
    assert ", ".join(f"{r['n_envs']}: {r['env_steps_per_s']:,.0f}" for r in doc["ppo"]) in text
    for f in doc["figures"]:
        assert (ROOT / "docs" / "measurements" / f).exists()


@pytest.mark.slow
def test_scaling_benchmark_runs(tmp_path):
    """benchmarks/scaling.py end to end at its quick sizes (figures and JSON written)."""
    pytest.importorskip("stable_baselines3")
    import json

    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "scaling.py"), "--quick",
                          "--out", str(tmp_path / "s.json")], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    doc = json.loads((tmp_path / "s.json").read_text())
    assert len(doc["allocators"]["pvtol"]) == 2 and set(doc["envs"]) == {
        "pvtol", "quadplane", "tiltrotor", "quadrotor"}
    assert all((tmp_path / f).exists() for f in doc["figures"])


def test_readme_env_speed_table_is_its_results_file():
    """The env-speed table is the first run in docs/measurements/bench_envs.md, row by row."""
    results = (ROOT / "docs" / "measurements" / "bench_envs.md").read_text()
    text = _pages()
    start = text.index("Speed, `python benchmarks/bench_envs.py")
    rows = [line for line in text[start:].split("\n\n")[1].splitlines()
            if line.startswith("| ") and "---" not in line]
    assert len(rows) >= 18
    first = results.split("\n## ")[1]
    for row in rows:
        assert row in first, row


def test_readme_quadplane_bench_table_matches_its_results_file():
    """The quad-plane table of the Benchmark section is docs/measurements/bench_all.json."""
    import json

    import numpy as np

    doc = json.loads((ROOT / "docs" / "measurements" / "bench_all.json").read_text())
    runs = {r["allocator"]: r["metrics"] for r in doc["runs"]
            if r["vehicle"] == "quadplane" and r["scenario"] == "manoeuvre" and r["seed"] == 0}
    labels = {"piu": "piu", "wls (seed W_u)": "wls", "wls, W_u = I": "wls_identity",
              "wls_local δc = 10°": "wls_local_10", "wls_local δc = 5°": "wls_local_5",
              "sqp": "sqp", "neural": "neural", "neural_refined": "neural_refined"}
    text = _pages()
    table = text[text.index("| allocator | outcome | position RMS [m]"):].split("\n\n")[0]
    rows = [r.split("|")[1:-1] for r in table.splitlines()[2:]]
    assert len(rows) == len(labels)
    for cells in rows:
        label, _, pos, att, tilt, solve = (c.strip() for c in cells)
        m = runs[labels[label]]
        t = m["tracking_mse"]
        want = [np.sqrt(np.mean([t[k] for k in ("x", "y", "z")])),
                np.sqrt(np.mean([t[k] for k in ("phi", "theta")])), m["tilt_variation"]]
        for shown, value in zip((pos, att, tilt), want, strict=True):
            assert float(shown) == pytest.approx(value, rel=6e-3), (label, shown, value)
        assert abs(float(solve) - m["solve_time_us_median"]) < 1.0, (label, solve)


def test_readme_training_throughput_table_matches_its_results_file():
    """The PPO throughput table's numbers are rows of docs/measurements/bench_training.md."""
    results = (ROOT / "docs" / "measurements" / "bench_training.md").read_text()
    text = _pages()
    table = text[text.index("| env | mode | batched (64 envs)"):].split("\n\n")[0]

    def numbers(row: str) -> tuple[str, tuple[str, ...]]:
        cells = [c.strip() for c in row.split("|")[1:-1]]
        return cells[0].removeprefix("tiltbench/"), tuple(cells[2:])

    measured = {numbers(r) for r in results.splitlines() if r.startswith("| tiltbench/")}
    rows = [numbers(r) for r in table.splitlines()[2:]]
    assert len(rows) == 8
    for row in rows:
        assert row in measured, row


def test_readme_neural_tables_are_their_results_file():
    """Both neural-allocator tables are rows of docs/measurements/bench_neural.md."""
    results = (ROOT / "docs" / "measurements" / "bench_neural.md").read_text()
    text = _pages()
    for head in ("| vehicle | held-out (teacher converged)", "| vehicle | runtime one call"):
        table = text[text.index(head):].split("\n\n")[0].splitlines()
        assert len(table) == 5
        for row in table:
            assert row in results, row


def _table(head: str) -> list[list[str]]:
    text = _pages()
    rows = text[text.index(head):].split("\n\n")[0].splitlines()[2:]
    return [[c.strip() for c in r.split("|")[1:-1]] for r in rows]


def _close(shown: str, value: float) -> bool:
    return float(shown) == pytest.approx(value, rel=6e-3, abs=6e-4)


def test_readme_agent_tables_are_their_results_files():
    """The quad-plane and tiltrotor agent tables are the committed benchmark runs and
    training metrics (docs/measurements/)."""
    import json

    meas = ROOT / "docs" / "measurements"
    runs: dict = {}
    for run in json.loads((meas / "bench_quadplane_policy.json").read_text())["runs"]:
        if run["scenario"] != "manoeuvre":  # the table is the seed's manoeuvre
            continue
        t = run["metrics"]["tracking_mse"]
        runs.setdefault(run["allocator"], []).append(
            (np.mean([t[c] for c in "xyz"]), np.mean([t["phi"], t["theta"]]),
             run["metrics"]["terminated"]))
    labels = {"INDI": "sqp", "PPO, actuator": "policy:quadplane-actuator-ppo",
              "PPO, pseudo": "policy:quadplane-pseudo-ppo"}
    rows = _table("| quad-plane | budget |")
    assert len(rows) == 3
    for row in rows:
        got = runs[next(v for k, v in labels.items() if row[0].startswith(k))]
        for col, k in ((2, 0), (3, 1)):
            for shown, value in zip(row[col].split(" / "), [g[k] for g in got], strict=True):
                assert _close(shown, value), (row[0], shown, value)
        assert row[4] == f"{sum(g[2] for g in got)} of {len(got)}"
    runs = {}
    for run in json.loads((meas / "bench_tiltrotor_policy.json").read_text())["runs"]:
        m = run["metrics"]
        runs.setdefault(run["allocator"], []).append(
            (m["tracking_mse"]["theta"], m["tracking_mse"]["z"],
             m["cross_coupling_mse"]["phi"], m["cross_coupling_mse"]["psi"]))
    rows = _table("| tiltrotor transition | pitch")
    for row, label in zip(rows, ("nullspace", "policy:tiltrotor-transition-ppo"), strict=True):
        for col in range(4):
            for shown, value in zip(row[1 + col].split(" / "), [g[col] for g in runs[label]],
                                    strict=True):
                assert _close(shown, value), (label, col, shown, value)
    rows = _table("| phase | PPO |")
    assert [r[0] for r in rows] == ["vtol", "transition_1", "transition_2", "transition_3",
                                    "level"]
    for row in rows:
        m = json.loads((meas / "tiltrotor_hold_ppo" / f"{row[0]}_metrics.json").read_text())
        for col, who in ((1, "agent"), (2, "classical")):
            track, cross = row[col].split(" / ")
            assert _close(track, m[who]["tracking_mse"]) and \
                _close(cross, m[who]["cross_coupling_mse"]), (row[0], who)
        ratio = m["agent"]["tracking_mse"] / m["classical"]["tracking_mse"]
        assert abs(float(row[3]) - ratio) < 0.006, (row[0], ratio)
        assert abs(float(row[4]) - m["train_seconds"]) < 1


def test_readme_pvtol_agent_table_is_its_benchmark():
    """The classical and shipped rows of the PVTOL agent table are bench_pvtol_policy.json."""
    import json

    runs = {(r["allocator"], r["scenario"]): r["metrics"] for r in json.loads(
        (ROOT / "docs" / "measurements" / "bench_pvtol_policy.json").read_text())["runs"]}
    rows = _table("| agent | budget | pitch steps: tracking / cross-coupling")
    labels = {"PID + `svd`": "svd", "**PPO, PVTOL-v0 actuator**": "policy:pvtol-actuator-ppo",
              "**PPO, PVTOL-v0 pseudo**": "policy:pvtol-pseudo-ppo"}
    checked = 0
    for row in rows:
        label = next((v for k, v in labels.items() if row[0].startswith(k)), None)
        if label is None:
            continue
        checked += 1
        for col, scenario, axes in ((2, "pitch_steps", ("theta", "psi")),
                                    (3, "yaw_steps", ("psi", "theta"))):
            m = runs[(label, scenario)]
            track, cross = row[col].replace("*", "").split(" / ")
            assert _close(track, m["tracking_mse"][axes[0]]), (label, scenario)
            assert _close(cross, m["cross_coupling_mse"][axes[1]]), (label, scenario)
    assert checked == 3


def test_agents_doc_table_is_its_runs_metrics():
    """docs/agents.md's table of quad-plane runs is their committed metrics.json."""
    import json

    text = (ROOT / "docs" / "agents.md").read_text()
    rows = text[text.index("| run (`docs/measurements/quadplane_agents/`)"):].split("\n\n")[0]
    rows = [[c.strip() for c in r.split("|")[1:-1]] for r in rows.splitlines()[2:]]
    folders = {p.name for p in (ROOT / "docs" / "measurements" / "quadplane_agents").iterdir()
               if (p / "metrics.json").exists()}
    assert {r[0].strip("`") for r in rows} == folders and len(rows) == len(folders)
    for row in rows:
        name = row[0].strip("`")
        m = json.loads((ROOT / "docs" / "measurements" / "quadplane_agents" / name /
                        "metrics.json").read_text())
        assert int(row[2].replace(",", "")) == m["timesteps"]
        assert abs(float(row[3]) - m["train_seconds"]) < 1
        agent, classical = row[4].split(" / ")
        assert _close(agent, m["agent"]["tracking_mse"]), name
        assert _close(classical, m["classical"]["tracking_mse"]), name
        t = m["per_scenario"]["agent"]["manoeuvre/1000000"]["tracking_mse"]
        pos, att = row[5].split(" / ")
        assert _close(pos, np.mean([t[c] for c in "xyz"])), name
        assert _close(att, np.mean([t["phi"], t["theta"]])), name


@pytest.mark.parametrize("vehicle,summary,arms", [
    ("PVTOL", "action_spaces_pvtol_400k.md",
     ["actuator", "pseudo:svd", "pseudo:wls", "pseudo:sqp", "pseudo:neural"]),
    ("tiltrotor", "action_spaces_tiltrotor_500k.md",
     ["actuator", "pseudo:nullspace", "pseudo:wls", "pseudo:sqp", "pseudo:neural"]),
    ("quad-plane", "action_spaces_quadplane_400k.md",
     ["actuator", "pseudo:wls", "pseudo:neural", "pseudo:sqp"]),
])
def test_readme_action_space_table_is_its_summary(vehicle, summary, arms):
    """Each vehicle's action-space table: rows of its summary in docs/measurements/."""
    results = (ROOT / "docs" / "measurements" / summary).read_text()
    rows = _table(f"| {vehicle} arm | tracking MSE, mean (min–max)")
    assert [r[0] for r in rows] == arms
    for row in rows:
        assert "| " + " | ".join(row) + " |" in results, row


def test_readme_overhead_table_is_its_results_file():
    """The allocate()-overhead table is docs/measurements/overhead.json, row by row."""
    import json

    doc = json.loads((ROOT / "docs" / "measurements" / "overhead.json").read_text())
    fused = [r for r in doc["rows"] if r["fused"]]
    table = _table("| vehicle | allocator | `allocate()` [µs] | solve [µs] | overhead [µs]")
    assert len(table) == len(fused) > 0
    for cells, r in zip(table, fused, strict=True):
        assert cells[:2] == [r["vehicle"], f"`{r['allocator']}`"]
        want = (r["allocate_us"], r["solve_us"], r["overhead_us"],
                r["python_path"]["overhead_us"])
        assert [float(c) for c in cells[2:]] == [round(w, 1) for w in want], cells
    others = [r["overhead_us"] for r in doc["rows"] if not r["fused"]]
    text = _pages()
    assert f"{min(others):.1f}–{max(others):.1f} µs of overhead" in text

    def span(rows: list[dict]) -> str:
        values = [r["overhead_us"] for r in rows]
        return f"{min(values):.1f}–{max(values):.1f} µs"

    assert f"costs {span(fused)} around the solver" in text
    for name in ("wls", "neural"):
        assert f"{span([r for r in fused if r['allocator'] == name])} for `{name}`" in text


def test_readme_solver_table_is_its_results_file():
    """The Allocator-speed table is the newest run in docs/measurements/bench_allocators.md."""
    results = (ROOT / "docs" / "measurements" / "bench_allocators.md").read_text()
    newest = results.split("\n## ")[1]
    rows = _table("| solver | median [µs] | p99 [µs] |")
    assert len(rows) >= 8
    for cells in rows:
        assert "| " + " | ".join(cells) + " |" in newest, cells


def test_plants_doc_wind_table_is_its_results_file():
    """docs/plants.md's wind table is benchmarks/wind.py's table of docs/measurements/wind.json."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("wind_bench", ROOT / "benchmarks" / "wind.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    doc = json.loads((ROOT / "docs" / "measurements" / "wind.json").read_text())
    assert doc["command"].startswith("python benchmarks/wind.py")
    assert {r["wind"] for r in doc["runs"]} == {"calm", "light", "moderate", "severe"}
    assert mod.table(doc).strip() in (ROOT / "docs" / "plants.md").read_text()


def test_readme_quadrotor_agent_table_is_its_benchmark():
    """The quadrotor agent table is docs/measurements/bench_quadrotor_policy.json."""
    import json

    doc = json.loads((ROOT / "docs" / "measurements" / "bench_quadrotor_policy.json")
                     .read_text())
    runs = {(r["allocator"], r["scenario"]): r["metrics"] for r in doc["runs"]}
    rows = _table("| quadrotor | attitude steps")
    assert len(rows) == 2
    for row, who in zip(rows, ("wls", "policy:quadrotor-actuator-ppo"), strict=True):
        att, alt = runs[(who, "attitude_steps")], runs[(who, "altitude_step")]
        cells = [(row[1], [att["tracking_mse"][c] for c in ("phi", "theta")]),
                 (row[2], [att["cross_coupling_mse"][c] for c in ("z", "psi")]),
                 (row[3], [alt["tracking_mse"]["z"]]),
                 (row[4], [alt["cross_coupling_mse"][c] for c in ("phi", "theta", "psi")])]
        for cell, values in cells:
            for shown, value in zip(cell.split(" / "), values, strict=True):
                assert _close(shown, value), (who, shown, value)
        assert row[5] == f"{int(att['success']) + int(alt['success'])} of 2"


def test_readme_seed_scale_study_is_its_results_file():
    """The §5 sentence at the seed's 7000 × 300 states the committed study's figures."""
    import json

    lm = json.loads((ROOT / "docs/measurements/monte_carlo_seed/results.json").read_text())[
        "local_minima"]
    text = " ".join(_pages().split())
    want = (f"within 10 % of the best of {lm['n_starts']} starts in "
            f"{100 * lm['fraction_within_10pct']:.1f} % of the {lm['n_tests']} draws "
            f"(the seed: {100 * lm['seed_fraction_within_10pct']:.1f} %): "
            f"{100 * lm['fraction_within_10pct_feasible']:.1f} % of the {lm['n_feasible']} "
            f"draws whose demand can be met, {100 * lm['fraction_within_10pct_infeasible']:.1f}"
            f" % of the {lm['n_infeasible']} that no start meets")
    assert want in text
    assert (lm["n_tests"], lm["n_starts"]) == (7000, 300)


def _make_results():
    import importlib.util
    spec = importlib.util.spec_from_file_location("make_results", ROOT / "docs" / "make_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_headline_says_when_its_comparison_flips_off_the_model(monkeypatch):
    mr = _make_results()
    monkeypatch.setattr(mr, "off_model", lambda vehicle: {"plants": [5.0, 15.0], "noise": []})
    assert mr.off_model_words("pvtol", -60.0) == \
        "; on 2 drawn plants +10.0 ± 5.0 % — the sign flips"
    assert "flips" not in mr.off_model_words("pvtol", 30.0)
    monkeypatch.setattr(mr, "off_model", lambda vehicle: {"plants": [], "noise": []})
    assert mr.off_model_words("quadrotor", 1.0) == "; measured on the design model only"


def test_every_headline_is_reported_off_the_model_too():
    mr = _make_results()
    doc = json.loads((ROOT / "docs" / "measurements" / "bench_all.json").read_text())
    for vehicle, text in mr.headlines(doc).items():
        assert "with sensor noise alone" in text, vehicle
        if vehicle != "quadrotor":  # no drawn-plant preset is committed for it
            assert "drawn plants" in text, vehicle


def test_table4_delay_table_matches_its_results_file():
    """docs/benchmark.md's Table 4 delay table is docs/measurements/quadplane_table4.json."""
    import json

    doc = json.loads((ROOT / "docs" / "measurements" / "quadplane_table4.json").read_text())
    text = _pages()
    table = text[text.index("| allocator | seed 001 Table 4 |"):].split("\n\n")[0]
    lines = table.splitlines()
    delays = [c.strip() for c in lines[0].split("|")[3:-1]]
    ks = sorted({r["imu_delay_periods"] for r in doc["runs"]})
    assert delays == [f"{k * doc['control_dt_s'] * 1e3:.0f} ms" for k in ks]
    words = {"successful": "successful", "partially successful": "partial", "failed": "failed"}
    rows = [[c.strip() for c in r.split("|")[1:-1]] for r in lines[2:]]
    assert len(rows) == len(doc["seed_table4"])
    for name, seed, *cells in rows:
        name = name.strip("`")
        assert seed == doc["seed_table4"][name]
        want = [words[next(r["outcome"] for r in doc["runs"] if r["allocator"] == name
                           and r["imu_delay_periods"] == k)] for k in ks]
        assert cells == want, name
