"""``tiltbench train``: Stable-Baselines3 agents on the tiltbench environments.

One call builds the vectorised training environments (``make_vec_env``; subprocesses when
``n_envs > 1``) under ``VecNormalize``, trains PPO, SAC or TD3 with the package's default
hyperparameters for that environment and action mode (``configs/sb3.yaml``, overridable by a
YAML file), and writes to the output folder:

* ``model.zip`` and ``vecnormalize.pkl`` (the normalisation statistics, saved with the model);
* ``config.yaml`` (the merged configuration used) and ``run.json`` (env id, mode, algorithm,
  seed, step count);
* ``checkpoints/`` — model and statistics every ``checkpoint_freq`` steps, written atomically
  (temporary file, then rename), the newest named in ``checkpoints/latest.json``;
* ``evaluations.json`` and TensorBoard logs (``tb/``): every ``eval_freq`` steps, the mean
  return and the evaluation suite's tracking and cross-coupling MSE on fixed-seed episodes;
* ``metrics.json``: the final evaluation of the agent, a random policy and the environment's
  classical baseline (PID + ``svd`` on the PVTOL, INDI + ``wls`` on the quad-plane, attitude PID
  + ``nullspace`` on the tiltrotor) on the same episodes;
* ``learning_curve.png``.

``resume=DIR`` continues from the newest checkpoint of ``DIR`` with its step count.
"""

from __future__ import annotations

import copy
import inspect
import json
import os
import time
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from tiltbench.artefacts import atomic_write, atomic_write_json, atomic_write_with
from tiltbench.envs.config import ACTION_MODES
from tiltbench.envs.randomise import check_options
from tiltbench.eval.policies import (
    algo_class,
    classical_policy,
    evaluate,
    random_policy,
    sb3_policy,
)
from tiltbench.eval.runs import plant_options
from tiltbench.training.actor_delay import actor_delay_callback, check_actor_delay
from tiltbench.training.caps import caps_options, install_caps
from tiltbench.training.config import default_config, merge_config
from tiltbench.training.vec_env import make_vec_env
from tiltbench.vehicles.profile import env_profile

TRAIN_KEYS = {"n_envs", "timesteps", "eval_freq", "eval_episodes", "checkpoint_freq",
              "normalize_reward", "eval_scenarios", "final_episodes", "vec_env", "torch_threads",
              "caps", "randomise", "eval_plants", "zero_start", "actor_delay"}
TOP_KEYS = {"algo", "env_kwargs", "train"}


def eval_scenarios(env_id: str, env_kwargs: dict[str, Any] | None = None) -> list[str]:
    """Scenarios of the final evaluation: the environment's named ones and random steps.

    Only those with the training episodes' observation: an agent trained on a scenario with
    outer-loop channels (the tiltrotor's ``"transition"``, a longer observation) is
    evaluated on it; one trained on random steps on the named scenarios without them.
    """
    spec = env_profile(env_id).env
    trained = (env_kwargs or {}).get("scenario", "random_steps")
    if isinstance(trained, str) and spec.follows_outer(trained):
        return [trained]
    return [*(n for n in spec.scenarios if not spec.follows_outer(n)), "random_steps"]


def validate_config(cfg: dict[str, Any], algo: str) -> None:
    """Raise ``ValueError`` naming any unknown key (top level, ``train`` or the algorithm's)."""
    unknown = set(cfg) - TOP_KEYS
    if unknown:
        raise ValueError(f"config: unknown key(s) {sorted(unknown)}; valid: {sorted(TOP_KEYS)}")
    unknown = set(cfg.get("train", {})) - TRAIN_KEYS
    if unknown:
        raise ValueError(f"config: unknown train key(s) {sorted(unknown)}; "
                         f"valid: {sorted(TRAIN_KEYS)}")
    params = set(inspect.signature(algo_class(algo).__init__).parameters) - {"self", "policy",
                                                                              "env"}
    unknown = set(cfg.get("algo", {})) - params
    if unknown:
        raise ValueError(f"config: unknown {algo} hyperparameter(s) {sorted(unknown)}")
    algo_kwargs(cfg.get("algo", {}))  # a malformed schedule raises here, before training


