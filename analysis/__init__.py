"""Analysis and design tools: stability of the reduced dynamics, sweeps, robustness, design."""
