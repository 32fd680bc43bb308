"""Distil the SQP teacher into a bounded MLP: training, DAgger rounds, export.

Model (:class:`AllocatorNet`): inputs ``[target, u0, x[features]]`` normalised by the training
set's mean and spread; tanh hidden layers; the output ``o`` moves each actuator in the bounded
coordinate of :mod:`tiltbench.allocators.neural` (``u = m + h tanh(artanh((u0 − m)/h) + o)``),
so every answer is inside the position bounds by construction; held actuators keep ``u0``.

Loss: ``imitation + λ · physics``. Imitation: mean squared difference from the teacher in
half-travel units. Physics: the student's pseudo-control through the torch backend of the same
vehicle model (``vehicle.pseudo_control`` on torch tensors; ``docs/architecture.md``) against
the teacher's achieved pseudo-control — the demand itself wherever the teacher met it — per
axis in units of the demand's spread. Adam, a validation split, early stopping on the
validation loss, seeded.

DAgger (:func:`distill`): after the first fit, the student flies the vehicle's benchmark
scenarios (:mod:`tiltbench.eval.runs`), the problems it met are labelled by the teacher, added
to the data, and the student is trained again.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from tiltbench.allocators import make_allocator
from tiltbench.allocators.base import held_actuators
from tiltbench.allocators.neural import CLIP, FORMAT
from tiltbench.artefacts import write_file_set
from tiltbench.eval.runs import RunSpec, fly, scenario_names
from tiltbench.executor import Executor
from tiltbench.training.dataset import Dataset, generate, label_on
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.base import Vehicle


@dataclass
class TrainConfig:
    """Training settings.

    Attributes:
        hidden: Hidden layer widths.
        epochs: Epoch cap.
        batch_size: Mini-batch size.
        lr: Adam learning rate (halved on a validation plateau of ``patience // 3`` epochs).
        physics_weight: λ, weight of the physics term.
        validation: Share of the data held out.
        patience: Epochs without validation improvement before stopping.
        seed: torch and split seed.
    """

    hidden: tuple[int, ...] = (128, 128)
    epochs: int = 200
    batch_size: int = 256
    lr: float = 3e-3
    physics_weight: float = 1.0
    validation: float = 0.1
    patience: int = 20
    seed: int = 0


class AllocatorNet(torch.nn.Module):
    """The bounded MLP (module docstring). float64 throughout, like the vehicle models."""

    def __init__(self, vehicle: Vehicle, features: list[int], in_mean: np.ndarray,
                 in_std: np.ndarray, hidden: tuple[int, ...] = (128, 128)) -> None:
        super().__init__()
        n_in = vehicle.n_v + vehicle.n_u + len(features)
        sizes = [n_in, *hidden, vehicle.n_u]
        self.layers = torch.nn.ModuleList(
            torch.nn.Linear(a, b, dtype=torch.float64) for a, b in zip(sizes, sizes[1:],
                                                                       strict=False))
        torch.nn.init.zeros_(self.layers[-1].weight)  # start at "keep u0"
        torch.nn.init.zeros_(self.layers[-1].bias)
        self.features = list(features)
        self.n_v = vehicle.n_v
        t = lambda a: torch.as_tensor(np.asarray(a, float), dtype=torch.float64)  # noqa: E731
        self.register_buffer("in_mean", t(in_mean))
        self.register_buffer("in_std", t(in_std))
        self.register_buffer("u_mid", t(0.5 * (vehicle.lower + vehicle.upper)))
        self.register_buffer("u_half", t(0.5 * (vehicle.upper - vehicle.lower)))
        held = held_actuators(vehicle)
        self.register_buffer("free", t([0.0 if n in held else 1.0
                                        for n in vehicle.actuator_names]))

    def forward(self, target: torch.Tensor, u0: torch.Tensor,
                feats: torch.Tensor) -> torch.Tensor:
        """Actuators ``(N, n_u)``.

        Args:
            target: Demands, ``(N, n_v)``.
            u0: Current actuators, ``(N, n_u)``.
            feats: State features, ``(N, n_f)``.
        """
        h = (torch.cat([target, u0, feats], dim=-1) - self.in_mean) / self.in_std
        for k, layer in enumerate(self.layers):
            h = layer(h)
            if k < len(self.layers) - 1:
                h = torch.tanh(h)
        s0 = torch.clamp((u0 - self.u_mid) / self.u_half, -CLIP, CLIP)
        art = 0.5 * torch.log((1.0 + s0) / (1.0 - s0))  # artanh (ONNX Runtime lacks float64 Atanh)
        u = self.u_mid + self.u_half * torch.tanh(art + h * self.free)
        return u


@dataclass
class TrainResult:
    """What :func:`train` returns.

    Attributes:
        net: The trained network (best validation epoch).
        history: Per-epoch ``train``/``val`` losses, and ``initial`` (validation loss before
            the first step).
        best_epoch: Epoch of the kept weights.
        seconds: Wall time.
    """

    net: AllocatorNet
    history: dict[str, list[float]] = field(default_factory=dict)
    best_epoch: int = 0
    seconds: float = 0.0


def _tensors(ds: Dataset, features: list[int]) -> dict[str, torch.Tensor]:
    ok = ds.teacher_ok
    t = lambda a: torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float64)  # noqa: E731
    return {"target": t(ds.target[ok]), "u0": t(ds.u0[ok]), "x": t(ds.x[ok]),
            "feats": t(ds.x[ok][:, features]), "u": t(ds.u[ok])}


def train(dataset: Dataset, config: TrainConfig | None = None, *, net: AllocatorNet | None = None,
          progress: bool = False) -> TrainResult:
    """Fit the student to a dataset's converged teacher labels.

    Args:
        dataset: Teacher-labelled data (samples with ``teacher_ok = False`` are left out).
        config: Settings.
        net: Continue from this network (DAgger); a new one otherwise.
        progress: Show a progress bar over epochs.
    """
    cfg = config or TrainConfig()
    torch.manual_seed(cfg.seed)
    vehicle = make_vehicle(dataset.meta["vehicle"])
    features = list(dataset.meta["state_features"])
    data = _tensors(dataset, features)
    n = len(data["u"])
    if n < 10:
        raise ValueError("dataset: fewer than 10 converged teacher samples")
    raw = torch.cat([data["target"], data["u0"], data["feats"]], dim=-1).numpy()
    if net is None:
        std = raw.std(axis=0)
        net = AllocatorNet(vehicle, features, raw.mean(axis=0), np.where(std > 1e-12, std, 1.0),
                           cfg.hidden)
    with torch.no_grad():
        v_teacher = vehicle.pseudo_control(data["x"], data["u"])
    v_scale = torch.clamp(data["target"].std(dim=0), min=1e-9)
    gen = torch.Generator().manual_seed(cfg.seed)
    perm = torch.randperm(n, generator=gen)
    n_val = max(1, int(cfg.validation * n))
    val, tr = perm[:n_val], perm[n_val:]
    half = net.u_half

    def loss_of(idx: torch.Tensor) -> torch.Tensor:
        u = net(data["target"][idx], data["u0"][idx], data["feats"][idx])
        imit = (((u - data["u"][idx]) / half) ** 2).mean()
        v = vehicle.pseudo_control(data["x"][idx], u)
        phys = (((v - v_teacher[idx]) / v_scale) ** 2).mean()
        return imit + cfg.physics_weight * phys

    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, factor=0.5,
                                                       patience=max(1, cfg.patience // 3))
    best, best_state, best_epoch, stale = float("inf"), None, 0, 0
    hist: dict[str, list[float]] = {"train": [], "val": []}
    with torch.no_grad():
        hist["initial"] = [float(loss_of(val))]
    t0 = time.perf_counter()
    epochs: Any = range(cfg.epochs)
    if progress:
        epochs = tqdm(epochs, desc=f"training {vehicle.name}", unit="epoch")
    for epoch in epochs:
        net.train()
        order = tr[torch.randperm(len(tr), generator=gen)]
        total = 0.0
        for k in range(0, len(order), cfg.batch_size):
            idx = order[k:k + cfg.batch_size]
            opt.zero_grad()
            loss = loss_of(idx)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        net.eval()
        with torch.no_grad():
            vl = float(loss_of(val))
        hist["train"].append(total / len(tr))
        hist["val"].append(vl)
        sched.step(vl)
        if progress:
            epochs.set_postfix(train=f"{hist['train'][-1]:.2e}", val=f"{vl:.2e}")
        if vl < best * (1 - 1e-4):
            best, best_epoch, stale = vl, epoch, 0
            best_state = {k: v.clone() for k, v in net.state_dict().items()}
        else:
            stale += 1
            if stale >= cfg.patience:
                break
    if best_state is not None:
        net.load_state_dict(best_state)
    return TrainResult(net, hist, best_epoch, time.perf_counter() - t0)


def _save_npz(path: Path, weights: dict[str, np.ndarray]) -> None:
    with open(path, "wb") as f:  # a file object: np.savez would append ``.npz`` to a name
        np.savez(f, **weights)


def export(net: AllocatorNet, dataset: Dataset, path: str | Path,
           extra: dict[str, Any] | None = None, onnx: bool = False) -> Path:
    """Write the model as one unit (:func:`tiltbench.artefacts.write_file_set`).

    ``PATH.json`` is the manifest, written last; it names ``PATH.<token>.npz`` (numpy
    runtime), ``.pt`` (state_dict) and, with ``onnx``, ``.onnx`` (+ ``.onnx.data``), each
    with its SHA-256.

    Args:
        net: The trained network.
        dataset: The data it was trained on (vehicle, hash, input ranges).
        path: Output path; the suffix is replaced.
        extra: More metadata (training summary, evaluation).
        onnx: Also export ONNX (:func:`export_onnx`).

    Returns:
        The ``.json`` path.
    """
    path = Path(path).with_suffix(".json")
    path.parent.mkdir(parents=True, exist_ok=True)
    vehicle = make_vehicle(dataset.meta["vehicle"])
    features = list(dataset.meta["state_features"])
    ok = dataset.teacher_ok
    raw = np.concatenate([dataset.target[ok], dataset.u0[ok], dataset.x[ok][:, features]], axis=1)
    weights = {}
    for k, layer in enumerate(net.layers):
        weights[f"w{k}"] = layer.weight.detach().numpy().T.copy()
        weights[f"b{k}"] = layer.bias.detach().numpy().copy()
    held = [i for i, n in enumerate(vehicle.actuator_names) if n in held_actuators(vehicle)]
    meta = {
        "format": FORMAT, "vehicle": vehicle.name, "params_hash": vehicle.params_hash(),
        "actuators": list(vehicle.actuator_names), "n_layers": len(net.layers),
        "hidden": [layer.out_features for layer in net.layers[:-1]], "activation": "tanh",
        "state_features": features,
        "state_feature_names": [vehicle.state_names[i] for i in features],
        "input_mean": net.in_mean.tolist(), "input_std": net.in_std.tolist(),
        "input_min": raw.min(axis=0).tolist(), "input_max": raw.max(axis=0).tolist(),
        "mid": net.u_mid.tolist(), "half": net.u_half.tolist(), "held": held,
        "dataset": {k: dataset.meta.get(k) for k in ("content_hash", "n_samples",
                                                     "n_teacher_failed", "seed", "ranges",
                                                     "teacher")},
        **(extra or {}),
    }
    writers: dict[str, Any] = {
        "npz": lambda p: _save_npz(p, weights),
        "pt": lambda p: torch.save(net.state_dict(), p),
    }
    if onnx:
        writers["onnx"] = lambda p: export_onnx(net, p)
    token = hashlib.sha256(b"".join(w.tobytes() for w in weights.values())).hexdigest()[:12]
    write_file_set(path, writers, meta, token)
    return path


def export_onnx(net: AllocatorNet, path: str | Path) -> Path:
    """Export the network (normalisation and bounded output included) to ONNX.

    Inputs ``target (N, n_v)``, ``u0 (N, n_u)``, ``features (N, n_f)``; output ``u``.
    """
    path = Path(path).with_suffix(".onnx")
    n_v = net.n_v
    n_u = len(net.u_mid)
    n_f = len(net.features)
    args = (torch.zeros(2, n_v, dtype=torch.float64), torch.zeros(2, n_u, dtype=torch.float64),
            torch.zeros(2, n_f, dtype=torch.float64))
    batch = torch.export.Dim("batch")
    torch.onnx.export(net, args, str(path), input_names=["target", "u0", "features"],
                      output_names=["u"], dynamo=True,
                      dynamic_shapes={"target": {0: batch}, "u0": {0: batch},
                                      "feats": {0: batch}})
    return path


def dagger_states(runtime_path: Path, vehicle_name: str, size: str = "full",
                  every: int = 10) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fly the student through the vehicle's benchmark scenarios; the problems it met.

    Args:
        runtime_path: The student's ``.json``.
        vehicle_name: Vehicle.
        size: Scenario size (``"full"`` or ``"tiny"``).
        every: Keep one problem in ``every`` control steps.

    Returns:
        ``(x, u0, target)`` of the visited problems.
    """
    vehicle = make_vehicle(vehicle_name)
    xs, us, ts = [], [], []
    for scen in scenario_names(vehicle_name):
        alloc = make_allocator("neural", vehicle, model=str(runtime_path), fallback=None,
                               record=True)
        fly(RunSpec(vehicle_name, "neural", scen, 0, size), allocator=alloc)
        rec = alloc.recorded[::every]
        xs += [r[0] for r in rec]
        us += [r[1] for r in rec]
        ts += [r[2] for r in rec]
    return np.array(xs), np.array(us), np.array(ts)


def distill(vehicle_name: str, n_samples: int, rounds: int, out: str | Path, *,
            seed: int = 0, jobs: int = 1, config: TrainConfig | None = None,
            progress: bool = True, size: str = "full", workdir: str | Path | None = None,
            dagger_every: int = 10, executor: Executor | None = None) -> Path:
    """The whole pipeline: label, train, DAgger ``rounds`` times, export.

    Args:
        vehicle_name: Vehicle.
        n_samples: Samples over the vehicle's ranges.
        rounds: DAgger rounds after the first fit.
        out: Output folder; the model is ``out/neural_VEHICLE.json`` (+ ``.npz``, ``.pt``,
            ``.onnx`` when ONNX export is available); the data goes to
            ``out/work/dataset_VEHICLE.npz`` and the chunks to ``out/work/chunks``.
        seed: Sampling and training seed.
        jobs: Worker processes for labelling (when no ``executor`` is given).
        config: Training settings.
        progress: Progress bars.
        size: Scenario size for the DAgger flights.
        workdir: Chunk folder (default ``out/work/chunks``), reused to resume.
        dagger_every: Keep one visited problem in this many control steps.
        executor: Where the teacher labels (:mod:`tiltbench.executor`; default local
            processes, ``jobs``).

    Returns:
        The model's ``.json`` path.
    """
    out = Path(out)
    cfg = config or TrainConfig(seed=seed)
    ds = generate(vehicle_name, n_samples, seed, workdir=workdir or out / "work" / "chunks",
                  jobs=jobs, teacher_options=TEACHER_OPTIONS, progress=progress,
                  executor=executor)
    vehicle = make_vehicle(vehicle_name)
    result = train(ds, cfg, progress=progress)
    model = export(result.net, ds, out / f"neural_{vehicle_name}")
    log = [{"round": 0, "samples": len(ds), "best_epoch": result.best_epoch,
            "val_loss": min(result.history["val"]), "seconds": result.seconds}]
    for r in range(1, rounds + 1):
        x, u0, tgt = dagger_states(model, vehicle_name, size, dagger_every)
        extra = Dataset(**label_on(executor, vehicle, x, u0, tgt, TEACHER_OPTIONS), meta={})
        ds = ds.concat(extra)
        result = train(ds, TrainConfig(**{**cfg.__dict__, "lr": cfg.lr / 3}),
                       net=result.net, progress=progress)
        model = export(result.net, ds, out / f"neural_{vehicle_name}")
        log.append({"round": r, "samples": len(ds), "added": len(x),
                    "best_epoch": result.best_epoch, "val_loss": min(result.history["val"]),
                    "seconds": result.seconds})
    ds.meta["dagger_rounds"] = rounds
    ds.save(out / "work" / f"dataset_{vehicle_name}.npz")
    extra = {"training": {"config": {**cfg.__dict__, "hidden": list(cfg.hidden)},
                          "rounds": log}}
    try:
        model = export(result.net, ds, out / f"neural_{vehicle_name}", extra=extra, onnx=True)
    except Exception as exc:  # noqa: BLE001 - ONNX is optional; say why it was skipped
        print(f"ONNX export skipped: {type(exc).__name__}: {exc}")
        model = export(result.net, ds, out / f"neural_{vehicle_name}", extra=extra)
    return model


TEACHER_OPTIONS: dict[str, Any] = {"max_iter": 300}
"""The teacher: ``sqp`` with the seed's weights and γ, and a 300-iteration cap — with the
seed's 60, 78 % of Table 5 draws stop unconverged (measured on 200 draws; 300 leaves 5 %), and an
unconverged answer is a poor label."""