def load_config(env_id: str, algo: str, action_mode: str,
                path: str | os.PathLike | None = None) -> dict[str, Any]:
    """Defaults merged with a user YAML file, validated."""
    cfg = default_config(env_id, algo, action_mode)
    if path is not None:
        user = yaml.safe_load(Path(path).read_text()) or {}
        if not isinstance(user, dict):
            raise ValueError(f"config: {path} must hold a mapping")
        validate_config(user, algo)
        cfg = merge_config(cfg, user)
    validate_config(cfg, algo)
    return cfg


SCHEDULED = ("learning_rate", "clip_range")
"""Hyperparameters that may be given as a linear schedule, ``"lin_<start>"``."""


class LinearSchedule:
    """``start · progress_remaining``: SB3's schedule from ``start`` at the first step to 0.

    Written ``"lin_3e-4"`` in a config (RL Zoo's notation); picklable, so saved models load.
    """

    def __init__(self, start: float) -> None:
        self.start = float(start)

    def __call__(self, progress_remaining: float) -> float:
        return self.start * float(progress_remaining)

    def __repr__(self) -> str:
        return f"lin_{self.start:g}"


def algo_kwargs(algo_cfg: dict[str, Any], n_actions: int | None = None) -> dict[str, Any]:
    """The algorithm's keyword arguments with ``"lin_<start>"`` turned into schedules.

    ``action_noise`` (SAC, TD3) is given as a number, the standard deviation of Gaussian
    exploration noise added to every action (actions are in [-1, 1]); it becomes SB3's
    ``NormalActionNoise`` over ``n_actions`` dimensions (None: validated only). Without it
    SB3's TD3 explores with no noise at all.

    Raises:
        ValueError: naming the key of a malformed schedule, a schedule on a key that takes
            none, or an ``action_noise`` that is not a positive number.
    """
    out = dict(algo_cfg)
    if "action_noise" in algo_cfg:
        sigma = algo_cfg["action_noise"]
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or \
                not np.isfinite(sigma) or sigma <= 0:
            raise ValueError(f"action_noise: expected the positive standard deviation of the "
                             f"Gaussian exploration noise, got {sigma!r}")
        if n_actions is None:
            del out["action_noise"]
        else:
            from stable_baselines3.common.noise import NormalActionNoise

            out["action_noise"] = NormalActionNoise(np.zeros(n_actions),
                                                    np.full(n_actions, float(sigma)))
    for key, value in algo_cfg.items():
        if not (isinstance(value, str) and value.startswith("lin_")):
            continue
        if key not in SCHEDULED:
            raise ValueError(f"{key}: only {list(SCHEDULED)} take a 'lin_<start>' schedule")
        try:
            start = float(value[4:])
        except ValueError:
            raise ValueError(f"{key}: expected 'lin_<number>', got {value!r}") from None
        if not np.isfinite(start) or start <= 0:
            raise ValueError(f"{key}: the schedule's start must be positive, got {value!r}")
        out[key] = LinearSchedule(start)
    return out


