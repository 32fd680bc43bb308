"""``tiltbench sweep``: a YAML grid of Stable-Baselines3 trainings, one per cell, in one report.

A sweep file names the grid; every combination is a cell, trained by
:func:`tiltbench.training.sb3.train` as one executor task (:mod:`tiltbench.executor`: local
processes or Ray tasks, one CPU each)::

    name: pvtol-learning-rate          # optional, for the report
    grid:
      env_id: [tiltbench/PVTOL-v0]
      action_mode: [actuator, pseudo]
      allocator: [svd]                 # pseudo cells only (default: the config's)
      algo: [ppo]
      seed: [0, 1, 2]
      hyperparameters:                 # dotted keys into the training config
        algo.learning_rate: [0.0003, 0.001]
    config:                            # fixed overrides for every cell (sb3.yaml layout)
      train: {timesteps: 200000, n_envs: 64}

Each cell's folder ``cells/<name>/`` is what ``tiltbench train --out`` writes (model, config,
checkpoints, ``evaluations.json``, ``metrics.json``, learning curve). The task trains in a
temporary folder on its worker and returns the folder's files; this process writes them, with
``metrics.json`` last, so a cluster needs no shared file system and an interrupted sweep
resumes by training only the cells without ``metrics.json``. A cell that fails is reported
with its error (``error.json``), never dropped. ``sweep.json``, ``report.md`` (every cell, then
the mean and spread over seeds of each setting) and ``learning_curves.png`` summarise the sweep.
"""

from __future__ import annotations

import itertools
import json
import os
import re
import shutil
import tempfile
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tiltbench.artefacts import atomic_write, atomic_write_json, atomic_write_with
from tiltbench.executor import Executor, make_executor

GRID_KEYS = {"env_id", "action_mode", "allocator", "algo", "seed", "hyperparameters"}
TOP_KEYS = {"name", "grid", "config"}
CONFIG_SECTIONS = {"algo", "env_kwargs", "train"}


@dataclass(frozen=True)
class Cell:
    """One training of a sweep.

    Attributes:
        env_id: Environment id.
        action_mode: ``"pseudo"``, ``"actuator"`` or ``"residual"``.
        allocator: Allocator of the pseudo and residual modes (None: the config's; always None in
            actuator mode).
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        seed: Training seed.
        hyperparameters: Dotted config keys and their values for this cell.
        config: The cell's config overrides (sb3.yaml layout), fixed part and
            hyperparameters merged.
    """

    env_id: str
    action_mode: str
    allocator: str | None
    algo: str
    seed: int
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    @property
    def setting(self) -> str:
        """Everything but the seed, as one label (cells that differ only by seed share it)."""
        parts = [self.env_id.split("/")[-1], self.action_mode]
        if self.allocator:
            parts.append(self.allocator)
        parts.append(self.algo)
        parts += [f"{k.split('.')[-1]}={_short(v)}" for k, v in self.hyperparameters.items()]
        return " ".join(parts)

    @property
    def name(self) -> str:
        """The cell's folder name (stable: derived from its contents)."""
        text = f"{self.setting} seed{self.seed}"
        return re.sub(r"[^A-Za-z0-9_.=-]+", "_", text.replace(" ", "-"))


def _short(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _as_list(name: str, value: Any) -> list[Any]:
    vals = value if isinstance(value, list) else [value]
    if not vals:
        raise ValueError(f"grid.{name}: needs at least one value")
    return vals


def _nested(dotted: str, value: Any) -> dict[str, Any]:
    keys = dotted.split(".")
    if keys[0] not in CONFIG_SECTIONS or len(keys) < 2:
        raise ValueError(f"grid.hyperparameters: {dotted!r} must start with one of "
                         f"{sorted(CONFIG_SECTIONS)} and name a key, e.g. algo.learning_rate")
    out: dict[str, Any] = value
    for k in reversed(keys):
        out = {k: out}
    return out


def load_sweep(path: str | os.PathLike) -> dict[str, Any]:
    """Read and check a sweep file.

    Raises:
        ValueError: naming the key for an unknown or malformed entry.
    """
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"sweep: cannot read {path}: {exc}") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("grid"), dict):
        raise ValueError(f"sweep: {path} must hold a mapping with a 'grid' mapping")
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise ValueError(f"sweep: unknown key(s) {sorted(unknown)}; valid: {sorted(TOP_KEYS)}")
    unknown = set(doc["grid"]) - GRID_KEYS
    if unknown:
        raise ValueError(f"grid: unknown key(s) {sorted(unknown)}; valid: {sorted(GRID_KEYS)}")
    if "env_id" not in doc["grid"]:
        raise ValueError("grid.env_id: required")
    cfg = doc.get("config") or {}
    if not isinstance(cfg, dict) or set(cfg) - CONFIG_SECTIONS:
        raise ValueError(f"config: a mapping with keys among {sorted(CONFIG_SECTIONS)}")
    hp = doc["grid"].get("hyperparameters") or {}
    if not isinstance(hp, dict):
        raise ValueError("grid.hyperparameters: a mapping of dotted keys to value lists")
    return doc


