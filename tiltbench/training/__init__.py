"""Learning: teacher-labelled datasets, the distilled neural allocator, SB3 training.

``make_vec_env(env_id, n_envs, seed=…, **env_kwargs)`` gives SB3 training environments over
the batched core; ``load_policy(DIR)`` a trained agent ready to ``predict``.
"""

from tiltbench.training.policy import LoadedPolicy, load_policy, shipped_policies
from tiltbench.training.vec_env import BatchedVecEnv, make_vec_env

__all__ = ["BatchedVecEnv", "LoadedPolicy", "load_policy", "make_vec_env", "shipped_policies"]
