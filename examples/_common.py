"""Command-line arguments the examples share (small sizes by default: CI runs them)."""

from __future__ import annotations

import argparse


def parser(description: str) -> argparse.ArgumentParser:
    """An argument parser with the world size, episode length and seed."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--groups", type=int, default=2, help="number of groups")
    p.add_argument("--robots-per-group", type=int, default=5, help="robots per group")
    p.add_argument("--max-steps", type=int, default=50, help="episode length")
    p.add_argument("--seed", type=int, default=0, help="seed of the first reset")
    return p
