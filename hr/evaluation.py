"""Batched evaluation: every episode of every evaluation goal of a round runs in lockstep.

Protocol (docs/evaluation.md): each evaluation goal ``task_id`` (cube-double without task
4) gets ``episodes`` episodes (15 in the paper), reset with ``options=dict(task_id=k)``; the
goal vector is ``info['goal']``; an episode ends when the environment terminates (OGBench
evaluation envs terminate at the goal) or at its registered length, and it succeeds if
``info['success']`` is true at its end. Actions are taken at temperature 0.

Instead of one policy call per episode step, :func:`evaluate` keeps ``num_goals * episodes``
environments and makes one batched policy call per environment step for all of them; the
environments are stepped in worker processes when ``workers > 0`` (MuJoCo stepping is the
other half of the cost). Episode ``j`` of goal ``k`` has its own environment seed and its own
policy key (``fold_in(fold_in(key, k), j)``, then ``fold_in(., t)`` at step ``t``), so a
one-episode-at-a-time loop (:func:`evaluate_sequential`) with the same seeds and keys gives the
same episodes, which the tests check.
"""

from __future__ import annotations

import copy
import dataclasses
import multiprocessing as mp
import re
import time
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from hr.envs.ogbench_envs import episode_length, eval_task_ids, make_env
from hr.locks import describe_exit
from hr.tasks import Task

# policy(observations [E, obs], goals [E, goal], keys [E, 2] uint32) -> actions [E, act]
Policy = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


_GOAL_COLUMN = re.compile(r"^eval/task\d+_success$")


def goal_columns(columns) -> list[str]:
    """The per-goal success columns (``eval/taskN_success``, as :meth:`EvalResult.metrics` names
    them) among ``columns``: one per evaluation goal."""
    return [c for c in columns if _GOAL_COLUMN.match(str(c))]


@dataclasses.dataclass
class EvalResult:
    """Per-goal and overall success of one evaluation round."""

    task_ids: list[int]
    success: np.ndarray  # [num_goals, episodes] bool
    lengths: np.ndarray  # [num_goals, episodes] int
    wall_seconds: float
    env_steps: int

    @property
    def per_goal(self) -> dict[int, float]:
        return {k: float(s.mean()) for k, s in zip(self.task_ids, self.success)}

    @property
    def overall(self) -> float:
        """Mean over goals of the per-goal success (equal episodes per goal: the mean)."""
        return float(np.mean([s.mean() for s in self.success]))

    def metrics(self) -> dict[str, float]:
        out = {f"eval/task{k}_success": v for k, v in self.per_goal.items()}
        out["eval/overall_success"] = self.overall
        return out

    @property
    def episodes_per_second(self) -> float:
        return self.success.size / max(self.wall_seconds, 1e-9)


def episode_seed(seed: int, task_id: int, episode: int) -> int:
    """Environment reset seed of episode ``episode`` of goal ``task_id`` (distinct, fixed)."""
    return (int(seed) * 1_000_003 + int(task_id) * 10_007 + int(episode)) % (2**31 - 1)


def episode_keys(key, task_ids: Sequence[int], episodes: int) -> np.ndarray:
    """``[num_goals, episodes, 2]`` per-episode policy keys ``fold_in(fold_in(key, k), j)``."""
    def one(k, j):
        return jax.random.fold_in(jax.random.fold_in(key, k), j)

    ks = jnp.asarray(task_ids)[:, None] * jnp.ones((1, episodes), jnp.int32)
    js = jnp.ones((len(task_ids), 1), jnp.int32) * jnp.arange(episodes)[None, :]
    return np.asarray(jax.vmap(jax.vmap(one))(ks, js))


_fold_steps = jax.jit(jax.vmap(jax.random.fold_in, in_axes=(0, None)))


def step_keys(ep_keys: np.ndarray, t: int) -> np.ndarray:
    """``fold_in(episode_key, t)`` for a batch of episode keys ``[E, 2]``."""
    return np.asarray(_fold_steps(jnp.asarray(ep_keys), t))