def zero_action_head(model: Any) -> None:
    """Make a fresh agent's deterministic action zero in every state.

    In the residual mode the zero action flies the classical loop, so a residual agent
    should start there and learn corrections (residual policy learning). PPO's orthogonal
    initialisation scales its action layer by 0.01, close to that; SAC's and TD3's default
    initialisation does not: a fresh SAC residual agent on the quadrotor flew a tracking
    MSE of 2038 deg² against the loop's 6.8 at its first evaluation. The last layer of the
    mean action (PPO ``action_net``, SAC ``actor.mu``, TD3 the last linear layer of
    ``actor.mu``, copied to its target) gets zero weights and biases; its inputs still
    carry gradients, so it learns as before.

    Raises:
        ValueError: for a model whose action layer is none of these.
    """
    import torch

    policy = model.policy
    if hasattr(policy, "action_net"):
        layers = [policy.action_net]
    elif hasattr(model, "actor") and isinstance(getattr(model.actor, "mu", None),
                                                torch.nn.Linear):
        layers = [model.actor.mu]
    elif hasattr(model, "actor") and isinstance(getattr(model.actor, "mu", None),
                                                torch.nn.Sequential):
        layers = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)][-1:]
    else:
        layers = []
    if not layers:
        raise ValueError(f"model: no action layer to zero on a {type(model).__name__}")
    with torch.no_grad():
        layers[0].weight.zero_()
        layers[0].bias.zero_()
    target = getattr(model, "actor_target", None)
    if target is not None:
        target.load_state_dict(model.actor.state_dict())


def _env_kwargs(cfg: dict[str, Any], action_mode: str, allocator: str | None) -> dict[str, Any]:
    kw = {**cfg.get("env_kwargs", {}), "action_mode": action_mode}
    if action_mode in ("pseudo", "residual") and allocator is not None:
        kw["allocator"] = allocator
    if action_mode == "actuator":
        kw.pop("allocator", None)
    return kw


def _randomised(cfg: dict[str, Any], env_kwargs: dict[str, Any], seed: int, *,
                explicit_vec_env: bool) -> dict[str, Any]:
    """The training environments' options: ``env_kwargs`` plus ``train.randomise``.

    Randomised training steps single environments: ``cfg["train"]["vec_env"]`` becomes
    ``"dummy"`` unless a ``vec_env`` was asked for (then the core refuses a batch).

    Raises:
        ValueError: naming the option for an unknown key or a bad value
            (:func:`~tiltbench.envs.randomise.check_options`).
    """
    rand = check_options(cfg["train"].get("randomise") or {})
    if not any(rand.get(k) for k in ("randomise_plant", "randomise_wind",
                                     "randomise_turbulence")):
        return env_kwargs
    if not explicit_vec_env and cfg["train"].get("vec_env", "batched") == "batched":
        cfg["train"]["vec_env"] = "dummy"
    return {"plant_seed": int(seed), **env_kwargs, **rand}


def _atomic_save(obj_save: Any, path: Path) -> None:
    """``obj_save(name)`` (SB3's ``save``) through a temporary file, fsynced and renamed."""
    atomic_write_with(path, lambda tmp: obj_save(str(tmp)))


EVAL_SEED_BASE = 1_000_000
"""First reset seed of the evaluation episodes. Training resets are seeded ``seed`` …
``seed + n_envs − 1`` once and then continue their generators, so no evaluation episode
replays a training one (for training seeds below this)."""


def _eval_episodes(env_id: str, env_kwargs: dict[str, Any], policy_factory: Any,
                   episodes: int, scenarios: list[str] | None = None) -> dict[str, Any]:
    # default: the training episodes' scenario (random steps unless the config names one)
    return evaluate(env_id, policy_factory, env_kwargs,
                    scenarios or [env_kwargs.get("scenario", "random_steps")],
                    seeds=list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + episodes)))


def _on_plants(env_id: str, env_kwargs: dict[str, Any], plants: int, policy_factory: Any,
               episodes: int) -> dict[str, Any]:
    """Mean tracking / held-axis MSE over the benchmark's drawn plants ``1 … plants``.

    Each plant is the one ``tiltbench bench --seeds`` flies for that seed
    (:func:`~tiltbench.eval.runs.plant_options`), never in a randomised training's pool.
    """
    res = [_eval_episodes(env_id, {**env_kwargs, **plant_options(env_profile(env_id).name,
                                                                 k)},
                          policy_factory, episodes) for k in range(1, plants + 1)]
    return {m: float(np.mean([r[m] for r in res]))
            for m in ("tracking_mse", "cross_coupling_mse")} | {
        "terminated": int(sum(r["terminated"] for r in res))}