def plan_cells(doc: dict[str, Any]) -> list[Cell]:
    """The cells of a sweep (the product of the grid; actuator cells drop the allocator).

    Raises:
        ValueError: for an unknown environment, action mode or algorithm, a bad seed, or a
            config that ``tiltbench train`` would refuse (checked for every cell here, before
            anything is trained).
    """
    import gymnasium as gym

    from tiltbench.eval.policies import ALGOS
    from tiltbench.training.sb3 import default_config, merge_config, validate_config

    g = doc["grid"]
    envs = _as_list("env_id", g["env_id"])
    for e in envs:
        if e not in gym.registry:
            raise ValueError(f"grid.env_id: unknown environment {e!r}")
    modes = _as_list("action_mode", g.get("action_mode", "pseudo"))
    for m in modes:
        if m not in ("pseudo", "actuator", "residual"):
            raise ValueError(f"grid.action_mode: expected 'pseudo', 'actuator' or 'residual', "
                             f"got {m!r}")
    allocs = _as_list("allocator", g.get("allocator", None))
    algos = _as_list("algo", g.get("algo", "ppo"))
    for a in algos:
        if a not in ALGOS:
            raise ValueError(f"grid.algo: expected one of {sorted(ALGOS)}, got {a!r}")
    seeds = _as_list("seed", g.get("seed", 0))
    for s in seeds:
        if not isinstance(s, int) or isinstance(s, bool) or s < 0:
            raise ValueError(f"grid.seed: non-negative integers, got {s!r}")
    hp = g.get("hyperparameters") or {}
    hp_keys = list(hp)
    hp_values = [_as_list(f"hyperparameters.{k}", hp[k]) for k in hp_keys]
    fixed = doc.get("config") or {}
    cells: list[Cell] = []
    for env_id, mode, alloc, algo, combo, seed in itertools.product(
            envs, modes, allocs, algos, list(itertools.product(*hp_values)), seeds):
        alloc = alloc if mode in ("pseudo", "residual") else None
        params = dict(zip(hp_keys, combo, strict=True))
        cfg = dict(fixed)
        for k, v in params.items():
            cfg = merge_config(cfg, _nested(k, v))
        cell = Cell(env_id, mode, alloc, algo, int(seed), params, cfg)
        if cell not in cells:
            try:
                validate_config(cfg, algo)
                validate_config(merge_config(default_config(env_id, algo, mode), cfg), algo)
            except ValueError as exc:
                raise ValueError(f"grid: cell {cell.name}: {exc}") from exc
            cells.append(cell)
    return cells


def train_cell(cell: Cell, progress: bool = False) -> dict[str, Any]:
    """Train one cell in a temporary folder and return its files (an executor task).

    Returns:
        ``{"metrics": metrics.json content or None, "files": {relative path: bytes},
        "error": None or the error, "seconds": wall time}``.
    """
    from tiltbench.training.sb3 import train

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="tiltbench-cell-") as tmp:
        cfg_path = Path(tmp) / "cell.yaml"
        cfg_path.write_text(yaml.safe_dump(cell.config, sort_keys=True))
        run = Path(tmp) / "run"
        try:
            doc = train(cell.env_id, cell.algo, cell.action_mode, allocator=cell.allocator,
                        seed=cell.seed, config=cfg_path, out=run, progress=progress)
        except Exception as exc:  # noqa: BLE001 - a failed cell is a result, reported as such
            return {"metrics": None, "files": {}, "seconds": time.perf_counter() - t0,
                    "error": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc()}
        files = {str(p.relative_to(run)): p.read_bytes()
                 for p in sorted(run.rglob("*")) if p.is_file()}
    return {"metrics": doc, "files": files, "error": None,
            "seconds": time.perf_counter() - t0}


