"""The agents (one file each: its equations, its typed ``Config`` with the paper's defaults).

Every class of the ten offline GCRL agents has the interface

- ``Agent.create(key, example_batch, config) -> agent``
- ``agent.update(batch) -> (agent, info)``  (jittable; ``info`` maps loss names to scalars)
- ``agent.total_loss(params, batch, key) -> (loss, info)``  (validation losses)
- ``agent.sample_actions(observations, goals, key, temperature=1.0) -> actions in [-1, 1]``

and a typed config class ``Agent.Config`` whose defaults are the paper's (puzzle-4x5 where
they depend on the task). Which agents there are, their names and per-task coefficients, is
the method table :mod:`hr.methods` (``hr.methods.AGENTS``, ``hr.methods.agent_config``); the
per-task settings that are not policy extraction are the task's (:class:`hr.tasks.Task`).
"""