def evaluation_baseline(env_id: str, env_kwargs: dict[str, Any], episodes: int,
                        plants: int = 0) -> dict[str, Any]:
    """The classical loop on a training run's periodic evaluation episodes.

    Returns ``{"tracking_mse", "cross_coupling_mse", "terminated"}`` on the design model and,
    with ``plants``, the same under ``"plants"`` on the benchmark's drawn plants
    ``1 … plants`` — what ``evaluations.json``'s rows measure the agent on.
    """
    res = _eval_episodes(env_id, env_kwargs, classical_policy, episodes)
    out: dict[str, Any] = {k: res[k] for k in ("tracking_mse", "cross_coupling_mse",
                                              "terminated")}
    if plants:
        out["plants"] = _on_plants(env_id, env_kwargs, plants, classical_policy, episodes)
    return out


def final_evaluation(env_id: str, env_kwargs: dict[str, Any], agent: Any, seed: int,
                     scenarios: list[str], episodes: int) -> dict[str, dict[str, Any]]:
    """A trained agent's final evaluation: the agent, a random policy and the classical loop.

    Args:
        env_id: The training environment.
        env_kwargs: Its options (``run.json``'s ``env_kwargs``).
        agent: ``env -> policy`` of the agent (:func:`~tiltbench.eval.policies.sb3_policy`).
        seed: The training seed (seeds the random policy).
        scenarios: The evaluation scenarios (``metrics.json``'s ``scenarios``).
        episodes: Episodes per scenario, reset seeds from :data:`EVAL_SEED_BASE`.

    Returns:
        ``{"agent", "random", "classical"}``, each :func:`~tiltbench.eval.policies.evaluate`'s
        record.
    """
    return {
        "agent": _eval_episodes(env_id, env_kwargs, agent, episodes, scenarios),
        "random": _eval_episodes(env_id, env_kwargs, lambda env: random_policy(seed),
                                 episodes, scenarios),
        "classical": _eval_episodes(env_id, env_kwargs, lambda env: classical_policy(env),
                                    episodes, scenarios),
    }


