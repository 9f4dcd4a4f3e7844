"""n-step SAC+BC, paper appendix D: SAC+BC whose critic bootstraps after ``n`` steps,

    L^Q = E[ BCE( Q(s_h, a_h, g), sum_{i<n} gamma^i r(s_{h+i}, g) + gamma^n Q_bar(s_{h+n}, a^pi, g) ) ],
    a^pi ~ pi(. | s_{h+n}, g),

with the segment truncated at the goal and at the trajectory end (docs/goals-and-targets.md: the
batch's ``high_value_rewards``, ``high_value_masks``, ``high_value_steps``). Everything else,
the actor objective included, is SAC+BC's (:mod:`hr.agents.sacbc`).
"""

from __future__ import annotations

import dataclasses

from hr.agents.base import HierarchicalConfig
from hr.agents.sacbc import SACBC, SACBCConfig


@dataclasses.dataclass(frozen=True)
class NSACBCConfig(SACBCConfig, HierarchicalConfig):
    alpha: float = 0.1


class NSACBC(SACBC):
    """n-step SAC+BC on hierarchical batches."""

    Config = NSACBCConfig

    HIERARCHICAL = True
    CRITIC_KEYS = dict(goals="high_value_goals", next_observations="high_value_next_observations",
                       rewards="high_value_rewards", masks="high_value_masks",
                       steps="high_value_steps")
    ACTOR_GOALS = "high_actor_goals"
