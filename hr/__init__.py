"""hr: a reproducible workbook for "Horizon Reduction Makes RL Scalable" (NeurIPS 2025)."""

from hr import envs as _envs  # noqa: F401  (prepares MuJoCo / gymnasium before they are imported)

__version__ = "0.1.0"