def _write_cell(folder: Path, cell: Cell, res: dict[str, Any]) -> None:
    shutil.rmtree(folder, ignore_errors=True)  # nothing stale from an earlier attempt
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_json(folder / "cell.json", asdict(cell), default=str)
    if res["error"] is not None:
        atomic_write_json(folder / "error.json", {k: res[k] for k in ("error", "traceback")})
        return
    files = dict(res["files"])
    last = files.pop("metrics.json", None)
    for rel, data in files.items():
        atomic_write(folder / rel, data)
    if last is not None:
        atomic_write(folder / "metrics.json", last)  # written last: marks the cell finished


def _finished(folder: Path) -> dict[str, Any] | None:
    try:
        return json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError):
        return None


def run_sweep(path: str | os.PathLike, out: str | os.PathLike = "sweeps/sweep", *,
              backend: str = "local", jobs: int = 1, address: str | None = None,
              executor: Executor | None = None, progress: bool = True,
              fresh: bool = False) -> dict[str, Any]:
    """Train every cell of a sweep file and write the summary.

    Args:
        path: The sweep YAML file.
        out: Output folder (``cells/``, ``sweep.json``, ``report.md``,
            ``learning_curves.png``).
        backend: ``"local"`` or ``"ray"``.
        jobs: Local processes, or the CPUs of a private Ray instance.
        address: A Ray cluster to join (default ``RAY_ADDRESS``).
        executor: Run the cells here instead of making an executor.
        progress: Progress bar over the cells.
        fresh: Train every cell again, even those already finished in ``out``.

    Returns:
        The ``sweep.json`` content.
    """
    doc = load_sweep(path)
    cells = plan_cells(doc)
    out = Path(out)
    cells_dir = out / "cells"
    todo = [c for c in cells if fresh or _finished(cells_dir / c.name) is None]
    own = executor is None
    ex = executor if executor is not None else make_executor(backend, jobs, address)
    t0 = time.perf_counter()
    try:
        ex.map(train_cell, [(c,) for c in todo], desc="sweep cells", progress=progress,
               unit="cell",
               on_result=lambda i, res: _write_cell(cells_dir / todo[i].name, todo[i], res),
               keep=False)
        described = ex.describe()
    finally:
        if own:
            ex.close()
    summary = summarise(doc, cells, cells_dir)
    summary.update(wall_s=time.perf_counter() - t0, trained=len(todo), executor=described,
                   source=str(path))
    atomic_write_json(out / "sweep.json", summary, default=float)
    write_sweep_report(summary, out)
    return summary


def summarise(doc: dict[str, Any], cells: list[Cell], cells_dir: Path) -> dict[str, Any]:
    """Every cell's outcome and the mean and spread over seeds of each setting."""
    rows = []
    for c in cells:
        folder = cells_dir / c.name
        m = _finished(folder)
        row: dict[str, Any] = {"cell": c.name, "setting": c.setting, **asdict(c)}
        row.pop("config")
        if m is None:
            try:
                err = json.loads((folder / "error.json").read_text())["error"]
            except (OSError, ValueError, KeyError):
                err = "not finished"
            row.update(error=err)
        else:
            row.update(error=None, timesteps=m["timesteps"], train_seconds=m["train_seconds"],
                       **{f"{who}_{k}": m[who][k] for who in ("agent", "classical", "random")
                          for k in ("mean_return", "tracking_mse", "cross_coupling_mse",
                                    "terminated")})
        rows.append(row)
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(r["setting"], []).append(r)
    settings = []
    for name, rs in groups.items():
        ok = [r for r in rs if r["error"] is None]
        entry: dict[str, Any] = {"setting": name, "cells": len(rs), "finished": len(ok)}
        for k in ("agent_mean_return", "agent_tracking_mse", "agent_cross_coupling_mse",
                  "agent_terminated", "classical_tracking_mse"):
            vals = np.array([r[k] for r in ok], float)
            entry[k] = float(vals.mean()) if vals.size else None
            entry[k + "_std"] = float(vals.std()) if vals.size else None
        settings.append(entry)
    return {"name": doc.get("name", ""), "grid": doc["grid"], "config": doc.get("config") or {},
            "cells": rows, "settings": settings}