# --------------------------------------------------------------------------------------------
# Environments: in-process or in worker processes
# --------------------------------------------------------------------------------------------


def seeded_reset(env, seed: int, task_id: int):
    """``env.reset`` made reproducible: OGBench's maze resets draw their start noise from the
    global NumPy generator and random settling actions from the action space, neither of which
    ``reset(seed=...)`` seeds; both are seeded here too (the global state is put back)."""
    state = np.random.get_state()
    try:
        np.random.seed(seed)
        env.action_space.seed(seed)
        return env.reset(seed=int(seed), options=dict(task_id=int(task_id)))
    finally:
        np.random.set_state(state)


def _make(task: Task):
    return make_env(task)


def clone_env(env):
    """A copy of an OGBench environment that shares its read-only parts.

    A manipulation env holds two MuJoCo models (the scene's, ~63 MB, and its IK controller's)
    and a dm_control MJCF tree; a fresh env costs ~190 MB, so 75 of them (one evaluation
    round) would not fit in memory. The copy shares the models and MJCF objects, gets new
    ``MjData`` (all state is set by ``reset``) and deep copies of everything else (task state,
    random generators, spaces). tests/test_evaluation.py checks that clones and fresh envs
    give the same episodes.
    """
    if getattr(env.unwrapped, "_never_compiled", False):
        env.reset(seed=0)  # OGBench compiles the model on the first reset: share that one
    memo: dict = {}
    seen: set = set()

    def visit(v, depth=0):
        if id(v) in seen or depth > 12:
            return
        seen.add(id(v))
        module = type(v).__module__
        if isinstance(v, mujoco.MjModel) or module.startswith("dm_control"):
            memo[id(v)] = v
        elif isinstance(v, mujoco.MjData):
            memo[id(v)] = mujoco.MjData(v.model)
        elif isinstance(v, list | tuple):
            for x in v:
                visit(x, depth + 1)
        elif isinstance(v, dict):
            for x in v.values():
                visit(x, depth + 1)
        elif module.startswith(("ogbench", "gymnasium")) and hasattr(v, "__dict__"):
            for x in vars(v).values():
                visit(x, depth + 1)

    visit(env)
    models = [v for v in memo.values() if isinstance(v, mujoco.MjModel)]
    for v in list(memo.values()):  # a MjData made above must belong to a shared model
        if isinstance(v, mujoco.MjData) and not any(v.model is m for m in models):
            raise RuntimeError("clone_env: MjData of an unshared model")
    return copy.deepcopy(env, memo)


class _Slice:
    """Environments ``[lo, hi)`` of a batch, stepped in this process.

    OGBench manipulation envs keep state across resets (puzzle's first observation after a
    reset can differ by a whole feature depending on the previous episode), so every round
    starts from fresh copies of one template env (:func:`clone_env`, shared models, ~1 MB
    each): an episode depends only on its seed and its actions, in any evaluator and any
    round (up to MuJoCo's ~1e-17 dependence on memory alignment). Envs that cannot be cloned
    (gymnasium's EzPickle maze envs, small) are built once and reused.
    """

    def __init__(self, task: Task, n: int):
        self.task, self.n = task, n
        self.template = _make(task)
        try:
            self.envs = [clone_env(self.template) for _ in range(n)]
            self.clonable = True
        except Exception:  # noqa: BLE001
            self.envs = [self.template] + [_make(task) for _ in range(n - 1)]
            self.clonable = False
        self._used = False

    def reset(self, seeds, task_ids):
        if self._used and self.clonable:
            self.envs = [clone_env(self.template) for _ in range(self.n)]
        self._used = True
        obs, goals = [], []
        for env, s, k in zip(self.envs, seeds, task_ids):
            ob, info = seeded_reset(env, int(s), int(k))
            obs.append(ob)
            goals.append(info["goal"])
        return np.asarray(obs, np.float32), np.asarray(goals, np.float32)

    def step(self, actions, active):
        n = len(self.envs)
        obs = [None] * n
        success = np.zeros(n, bool)
        done = np.zeros(n, bool)
        for i, env in enumerate(self.envs):
            if not active[i]:
                continue
            ob, _, term, trunc, info = env.step(np.asarray(actions[i]))
            obs[i] = ob
            success[i] = bool(info.get("success", False))
            done[i] = bool(term or trunc)
        return obs, success, done

    def close(self):
        for env in {id(e): e for e in [self.template, *self.envs]}.values():
            env.close()


