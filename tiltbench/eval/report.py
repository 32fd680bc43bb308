"""The benchmark's Markdown report and PNG plots, from ``results.json`` and the run series.

Units (also printed in the report): tracking and cross-coupling MSE in deg² for angles, m² for
positions and (m/s)² for speeds (seed 000 Table 5 uses deg²); residual in the pseudo-control's
units (N m for the PVTOL and the tiltrotor, m/s² and rad/s² mixed for the quad-plane); tilt
variation in rad/s; energy in J; solve time in µs per call from Python on the machine named in
the report.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tiltbench.allocators.edms import attainable_max, rcai
from tiltbench.artefacts import atomic_write, atomic_write_with
from tiltbench.eval.metrics import ANGLE_CHANNELS, percent_change
from tiltbench.eval.runs import tilt_indices
from tiltbench.vehicles import get_profile, make_vehicle

UNITS = ("MSE: deg² (angles), m² (positions), (m/s)² (speeds). Residual RMS: norm of "
         "allocated − demanded pseudo-control (N m; quad-plane m/s² and rad/s²). Saturation: "
         "share of samples with a command at a bound. Tilt variation: Σ|Δ tilt command| per "
         "second [rad/s]; HF share: power of the tilt commands above 5 Hz. Energy: J, from the "
         "Table 4 thrust-efficiency model (tiltrotor only). Solve time: µs per allocate() call.")


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    if isinstance(x, float):
        if x == 0:
            return "0"
        if abs(x) >= 1e4 or abs(x) < 1e-3:
            return f"{x:.{digits - 1}e}"
        return f"{x:.{digits}g}"
    return str(x)


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _summary_rows(runs: list[dict[str, Any]]) -> list[list[Any]]:
    rows = []
    for r in runs:
        m = r["metrics"]
        track = m.get("tracking_mse", {})
        cross = m.get("cross_coupling_mse", {})
        rows.append([r["vehicle"], r["allocator"], r["scenario"], r["seed"],
                     m.get("success"),
                     ", ".join(f"{k} {_fmt(v)}" for k, v in track.items()) or "–",
                     ", ".join(f"{k} {_fmt(v)}" for k, v in cross.items()) or "–",
                     m.get("residual_rms"), m.get("saturation_fraction"),
                     m.get("tilt_variation"), m.get("energy_j"),
                     m.get("solve_time_us_median"), m.get("solve_time_us_p99"),
                     r.get("error") or m.get("failure") or ""])
    return rows


def _nominal(runs: list[dict[str, Any]], vehicle: str) -> list[dict[str, Any]]:
    return [r for r in runs if r["vehicle"] == vehicle and r["seed"] == 0 and not r["error"]]


def _perturbed(runs: list[dict[str, Any]], vehicle: str
               ) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """Runs of seeds > 0 (drawn plants) by ``(scenario, allocator)``, failed ones included."""
    out: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in runs:
        if r["vehicle"] == vehicle and r["seed"] > 0:
            out.setdefault((r["scenario"], r["allocator"]), []).append(r)
    return out


def _spread(values: list[float]) -> str:
    """``mean ± std`` over seeds (``–`` when none)."""
    vals = [float(v) for v in values if v is not None and np.isfinite(v)]
    if not vals:
        return "–"
    return f"{_fmt(float(np.mean(vals)))} ± {_fmt(float(np.std(vals)))}"


def _plants_section(runs: list[dict[str, Any]]) -> list[str]:
    """Every (vehicle, scenario, allocator): the design model against the drawn plants."""
    rows = []
    for v in dict.fromkeys(r["vehicle"] for r in runs):
        nom = {(r["scenario"], r["allocator"]): r for r in runs
               if r["vehicle"] == v and r["seed"] == 0}
        for key, group in _perturbed(runs, v).items():
            ok = [g for g in group if not g.get("error")]
            n0 = nom.get(key)
            m0 = n0["metrics"] if n0 is not None and not n0.get("error") else {}
            for kind, label in (("tracking_mse", "tracking"),
                                ("cross_coupling_mse", "cross-coupling")):
                chans = dict.fromkeys([*m0.get(kind, {}),
                                       *[c for g in ok for c in g["metrics"].get(kind, {})]])
                for ch in chans:
                    rows.append([v, key[0], key[1], f"{label} {ch}", m0.get(kind, {}).get(ch),
                                 _spread([g["metrics"].get(kind, {}).get(ch) for g in ok]),
                                 f"{sum(bool(g['metrics'].get('success')) for g in group)}"
                                 f" / {len(group)}"])
    if not rows:
        return []
    return ["## Design model and perturbed plants", "",
            "Seed 0 flies the model the allocators and controllers were designed on; every "
            "other seed flies a plant drawn from the vehicle profile's `PlantProfile` "
            "(parameters, sensor noise and delay, servo offsets and backlash; "
            "`results.json` records each one under `plant`), with randomised actuators. "
            "Perturbed: mean ± standard deviation over those seeds (successful runs).", "",
            _table(["vehicle", "scenario", "allocator", "MSE", "model", "perturbed plants",
                    "perturbed runs that succeed"], rows), ""]


def _mixer_vs_svd_section(runs: list[dict[str, Any]], vehicle: str) -> list[str]:
    nom = _nominal(runs, vehicle)
    by = {(r["scenario"], r["allocator"]): r["metrics"] for r in nom}
    if not ({"mixer", "svd"} <= {a for _, a in by}):
        return []
    rows, reading = [], []
    for scen in dict.fromkeys(r["scenario"] for r in nom):
        if (scen, "mixer") not in by or (scen, "svd") not in by:
            continue
        mm, ms = by[scen, "mixer"], by[scen, "svd"]
        for kind in ("tracking_mse", "cross_coupling_mse"):
            for ch in mm[kind]:
                a, b = mm[kind][ch], ms[kind][ch]
                rows.append([scen, ch, "tracking" if kind == "tracking_mse" else
                             "cross-coupling", a, b, percent_change(a, b) if a else None])
                if kind == "cross_coupling_mse":
                    reading.append(f"{scen}: svd's cross-coupling on {ch} is "
                                   f"{'lower' if b < a else 'higher'} than the mixer's "
                                   f"({_fmt(b)} vs {_fmt(a)} deg²).")
    pert = _perturbed(runs, vehicle)
    prows = []
    for scen in dict.fromkeys(r["scenario"] for r in nom):
        mix = {g["seed"]: g["metrics"] for g in pert.get((scen, "mixer"), []) if not g["error"]}
        svd = {g["seed"]: g["metrics"] for g in pert.get((scen, "svd"), []) if not g["error"]}
        seeds = sorted(set(mix) & set(svd))
        if not seeds:
            continue
        for ch in mix[seeds[0]]["cross_coupling_mse"]:
            a = [mix[k]["cross_coupling_mse"][ch] for k in seeds]
            b = [svd[k]["cross_coupling_mse"][ch] for k in seeds]
            prows.append([scen, ch, len(seeds), _spread(a), _spread(b),
                          _spread([percent_change(x, y) for x, y in zip(a, b, strict=True)
                                   if x])])
    if prows:
        reading.append("On the drawn plants (seeds > 0, same plant for both allocators):")
    return ["## PVTOL bench (seed 000 §3.1, Table 5)", "",
            _table(["scenario", "axis", "error", "MSE mixer [deg²]", "MSE svd [deg²]",
                    "change [%]"], rows), "", " ".join(reading), "",
            *([_table(["scenario", "axis", "plants", "cross-coupling mixer [deg²]",
                       "cross-coupling svd [deg²]", "change [%]"], prows), ""]
              if prows else []),
            "The seed reports the SVD allocator reducing cross-coupling against the "
            "decentralised mixer in both experiments (its Table 5).", ""]


def _tilts_section(runs: list[dict[str, Any]], vehicle: str) -> list[str]:
    nom = _nominal(runs, vehicle)
    if not nom:
        return []
    rows = []
    for r in nom:
        m = r["metrics"]
        t = m["tracking_mse"]
        pos, att = (float(np.sqrt(np.mean([t[k] for k in keys if k in t])))
                    if any(k in t for k in keys) else None  # a channel the scenario tracks
                    for keys in (("x", "y", "z"), ("phi", "theta")))
        outcome = "flies" if m["success"] else ("crashed" if m["terminated"] else "poor tracking")
        if m["success"] and m["tilt_variation"] > 20.0:
            outcome = "flies, tilts oscillate"
        rows.append([r["allocator"], r["scenario"], outcome, pos, att, m["tilt_variation"],
                     m["tilt_high_frequency_share"], m["saturation_fraction"],
                     m["solve_time_us_median"], m["solve_time_us_p99"]])
    best = min((row for row in rows if row[1] == rows[0][1]), key=lambda row: row[5])
    return ["## Quad-plane (seed 001 §4.4–4.5, Table 4)", "",
            _table(["allocator", "scenario", "outcome", "position RMS [m]", "attitude RMS [deg]",
                    "tilt variation [rad/s]", "HF share", "saturated", "solve median [µs]",
                    "solve p99 [µs]"], rows), "",
            f"Smoothest tilts on {best[1]}: {best[0]} ({_fmt(best[5])} rad/s). The seed flew "
            "sqp successfully and saw sustained tilt oscillation with WLS and its W_u of eq. 19, "
            "bounded oscillation with the local tilting constraint.", ""]


def _energy_section(runs: list[dict[str, Any]], vehicle: str) -> list[str]:
    nom = {r["allocator"]: r["metrics"] for r in _nominal(runs, vehicle)}
    if not nom:
        return []
    phases = _phases(nom.values())
    rows = []
    for a, m in nom.items():
        e = m.get("energy_by_phase_j", {})
        ea = m.get("allocation_energy_by_phase_j", {})
        rows.append([a, m["success"], m.get("energy_j"), m.get("allocation_energy_j"),
                     *[ea.get(p) for p in phases], *[e.get(p) for p in phases[2:3]]])
    out = ["## Tiltrotor (seed 002 §V.B)", "",
           _table(["allocator", "success", "energy total [J]", "allocation energy [J]",
                   *[f"alloc. {p} [J]" for p in phases], "total transition_2 [J]"], rows), "",
           "Allocation energy = the power the moment effectors draw above flight on T_m alone "
           "(fan, loaded servos, the differential thrust's extra main-rotor power); T_m is the "
           "outer loop's and the same for both allocators."]
    if "gi" in nom and "nullspace" in nom:
        def saving(key: str) -> float | None:
            """Saving of `nullspace` over `gi` in transition II [%] of a per-phase metric."""
            a, b = (nom[k].get(key, {}).get("transition_2") for k in ("gi", "nullspace"))
            return 100 * (1 - b / a) if a and b else None

        alloc, total = saving("allocation_energy_by_phase_j"), saving("energy_by_phase_j")
        if alloc is not None:
            out.append(f"In transition II nullspace uses {alloc:.1f} % less allocation energy "
                       f"than the generalised inverse ({total:.1f} % of the total), against the "
                       "seed's 63.5 %.")
        index = saving("energy_index_by_phase_w2s")
        if index is not None:
            out.append(f"By seed eq. 35's index (½ Σ (u_i/η_i)² of the moment effectors, "
                       f"integrated over the phase) nullspace's saving is {index:.1f} %.")
    return [*out, ""]


def _phases(metrics: Any) -> list[str]:
    """Flight phases in the order the runs met them (energy by phase)."""
    out: dict[str, None] = {}
    for m in metrics:
        out.update(dict.fromkeys(m.get("energy_by_phase_j", {})))
    return list(out)


SECTIONS = {"seed000_table5": _mixer_vs_svd_section, "seed001_table4": _tilts_section,
            "seed002_energy": _energy_section}
"""Report sections a profile may name in ``flight.report`` (each compares a seed's table)."""


def _monte_carlo_section(doc: dict[str, Any]) -> list[str]:
    lm = doc.get("local_minima")
    if not lm:
        return []

    def pct(key: str) -> str:
        v = lm.get(key)
        return "–" if v is None or v != v else f"{100 * v:.1f}"

    rows = [["all", lm["n_tests"], pct("fraction_within_10pct")]]
    if "n_feasible" in lm:
        rows += [["feasible", lm["n_feasible"], pct("fraction_within_10pct_feasible")],
                 ["infeasible", lm["n_infeasible"], pct("fraction_within_10pct_infeasible")]]
    return ["## Local minima (seed 001 §5)", "",
            f"{lm['n_tests']} draws × {lm['n_starts']} random starts; worst cost ratio "
            f"{lm['worst_ratio']:.3g}; the seed: 98.6 % of 7000 × 300.", "",
            _table(["draws", "count", "u0 within 10 % of best [%]"], rows), "",
            "SQP warm-started at the current actuators reaches a minimum within 10 % of the "
            f"best of all starts in {pct('fraction_within_10pct')} % of the draws. *Feasible* "
            "draws are those whose demand a minimum-residual solve can meet within 0.1 % of "
            "each channel's authority; on the others every start leaves a residual and the "
            "comparison is between residuals no start removes.", ""] + _residual_rows(lm)


def _residual_rows(lm: dict[str, Any]) -> list[str]:
    """Seed 001 §5.1's residual statistics (Fig. 15), where the study recorded them."""
    if "residual_u0" not in lm:
        return []
    seed = lm["seed_residual"]
    rows = [[label, _fmt(lm[f"residual_{k}"]["median"]), _fmt(lm[f"residual_{k}"]["p99"]),
             _fmt(lm[f"residual_{k}"]["max"]), _fmt(seed[k])]
            for k, label in (("u0", "from u0"), ("arbitrary", "from an arbitrary start"),
                             ("worst", "worst start"))]
    return ["Residual norm above the smallest of all starts of the same draw (Fig. 15; m/s² "
            "and rad/s² together, as the seed's):", "",
            _table(["start", "median", "99th percentile", "max", "seed max"], rows), "",
            f"The u0 start reaches the smallest residual (within {1e-9:g}) in "
            f"{lm['n_u0_lowest_residual']} of {lm['n_tests']} draws (the seed: "
            f"{seed['n_u0_lowest']} of 7000).", ""]


def _failures_section(doc: dict[str, Any]) -> list[str]:
    """The single-actuator failure matrix (:mod:`tiltbench.eval.failures`)."""
    fm = doc.get("failures")
    if not fm:
        return []
    lines = ["## Single-actuator failures (hover and manoeuvre)", "",
             "Each actuator failed (a motor stopped, a servo frozen), jammed at its lower or "
             "upper limit, or at 50 % effectiveness, from "
             f"{next(iter(fm.values()))['fault_time_s']:g} s of a hover and of the vehicle's "
             "main benchmark scenario (the seed's manoeuvre), the fault told to the "
             "allocator. *feasible*: a multi-start `sqp` check meets the hover demand and ±2 % "
             "of every channel's authority with the actuator pinned (else the first demand "
             "missed); a manoeuvre asks for more. Per allocator: ✓ kept flying within the "
             "profile's tracking bounds, ✗ did not, then the status it reported most after "
             "the fault.", ""]
    for v, d in fm.items():
        allocs = d["allocators"]
        phases = [("runs", "summary", f"{d['hover_s']:g} s hover")]
        if "summary_manoeuvre" in d:
            phases.append(("manoeuvre_runs", "summary_manoeuvre",
                           f"{d['manoeuvre']}, {d['manoeuvre_s']:g} s"))
        for key, summary, title in phases:
            rows = []
            for r in d["rows"]:
                cells = []
                for a in allocs:
                    run = r[key][a]
                    top = max(run["statuses"], key=run["statuses"].get) if run["statuses"] \
                        else (run["error"] or "—")
                    cells.append(f"{'✓' if run['flies'] else '✗'} {top}")
                feas = "yes" if r["feasible"] else f"no ({r['unmet']})"
                rows.append([r["name"], r["case"], feas, *cells])
            s = d[summary]
            rows.append(["**kept**", "", f"{s[allocs[0]]['feasible']} feasible",
                         *[f"{s[a]['feasible_kept']} feasible, {s[a]['infeasible_kept']} "
                           "infeasible" for a in allocs]])
            lines += [f"### {v} ({title})", "",
                      _table(["actuator", "fault", "feasible", *allocs], rows), ""]
    return lines


def write_report(doc: dict[str, Any], series: list[dict[str, Any] | None], folder: Path,
                 plots: bool = True) -> Path:
    """Write ``report.md`` (and the plots) for a benchmark document.

    Args:
        doc: The ``results.json`` content.
        series: Time series per run (same order as ``doc["runs"]``; None for a failed run).
        folder: Output folder.
        plots: Draw the PNG figures.

    Returns:
        The report's path.
    """
    figures = draw_plots(doc, series, folder) if plots else []
    runs = doc["runs"]
    failed = [r for r in runs if not r["metrics"].get("success")]
    lines = [f"# tiltbench benchmark — preset `{doc['preset']}`", "",
             f"tiltbench {doc['version']}, {doc['created']}, {doc['machine']['platform']}, "
             f"{doc['machine']['cpus']} CPUs, {doc['machine']['jobs']} jobs; "
             f"{len(runs)} runs in {doc['wall_s']:.0f} s (size {doc['size']}, "
             f"{doc['seeds']} seed(s): seed 0 the design model, others a drawn plant with "
             "randomised actuators" + (f"; every run in {doc['wind']} turbulence and a mean "
                                       "wind of that level, tiltbench.control.wind"
                                       if doc.get("wind") else "") + ").", "",
             f"Command: `{doc['command'] or 'tiltbench bench'}`", "", UNITS, ""]
    for v in dict.fromkeys(r["vehicle"] for r in runs):
        for kind in get_profile(v).flight.report:
            if kind in SECTIONS:
                lines += SECTIONS[kind](runs, v)
    lines += _plants_section(runs)
    lines += _monte_carlo_section(doc)
    lines += _failures_section(doc)
    if runs:
        lines += ["## Every run", "",
                  _table(["vehicle", "allocator", "scenario", "seed", "success", "tracking MSE",
                          "cross-coupling MSE", "residual RMS", "saturated",
                          "tilt var. [rad/s]", "energy [J]", "solve med [µs]",
                          "solve p99 [µs]", "error"], _summary_rows(runs)), ""]
    if failed:
        lines += [f"{len(failed)} run(s) failed (left the envelope, raised, or tracked worse "
                  "than the profile's `flight.success_bounds`): "
                  + ", ".join(f"{r['vehicle']}/{r['allocator']}/{r['scenario']}/seed "
                              f"{r['seed']} ({r.get('error') or r['metrics'].get('failure')})"
                              for r in failed) + ".", ""]
    if figures:
        lines += ["## Figures", ""] + [f"![{f.stem}]({f.name})" for f in figures] + [""]
    path = folder / "report.md"
    atomic_write(path, "\n".join(lines))
    return path


# -- plots --------------------------------------------------------------------------------
def draw_plots(doc: dict[str, Any], series: list[dict[str, Any] | None],
               folder: Path) -> list[Path]:
    """Draw the benchmark's figures into ``folder``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths: list[Path] = []
    runs = doc["runs"]
    pairs = [(r, s) for r, s in zip(runs, series, strict=True) if s is not None and
             r["seed"] == 0]

    def save(fig: Any, name: str) -> None:
        if fig.get_layout_engine() is None:  # a figure may bring its own (colour bars)
            fig.tight_layout()
        path = folder / f"{name}.png"
        atomic_write_with(path, lambda tmp, fig=fig: fig.savefig(tmp, dpi=90))
        plt.close(fig)
        paths.append(path)

    for v in dict.fromkeys(r["vehicle"] for r, _ in pairs):
        sel = [(r, sr) for r, sr in pairs if r["vehicle"] == v]
        for kind in get_profile(v).flight.report:
            if kind in FIGURES:
                for fig, name in FIGURES[kind](v, sel):
                    save(fig, name)

    for v, mats in doc.get("coupling", {}).items():
        allocs = [a for a in mats if a != "axes"]
        ncol = min(4, len(allocs))
        nrow = -(-len(allocs) // ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(2.7 * ncol + 1.2, 2.9 * nrow + 0.5),
                                 squeeze=False, layout="constrained")
        image = None
        for k, ax in enumerate(axes.flat):
            if k >= len(allocs):
                ax.set_visible(False)
                continue
            m = np.array(mats[allocs[k]]["mean"])
            image = ax.imshow(np.abs(m - np.eye(len(m))), vmin=0, vmax=0.3, cmap="magma_r")
            ax.set_title(allocs[k], fontsize=9)
            ax.set_xticks(range(len(m)), mats["axes"], fontsize=7, rotation=45, ha="right")
            ax.set_yticks(range(len(m)), mats["axes"], fontsize=7)
            ax.set_xlabel("demanded axis", fontsize=7)
            ax.set_ylabel("achieved axis", fontsize=7)
        fig.suptitle(f"{v}: open-loop coupling |achieved per unit demand − I|", fontsize=10)
        fig.colorbar(image, ax=axes.ravel().tolist(), shrink=0.8,
                     label="|coupling − I| (clipped at 0.3)")
        save(fig, f"coupling_{v}")

    lm = doc.get("local_minima")
    if lm:
        fig, ax = plt.subplots(figsize=(6, 3))
        ax.hist(np.array(lm["cost_ratio"]), bins=30)
        ax.axvline(1.1, color="k", ls="--", lw=0.8)
        ax.set_xlabel("cost from u0 / best cost")
        ax.set_ylabel("tests")
        ax.set_title("SQP local minima (seed 001 §5)")
        save(fig, "local_minima")
    return paths


def rcai_along(veh: Any, series: dict[str, Any], effectors: tuple[str, str],
               channel: int = 1) -> np.ndarray:
    """RCAI [%] of two effectors alone for the seed's 15 N m demand along a run (eq. 15).

    Args:
        veh: The vehicle.
        series: A run's series (with ``x`` and ``u``).
        effectors: The effector names (the tiltrotor's pitch pair ``T_b``, ``A_t``).
        channel: The pseudo-control row (pitch).

    Returns:
        ``(N, 2)`` percentages (clipped below at −100).
    """
    jac = veh.effectiveness(series["x"], series["u"])
    out = np.empty((len(series["t"]), 2))
    idx = [veh.actuator_names.index(n) for n in effectors]
    for k in range(len(out)):
        for c, j in enumerate(idx):
            col = jac[k, channel, j:j + 1]
            cur = float(col[0] * series["u"][k, j])
            xi = attainable_max(col, series["u"][k, j:j + 1], veh.lower[j:j + 1],
                                veh.upper[j:j + 1], cur)
            out[k, c] = max(100.0 * rcai(15.0, xi), -100.0)
    return out


def _steps_figures(vehicle: str, sel: list[tuple[dict, dict]]) -> list[tuple[Any, str]]:
    """Per scenario: every channel's reference and each allocator's response.

    Seed 000 Figs. 9-13 for the PVTOL.
    """
    import matplotlib.pyplot as plt

    out = []
    for scen in dict.fromkeys(r["scenario"] for r, _ in sel):
        runs = [(r, s) for r, s in sel if r["scenario"] == scen]
        chans = runs[0][1]["channels"]
        fig, axes = plt.subplots(len(chans), 1, figsize=(8, 1.6 + 1.7 * len(chans)),
                                 sharex=True, squeeze=False)
        axes = axes[:, 0]
        for k, ch in enumerate(chans):
            f = np.degrees(1.0) if ch in ANGLE_CHANNELS else 1.0
            unit = "deg" if ch in ANGLE_CHANNELS else "m"
            axes[k].plot(runs[0][1]["t"], f * runs[0][1]["reference"][:, k], "k--", lw=1,
                         label="reference")
            for r, s in runs:
                axes[k].plot(s["t"], f * s["measured"][:, k], label=r["allocator"])
            axes[k].set_ylabel(f"{ch} [{unit}]")
        axes[0].legend(fontsize=8, ncol=4)
        axes[-1].set_xlabel("t [s]")
        ctrl = get_profile(vehicle).flight.controller
        axes[0].set_title(f"{vehicle} {scen}: {ctrl}")
        out.append((fig, f"{vehicle}_{scen}"))
    return out


def _tilt_figures(vehicle: str, sel: list[tuple[dict, dict]]) -> list[tuple[Any, str]]:
    """Tilt commands and tracking errors per allocator (seed 001 Figs. 12-14)."""
    import matplotlib.pyplot as plt

    veh = make_vehicle(vehicle)
    tilts = tilt_indices(veh)
    out = []
    fig, axes = plt.subplots(len(sel), 1, figsize=(8, 2.0 * len(sel) + 1.4), sharex=True,
                             sharey=True, squeeze=False, layout="constrained")
    half = len(tilts) // 2
    colours = [f"C{k}" for k in range(half)]
    for ax, (r, s) in zip(axes[:, 0], sel, strict=True):
        for k in range(half):
            ax.plot(s["t"], np.degrees(s["u_command"][:, tilts[k]]), lw=0.9, color=colours[k],
                    label=veh.actuator_names[tilts[k]])
            ax.plot(s["t"], np.degrees(s["u_command"][:, tilts[half + k]]), lw=0.9, ls="--",
                    color=colours[k], label=veh.actuator_names[tilts[half + k]])
        ax.set_ylabel(f"{r['allocator']}\ntilt [deg]", fontsize=9)
    first = ", ".join(veh.actuator_names[j] for j in tilts[:half])
    second = ", ".join(veh.actuator_names[j] for j in tilts[half:])
    fig.suptitle(f"{vehicle} tilt commands per allocator ({first} solid, {second} dashed; "
                 "one colour per rotor)", fontsize=10)
    axes[0, 0].legend(fontsize=8, ncol=half, loc="lower left")
    axes[-1, 0].set_xlabel("t [s]")
    out.append((fig, f"{vehicle}_tilts"))
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for r, s in sel:
        err = s["measured"] - s["reference"]
        lin = [k for k, c in enumerate(s["channels"]) if c not in ANGLE_CHANNELS]
        ang = [k for k, c in enumerate(s["channels"]) if c in ANGLE_CHANNELS]
        axes[0].plot(s["t"], np.linalg.norm(err[:, lin], axis=1), label=r["allocator"])
        axes[1].plot(s["t"], np.degrees(np.linalg.norm(err[:, ang], axis=1)),
                     label=r["allocator"])
    axes[0].set_ylabel("position error [m]")
    axes[1].set_ylabel("attitude error [deg]")
    axes[0].legend(fontsize=8, ncol=3)
    axes[-1].set_xlabel("t [s]")
    out.append((fig, f"{vehicle}_tracking"))
    return out


def _transition_figures(vehicle: str, sel: list[tuple[dict, dict]]) -> list[tuple[Any, str]]:
    """Transition states, pitch, effectors, allocation energy per phase and RCAI.

    Seed 002 Figs. 14-22.
    """
    import matplotlib.pyplot as plt

    veh = make_vehicle(vehicle)
    sched = get_profile(vehicle).allocation.schedule
    out = []
    s0 = sel[0][1]
    held = set(get_profile(vehicle).allocation.hold)
    effectors = [(j, n) for j, n in enumerate(veh.actuator_names) if n not in held]
    # one effector panel per allocator: every series of a panel has its own colour
    fig, axes = plt.subplots(2 + len(sel), 1, figsize=(8, 4.4 + 1.9 * len(sel)), sharex=True,
                             layout="constrained")
    axes[0].plot(s0["t"], s0["tilt_deg"], label="rotor tilt [deg]")
    axes[0].plot(s0["t"], s0["airspeed"], label="airspeed [m/s]")
    axes[0].plot(s0["t"], -s0["measured"][:, 3], label="altitude [m]")
    axes[0].set_ylabel("tilt [deg], airspeed\n[m/s], altitude [m]", fontsize=8)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"{vehicle} transition ({sel[0][0]['scenario']}): tilt schedule, airspeed "
                      f"and altitude with {sel[0][0]['allocator']}", fontsize=10)
    for k, (r, s) in enumerate(sel):
        axes[1].plot(s["t"], np.degrees(s["measured"][:, 1]), color=f"C{k}",
                     label=r["allocator"])
    axes[1].plot(s0["t"], np.degrees(s0["reference"][:, 1]), "k--", lw=1, label="reference")
    axes[1].set_ylabel("pitch [deg]")
    axes[1].legend(fontsize=8, ncol=min(5, len(sel) + 1))
    for ax, (r, s) in zip(axes[2:], sel, strict=True):
        for k, (j, nm) in enumerate(effectors):
            deg = veh.actuator_units[j] == "rad"
            ax.plot(s["t"], s["u"][:, j] * (np.degrees(1.0) if deg else 1.0), lw=0.9,
                    color=f"C{k % 10}", ls="-" if k < 10 else "--",
                    label=f"{nm} [{'deg' if deg else veh.actuator_units[j]}]")
        ax.set_ylabel(f"{r['allocator']}\n[N] / [deg]", fontsize=8)
    axes[2].legend(fontsize=8, ncol=min(5, len(effectors)), loc="upper left")
    axes[2].set_title("effector commands, one panel per allocator", fontsize=9)
    axes[-1].set_xlabel("t [s]")
    out.append((fig, f"{vehicle}_transition"))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    phases = _phases([r["metrics"] for r, _ in sel])
    w = 0.8 / len(sel)
    for k, (r, _) in enumerate(sel):
        e = r["metrics"].get("allocation_energy_by_phase_j", {})
        ax.bar(np.arange(len(phases)) + k * w, [e.get(p, 0.0) / 1e3 for p in phases], w,
               label=r["allocator"])
    ax.set_xticks(np.arange(len(phases)) + 0.4 - w / 2, phases, fontsize=8)
    ax.set_ylabel("allocation energy [kJ]")
    ax.set_xlabel("flight phase")
    ax.set_title(f"{vehicle}: allocation energy per flight phase")
    ax.legend()
    out.append((fig, f"{vehicle}_energy"))
    if sched is not None and "pitch" in sched.thrust_vectoring:
        pair = (sched.thrust_vectoring["pitch"], sched.surface["pitch"])
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.plot(s0["t"], rcai_along(veh, s0, pair), label=[f"{n} (pitch)" for n in pair])
        ax.axhline(50, color="k", lw=0.8, ls="--")
        ax.set_ylabel("RCAI [%]")
        ax.set_xlabel("t [s]")
        ax.set_ylim(-100, 100)
        ax.legend()
        ax.set_title(f"Remaining control ability for the 15 N m pitch demand (eq. 15), "
                     f"{sel[0][0]['allocator']}")
        out.append((fig, f"{vehicle}_rcai"))
    return out


FIGURES = {"steps": _steps_figures, "tilts": _tilt_figures, "transition": _transition_figures}
"""Report figures a profile may name in ``flight.report``."""