def evaluation_fields(results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The fields of ``metrics.json`` that :func:`final_evaluation`'s ``results`` fill."""
    return {**{k: {m: v[m] for m in ("mean_return", "tracking_mse", "cross_coupling_mse",
                                     "terminated")} for k, v in results.items()},
            "per_scenario": {k: v["per_scenario"] for k, v in results.items()}}


def _callback(out: Path, env_id: str, env_kwargs: dict[str, Any], cfg: dict[str, Any],
              vecnorm: Any) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    train = cfg["train"]

    class TiltbenchCallback(BaseCallback):
        """Periodic atomic checkpoints and evaluation-suite metrics."""

        def __init__(self) -> None:
            super().__init__()
            self.next_ckpt = 0
            self.next_eval = 0
            self.plants = int(train.get("eval_plants", 0))
            path = out / "evaluations.json"
            self.history = json.loads(path.read_text()) if path.exists() else []

        def _on_training_start(self) -> None:
            self.next_ckpt = self.num_timesteps + int(train["checkpoint_freq"])
            self.next_eval = self.num_timesteps + int(train["eval_freq"])
            self.started = time.perf_counter()
            self.eval_seconds = 0.0  # spent evaluating, left out of train_seconds
            self.classical = None  # the classical loop on the evaluation plants (once)
            if self.plants and self.history and "plants" in self.history[-1]:
                self.classical = self.history[-1]["plants"]["classical"]
            self.before = self.history[-1].get("train_seconds", 0.0) if self.history else 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_ckpt:
                self.next_ckpt += int(train["checkpoint_freq"])
                save_checkpoint(out, self.model, vecnorm)
            if self.num_timesteps >= self.next_eval:
                self.next_eval += int(train["eval_freq"])
                self.evaluate()
            return True

        def evaluate(self) -> None:
            t0 = time.perf_counter()
            stats = copy.deepcopy(vecnorm)
            episodes = int(train["eval_episodes"])
            res = _eval_episodes(env_id, env_kwargs,
                                 lambda env: sb3_policy(self.model, stats), episodes)
            row = {"timesteps": int(self.num_timesteps), "time": time.time(),
                   "train_seconds": self.before + t0 - self.started - self.eval_seconds,
                   **{k: res[k] for k in ("mean_return", "tracking_mse", "cross_coupling_mse",
                                          "terminated")}}
            if self.plants:  # the agent and the classical loop on the benchmark's plants
                if self.classical is None:
                    self.classical = _on_plants(env_id, env_kwargs, self.plants,
                                                classical_policy, episodes)
                row["plants"] = {
                    "seeds": list(range(1, self.plants + 1)),
                    **_on_plants(env_id, env_kwargs, self.plants,
                                 lambda env: sb3_policy(self.model, stats), episodes),
                    "classical": self.classical}
            self.eval_seconds += time.perf_counter() - t0
            self.history.append(row)
            for k in ("mean_return", "tracking_mse", "cross_coupling_mse"):
                self.logger.record(f"eval/{k}", row[k])
            self.logger.dump(self.num_timesteps)
            atomic_write_json(out / "evaluations.json", self.history)

    return TiltbenchCallback()


def save_checkpoint(out: Path, model: Any, vecnorm: Any) -> Path:
    """Write ``checkpoints/step_N.zip`` + statistics atomically; point ``latest.json`` at it.

    Older checkpoints than the newest :data:`KEEP_CHECKPOINTS` are removed.
    """
    ck = out / "checkpoints"
    ck.mkdir(parents=True, exist_ok=True)
    step = int(model.num_timesteps)
    model_path = ck / f"step_{step}.zip"
    _atomic_save(model.save, model_path)
    if vecnorm is not None:
        _atomic_save(vecnorm.save, ck / f"step_{step}_vecnormalize.pkl")
    atomic_write_json(ck / "latest.json", {"step": step, "model": model_path.name})
    # keep the newest KEEP_CHECKPOINTS (a long run would otherwise keep hundreds)
    steps = sorted(int(p.stem.split("_")[1]) for p in ck.glob("step_*.zip"))
    for old in steps[:-KEEP_CHECKPOINTS]:
        for p in (ck / f"step_{old}.zip", ck / f"step_{old}_vecnormalize.pkl"):
            p.unlink(missing_ok=True)
    return model_path


KEEP_CHECKPOINTS = 3
"""Checkpoints kept in ``checkpoints/`` (the newest; ``latest.json`` names the last)."""


def train(env_id: str, algo: str = "ppo", action_mode: str = "pseudo", *,
          allocator: str | None = None, timesteps: int | None = None,
          n_envs: int | None = None, seed: int = 0, config: str | os.PathLike | None = None,
          out: str | os.PathLike = "runs/agent", resume: str | os.PathLike | None = None,
          progress: bool = True, final_episodes: int = 2,
          vec_env: str | None = None,
          smoothness: tuple[float, float] | None = None,
          randomise: dict[str, Any] | None = None,
          eval_plants: int | None = None) -> dict[str, Any]:
    """Train an agent and evaluate it against a random policy and the classical baseline.

    Args:
        env_id: ``tiltbench/PVTOL-v0``, ``tiltbench/QuadPlane-v0`` or ``tiltbench/Tiltrotor-v0``.
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        action_mode: ``"pseudo"``, ``"actuator"`` or ``"residual"`` (a correction of the
            classical loop; ``env_kwargs`` ``residual_space`` and ``residual_scale``).
        allocator: Allocator of the pseudo and residual modes (default from the config).
        timesteps: Total environment steps (default from the config); with ``resume``, the
            total to reach.
        n_envs: Training environments (the batch of the batched VecEnv).
        seed: Seed of SB3, the environments and the evaluation.
        config: YAML file overriding the defaults (unknown keys raise ``ValueError``).
        out: Output folder.
        resume: Folder of an earlier run to continue from its newest checkpoint.
        progress: Progress bar.
        final_episodes: Episodes per scenario in the final evaluation.
        vec_env: ``"batched"`` (one process, the default of the config), ``"dummy"`` or
            ``"subproc"`` (:func:`~tiltbench.training.vec_env.make_vec_env`).
        smoothness: ``(λ_T, λ_S)``: CAPS regularisation of the policy
            (:mod:`tiltbench.training.caps`; the config's ``train.caps`` sets σ and the
            batch too).
        randomise: Domain randomisation of the training episodes
            (:mod:`tiltbench.envs.randomise`: ``randomise_plant``, ``plant_pool``,
            ``randomise_wind``, ``randomise_turbulence``), over the config's
            ``train.randomise``. The pool is seeded by ``seed``; training then steps single
            environments (``vec_env`` ``"dummy"`` unless ``"subproc"`` is asked), and every
            evaluation flies the model (the benchmark's drawn plants are never in the pool).
        eval_plants: Also evaluate, every ``eval_freq`` steps, the agent and (once) the
            classical loop on the benchmark's drawn plants of seeds ``1 … eval_plants``
            (``evaluations.json``'s ``plants``; config ``train.eval_plants``).

    Returns:
        The content of ``metrics.json``.
    """
    import torch
    from stable_baselines3.common.vec_env import VecNormalize


    if env_id not in gym.registry:
        raise ValueError(f"env: unknown environment {env_id!r}")
    if action_mode not in ACTION_MODES:
        raise ValueError(f"action_mode: expected one of {ACTION_MODES}, got {action_mode!r}")
    cls = algo_class(algo)
    out = Path(out)
    state = None
    if resume is not None:
        res_dir = Path(resume)
        latest = res_dir / "checkpoints" / "latest.json"
        if not latest.exists():
            raise ValueError(f"resume: no checkpoint in {res_dir}")
        state = json.loads(latest.read_text())
        run = json.loads((res_dir / "run.json").read_text())
        env_id, algo, action_mode = run["env_id"], run["algo"], run["action_mode"]
        cls = algo_class(algo)
        cfg = yaml.safe_load((res_dir / "config.yaml").read_text())
        validate_config(cfg, algo)
        out = res_dir
    else:
        cfg = load_config(env_id, algo, action_mode, config)
    for name, value in (("timesteps", timesteps), ("n_envs", n_envs)):
        if value is not None:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name}: need an integer of at least 1, got {value!r}")
            cfg["train"][name] = int(value)
    if allocator is not None:
        cfg["env_kwargs"]["allocator"] = allocator
    if vec_env is not None:
        cfg["train"]["vec_env"] = vec_env
    if smoothness is not None:
        lt, ls = smoothness
        cfg["train"]["caps"] = {**(cfg["train"].get("caps") or {}), "temporal": float(lt),
                                "spatial": float(ls)}
    if eval_plants is not None:
        cfg["train"]["eval_plants"] = eval_plants
    plants = cfg["train"].get("eval_plants", 0)
    if isinstance(plants, bool) or not isinstance(plants, int) or plants < 0:
        raise ValueError(f"eval_plants: need an integer >= 0, got {plants!r}")
    if randomise is not None:
        cfg["train"]["randomise"] = {**(cfg["train"].get("randomise") or {}), **randomise}
    caps = caps_options(cfg["train"].get("caps"))  # a bad option fails before any work
    zero_start = cfg["train"].get("zero_start", True)
    if not isinstance(zero_start, bool):
        raise ValueError(f"zero_start: need true or false, got {zero_start!r}")
    if action_mode == "residual":
        cfg["train"]["zero_start"] = zero_start  # recorded in config.yaml
    actor_delay = check_actor_delay(cfg["train"].get("actor_delay", 0), algo)
    env_kwargs = _env_kwargs(cfg, action_mode, allocator)
    train_kwargs = _randomised(cfg, env_kwargs, seed, explicit_vec_env=vec_env is not None)
    _warn_quick_paths(cfg, algo)
    torch.set_num_threads(int(cfg["train"].get("torch_threads", 1)))
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "config.yaml", yaml.safe_dump(cfg, sort_keys=True))
    n = int(cfg["train"]["n_envs"])
    venv = make_vec_env(env_id, n, seed=seed, vec_env=cfg["train"].get("vec_env", "batched"),
                        **train_kwargs)
    n_act = int(np.prod(venv.action_space.shape))
    if state is not None:
        ck = out / "checkpoints"
        vecnorm = VecNormalize.load(str(ck / f"step_{state['step']}_vecnormalize.pkl"), venv)
        model = cls.load(str(ck / state["model"]), env=vecnorm, tensorboard_log=str(out / "tb"))
        if "action_noise" in cfg["algo"]:  # rebuilt as the run began
            model.action_noise = algo_kwargs(cfg["algo"], n_act)["action_noise"]
    else:
        vecnorm = VecNormalize(venv, norm_obs=True,
                               norm_reward=bool(cfg["train"]["normalize_reward"]),
                               gamma=float(cfg["algo"].get("gamma", 0.99)))
        model = cls("MlpPolicy", vecnorm, seed=seed, verbose=0, tensorboard_log=str(out / "tb"),
                    device="cpu", **algo_kwargs(cfg["algo"], n_act))
        if action_mode == "residual" and zero_start:  # start at the classical loop
            zero_action_head(model)
    if caps is not None:  # smoothness regularisation of the policy (training/caps.py)
        install_caps(model, caps)
    atomic_write_json(out / "run.json", {"env_id": env_id, "algo": algo,
                                         "action_mode": action_mode, "seed": seed,
                                         "env_kwargs": env_kwargs,
                                         "randomisation": {k: v for k, v in train_kwargs.items()
                                                           if k not in env_kwargs}})
    callback = _callback(out, env_id, env_kwargs, cfg, vecnorm)
    callbacks = [callback] + ([actor_delay_callback(actor_delay)] if actor_delay else [])
    remaining = int(cfg["train"]["timesteps"]) - int(model.num_timesteps)
    t0 = time.perf_counter()
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=progress,
                    reset_num_timesteps=state is None, tb_log_name=algo)
    seconds = time.perf_counter() - t0
    if remaining > 0 and (not callback.history or
                          callback.history[-1]["timesteps"] != int(model.num_timesteps)):
        callback.evaluate()  # the curve always ends at the final model, however short the run
    save_checkpoint(out, model, vecnorm)
    _atomic_save(model.save, out / "model.zip")
    _atomic_save(vecnorm.save, out / "vecnormalize.pkl")
    venv.close()
    stats = copy.deepcopy(vecnorm)
    stats.training = False
    scen = list(cfg["train"].get("eval_scenarios") or eval_scenarios(env_id, env_kwargs))
    final_episodes = int(cfg["train"].get("final_episodes", final_episodes))
    if progress:
        print(f"final evaluation: the agent, a random policy and the classical loop, "
              f"{final_episodes} episode(s) of each of {len(scen)} scenario(s)", flush=True)
    results = final_evaluation(env_id, env_kwargs, lambda env: sb3_policy(model, stats), seed,
                               scen, final_episodes)
    trained_on = env_kwargs.get("scenario", "random_steps")
    doc = {"env_id": env_id, "algo": algo, "action_mode": action_mode, "seed": seed,
           "timesteps": int(model.num_timesteps), "train_seconds": seconds,
           "scenarios": scen, "episodes_per_scenario": final_episodes,
           "evaluation": {
               "held_out": [c for c in scen if c != trained_on],
               "training_distribution": [c for c in scen if c == trained_on],
               "seeds": list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + final_episodes)),
               "about": (
                   "training episodes are random step sequences from seeds "
                   f"{seed}..{seed + n - 1} and their generators; 'held_out' are the "
                   "seeds' named scenarios, never trained on; 'training_distribution' "
                   "random steps drawn from evaluation seeds never used in training"
                   if trained_on == "random_steps" else
                   f"training episodes are the {trained_on!r} scenario from seeds "
                   f"{seed}..{seed + n - 1} (their start jitter); 'training_distribution' "
                   "is that scenario from evaluation seeds never used in training")
               + ("; training drew a plant per episode (run.json 'randomisation'), every "
                  "evaluation flies the design model" if train_kwargs != env_kwargs else "")},
           "units": "MSE in deg² (angles) and m² (positions), mean over channels and episodes",
           **evaluation_fields(results)}
    atomic_write_json(out / "metrics.json", doc, default=float)
    plot_learning_curve(out)
    return doc


