"""Command-line pieces the example scripts share: a series of film grids and case overrides,
each refused with a message that names the option and what it expects."""

from __future__ import annotations

import argparse


def grid_series(ap: argparse.ArgumentParser, text: str, example: str = "37x21,73x41"):
    """``"37x21,73x41"`` -> ``[(37, 21), (73, 41)]``; ``ap.error`` on anything else, or on a
    grid the case loader refuses (too few or too many nodes)."""
    from taichi_lube import load_config
    from taichi_lube.config import ConfigError

    try:
        grids = [tuple(int(n) for n in g.lower().split("x")) for g in text.split(",")]
    except ValueError:
        grids = [()]
    if any(len(g) != 2 for g in grids):
        ap.error(f"--grids={text!r}: expected NTxNY sizes, e.g. {example}")
    for g in grids:
        try:
            load_config(None, **{"numerics.grid_theta": g[0], "numerics.grid_axial": g[1]})
        except ConfigError as err:
            ap.error(f"--grids={text!r}: {err}")
    return grids


def case_overrides(ap: argparse.ArgumentParser, sets):
    """``--set KEY=VALUE`` options as ``(key, value)`` pairs, parsed as ``taichi-lube run --set``
    parses them (TOML values: 2 is a number, "30 um" a length) and checked on the default case
    (an unknown key or a bad value is refused before any work)."""
    from taichi_lube import load_config
    from taichi_lube.cli import _setting
    from taichi_lube.config import ConfigError

    try:
        pairs = [_setting(s) for s in sets]
        load_config(None, **dict(pairs))
    except (argparse.ArgumentTypeError, ConfigError) as err:
        ap.error(f"--set: {err}")
    return pairs