def _where(ex: dict[str, Any]) -> str:
    where = f"{ex.get('backend', '?')}, {ex.get('cpus', '?')} CPUs"
    return where + (f", {ex['address']}" if ex.get("address") else "")


def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_sweep_report(summary: dict[str, Any], out: Path) -> Path:
    """``report.md`` and ``learning_curves.png`` of a sweep."""
    lines = [f"# Sweep {summary['name']}".rstrip(), "",
             f"{len(summary['cells'])} cells from `{summary.get('source', '')}`, "
             f"{summary.get('trained', 0)} trained in this call "
             f"({summary.get('wall_s', 0.0):.0f} s on {_where(summary.get('executor', {}))}). "
             "Agent, classical and random policy on the same final-evaluation episodes "
             "(MSE in deg² or m², mean over channels and episodes).", "",
             "## Settings (mean ± std over seeds)", "",
             "| setting | finished | agent return | agent tracking MSE | agent cross-coupling | "
             "terminated | classical tracking MSE |", "|---|---:|---:|---:|---:|---:|---:|"]
    for s in summary["settings"]:
        def pm(k: str, s: dict[str, Any] = s) -> str:
            return "–" if s[k] is None else f"{s[k]:.4g} ± {s[k + '_std']:.2g}"
        lines.append(f"| {s['setting']} | {s['finished']}/{s['cells']} | "
                     f"{pm('agent_mean_return')} | {pm('agent_tracking_mse')} | "
                     f"{pm('agent_cross_coupling_mse')} | {pm('agent_terminated')} | "
                     f"{pm('classical_tracking_mse')} |")
    lines += ["", "## Cells", "", "| cell | steps | train s | agent return | tracking MSE | "
              "cross-coupling | terminated | error |", "|---|---:|---:|---:|---:|---:|---:|---|"]
    for r in summary["cells"]:
        lines.append(f"| {r['cell']} | {_fmt(r.get('timesteps'))} | "
                     f"{_fmt(r.get('train_seconds'))} | {_fmt(r.get('agent_mean_return'))} | "
                     f"{_fmt(r.get('agent_tracking_mse'))} | "
                     f"{_fmt(r.get('agent_cross_coupling_mse'))} | "
                     f"{_fmt(r.get('agent_terminated'))} | {r['error'] or ''} |")
    png = _plot_curves(summary, out)
    if png is not None:
        lines += ["", f"![learning curves]({png.name})"]
    return atomic_write(out / "report.md", "\n".join(lines) + "\n")


def _plot_curves(summary: dict[str, Any], out: Path) -> Path | None:
    """Every cell's learning curve, one panel per environment and action mode."""
    curves = {}
    for r in summary["cells"]:
        try:
            hist = json.loads((out / "cells" / r["cell"] / "evaluations.json").read_text())
        except (OSError, ValueError):
            continue
        if hist:
            curves[r["cell"]] = (r, hist)
    if not curves:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = sorted({(r["env_id"], r["action_mode"]) for r, _ in curves.values()})
    settings = sorted({r["setting"] for r, _ in curves.values()})
    colours = {s: plt.cm.tab10(i % 10) for i, s in enumerate(settings)}
    fig, axes = plt.subplots(1, len(panels), figsize=(4.8 * len(panels), 3.6), squeeze=False)
    for ax, (env_id, mode) in zip(axes[0], panels, strict=True):
        seen = set()
        for r, hist in curves.values():
            if (r["env_id"], r["action_mode"]) != (env_id, mode):
                continue
            label = r["setting"] if r["setting"] not in seen else None
            seen.add(r["setting"])
            ax.plot([h["timesteps"] for h in hist], [h["mean_return"] for h in hist], "o-",
                    ms=3, lw=1, color=colours[r["setting"]], label=label)
        ax.set_title(f"{env_id.split('/')[-1]} ({mode})", fontsize=9)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("mean evaluation return")
        ax.legend(fontsize=6)
    fig.suptitle(f"sweep {summary['name']}: one line per cell (colour: setting)", fontsize=9)
    fig.tight_layout()
    png = out / "learning_curves.png"
    atomic_write_with(png, lambda tmp: fig.savefig(tmp, dpi=90))
    plt.close(fig)
    return png