def _worker(conn, task: Task, n: int):
    envs = _Slice(task, n)
    try:
        while True:
            cmd, args = conn.recv()
            if cmd == "close":
                break
            conn.send(getattr(envs, cmd)(*args))
    finally:
        envs.close()
        conn.close()


class VecEnv:
    """``num_envs`` copies of an evaluation environment, stepped in lockstep.

    ``workers = 0`` steps them in this process; ``workers > 0`` splits them over that many
    processes (started with ``spawn``, so they never inherit JAX's state). Inactive
    environments (finished episodes) are not stepped.
    """

    def __init__(self, task: Task, num_envs: int, workers: int = 0):
        self.num_envs = num_envs
        self.workers = min(workers, num_envs)
        if self.workers == 0:
            self._local = _Slice(task, num_envs)
            self._bounds = [(0, num_envs)]
            return
        sizes = [num_envs // self.workers + (i < num_envs % self.workers)
                 for i in range(self.workers)]
        ctx = mp.get_context("spawn")
        self._bounds, self._conns, self._procs = [], [], []
        lo = 0
        for size in sizes:
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, task, size), daemon=True)
            proc.start()
            child.close()
            self._bounds.append((lo, lo + size))
            self._conns.append(parent)
            self._procs.append(proc)
            lo += size

    def _call(self, cmd, per_slice_args):
        if self.workers == 0:
            return [getattr(self._local, cmd)(*per_slice_args[0])]
        try:
            for conn, args in zip(self._conns, per_slice_args):
                conn.send((cmd, args))
            return [conn.recv() for conn in self._conns]
        except (BrokenPipeError, EOFError, ConnectionResetError):
            raise RuntimeError(self._deaths()) from None

    def _deaths(self) -> str:
        """Which environment worker processes died, and how (a pipe error says neither)."""
        for proc in self._procs:
            proc.join(timeout=1.0)
        dead = [f"process {p.pid} by {describe_exit(p.exitcode)}" for p in self._procs
                if p.exitcode is not None]
        return ("an evaluation worker was killed (" + "; ".join(dead) + ")" if dead
                else "an evaluation worker stopped answering")

    def reset(self, seeds, task_ids):
        outs = self._call("reset", [(seeds[lo:hi], task_ids[lo:hi]) for lo, hi in self._bounds])
        return (np.concatenate([o[0] for o in outs]), np.concatenate([o[1] for o in outs]))

    def step(self, actions, active):
        outs = self._call("step", [(actions[lo:hi], active[lo:hi]) for lo, hi in self._bounds])
        obs = [ob for o in outs for ob in o[0]]
        return obs, np.concatenate([o[1] for o in outs]), np.concatenate([o[2] for o in outs])

    def close(self):
        if self.workers == 0:
            self._local.close()
            return
        for conn in self._conns:
            try:
                conn.send(("close", ()))
            except (BrokenPipeError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


# --------------------------------------------------------------------------------------------
# Evaluation loops
# --------------------------------------------------------------------------------------------


def _setup(task: Task, task_ids, max_steps):
    if task_ids is None:
        task_ids = eval_task_ids(task)
    horizon = episode_length(task)
    if max_steps is not None:
        horizon = min(horizon, int(max_steps))
    return list(task_ids), horizon


def evaluate(
    policy: Policy,
    task: Task,
    key,
    *,
    episodes: int = 15,
    seed: int = 0,
    workers: int = 0,
    task_ids: Sequence[int] | None = None,
    max_steps: int | None = None,
    venv: VecEnv | None = None,
) -> EvalResult:
    """One evaluation round, all episodes in lockstep, one batched ``policy`` call per step.

    ``max_steps`` cuts episodes shorter than the registered length (quick checks only; the
    paper's numbers use the registered length). ``venv`` reuses a :class:`VecEnv` of
    ``len(task_ids) * episodes`` environments across rounds.
    """
    task_ids, horizon = _setup(task, task_ids, max_steps)
    g, e = len(task_ids), episodes
    n = g * e
    seeds = np.array([episode_seed(seed, k, j) for k in task_ids for j in range(e)])
    tasks = np.repeat(task_ids, e)
    ep_keys = episode_keys(key, task_ids, e).reshape(n, -1)
    own = venv is None
    venv = venv or VecEnv(task, n, workers)
    if venv.num_envs != n:
        raise ValueError(f"venv has {venv.num_envs} environments, the round needs {n}")
    t0 = time.perf_counter()
    try:
        obs, goals = venv.reset(seeds, tasks)
        active = np.ones(n, bool)
        success = np.zeros(n, bool)
        lengths = np.zeros(n, int)
        steps = 0
        for t in range(horizon):
            actions = np.asarray(policy(obs, goals, step_keys(ep_keys, t)))
            new_obs, succ, done = venv.step(actions, active)
            for i in np.flatnonzero(active):
                obs[i] = new_obs[i]
            steps += int(active.sum())
            lengths[active] += 1
            success[active] = succ[active]
            done = done | (t + 1 >= horizon)
            active &= ~done
            if not active.any():
                break
    finally:
        if own:
            venv.close()
    return EvalResult(task_ids, success.reshape(g, e), lengths.reshape(g, e),
                      time.perf_counter() - t0, steps)


def evaluate_sequential(
    policy: Policy,
    task: Task,
    key,
    *,
    episodes: int = 15,
    seed: int = 0,
    task_ids: Sequence[int] | None = None,
    max_steps: int | None = None,
) -> EvalResult:
    """The common loop: one episode at a time, one policy call (batch of 1) per step; the
    same environment seeds and policy keys as :func:`evaluate` (the reference to match)."""
    task_ids, horizon = _setup(task, task_ids, max_steps)
    envs = _Slice(task, 1)  # a fresh (cloned) env per episode, as in evaluate
    ep_keys = episode_keys(key, task_ids, episodes)
    success = np.zeros((len(task_ids), episodes), bool)
    lengths = np.zeros((len(task_ids), episodes), int)
    steps = 0
    t0 = time.perf_counter()
    try:
        for a, k in enumerate(task_ids):
            for j in range(episodes):
                obs, goals = envs.reset([episode_seed(seed, k, j)], [k])
                ob, goal, env = obs[0], goals[0], envs.envs[0]
                for t in range(horizon):
                    keys = step_keys(ep_keys[a, j][None], t)
                    action = np.asarray(policy(np.asarray(ob, np.float32)[None], goal[None],
                                               keys))[0]
                    ob, _, term, trunc, info = env.step(action)
                    steps += 1
                    lengths[a, j] += 1
                    if term or trunc:
                        break
                success[a, j] = bool(info.get("success", False))
    finally:
        envs.close()
    return EvalResult(task_ids, success, lengths, time.perf_counter() - t0, steps)


@jax.jit
def _agent_actions(agent, observations, goals, keys, temperature):
    def one(o, g, k):
        return agent.sample_actions(o[None], g[None], k, temperature=temperature)[0]

    return jax.vmap(one)(observations, goals, keys)


def agent_policy(agent, temperature: float = 0.0) -> Policy:
    """A :data:`Policy` from an agent: each row gets its own key (vmapped ``sample_actions``),
    one jitted call for the whole batch, at ``temperature`` (0: no Gaussian noise). The jitted
    function takes the agent as an argument, so new parameters do not recompile it."""
    temp = jnp.float32(temperature)

    def policy(observations, goals, keys):
        return np.asarray(_agent_actions(agent, jnp.asarray(observations, jnp.float32),
                                         jnp.asarray(goals, jnp.float32), jnp.asarray(keys),
                                         temp))

    return policy
