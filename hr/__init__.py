"""hr: a reproducible workbook for "Horizon Reduction Makes RL Scalable" (NeurIPS 2025)."""

__version__ = "0.1.0"