def _warn_quick_paths(cfg: dict[str, Any], algo: str) -> None:
    """Say so when a run is too short to learn or to be evaluated along the way."""
    total = int(cfg["train"]["timesteps"])
    starts = cfg["algo"].get("learning_starts")
    if starts is not None and total <= int(starts):
        warnings.warn(f"timesteps: {total} steps do not pass {algo}'s learning_starts "
                      f"({starts}): no gradient step will be taken; the final evaluation is "
                      f"that of the untrained policy", UserWarning, stacklevel=3)
    if total < int(cfg["train"]["eval_freq"]):
        warnings.warn(f"timesteps: {total} steps are fewer than eval_freq "
                      f"({cfg['train']['eval_freq']}): the learning curve has one point, the "
                      f"final evaluation", UserWarning, stacklevel=3)


def plot_learning_curve(out: Path) -> Path | None:
    """``learning_curve.png`` from ``evaluations.json`` and the baselines of ``metrics.json``."""
    path = out / "evaluations.json"
    if not path.exists():
        return None
    hist = json.loads(path.read_text())
    if not hist:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = json.loads((out / "metrics.json").read_text()) if (out / "metrics.json").exists() \
        else {}
    steps = [h["timesteps"] for h in hist]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    per = metrics.get("per_scenario", {})

    def baseline(who: str, key: str) -> float | None:
        vals = []
        for name, row in per.get(who, {}).items():
            if name.startswith("random_steps/"):
                tm = row["tracking_mse"]
                vals.append(row["return"] if key == "mean_return" else
                            float(np.mean(list(tm.values()))) if tm else 0.0)
        return float(np.mean(vals)) if vals else None

    for ax, key, label in ((axes[0], "mean_return", "mean return"),
                           (axes[1], "tracking_mse", "tracking MSE [deg² / m²]")):
        ax.plot(steps, [h[key] for h in hist], "o-", label="agent (random steps)")
        for who, style in (("classical", "k--"), ("random", "r:")):
            b = baseline(who, key)
            if b is not None:
                ax.axhline(b, ls=style[1:], color=style[0], lw=1, label=f"{who} (same episodes)")
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        if key == "tracking_mse":
            ax.set_yscale("log")
    axes[0].legend(fontsize=7)
    title = f"{metrics.get('algo', '')} on {metrics.get('env_id', '')} " \
            f"({metrics.get('action_mode', '')})"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    png = out / "learning_curve.png"
    atomic_write_with(png, lambda tmp: fig.savefig(tmp, dpi=90))
    plt.close(fig)
    return png
