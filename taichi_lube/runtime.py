"""The one owner of the Taichi runtime.

Everything in taichi_lube that launches a kernel calls :func:`ensure_init` first; nothing
else calls ``ti.init``. The runtime starts lazily on first use with float64 as the default
float type, the version check off and the offline kernel cache in a user cache folder.

Settings, in order of precedence: arguments of :func:`configure` (before the first kernel
launch, or it re-initialises Taichi), then environment variables

- ``TAICHI_LUBE_ARCH``: ``cpu`` (default), ``cuda``, ``vulkan``, ``metal`` or ``gpu``;
- ``TAICHI_LUBE_THREADS``: CPU thread count (default: all cores);
- ``TAICHI_LUBE_CACHE``: kernel cache folder (default ``$XDG_CACHE_HOME/taichi-lube/ticache``).
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass

# Taichi reads these at import time: set them before anything imports taichi.
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

import taichi as ti  # noqa: E402

ARCHES = ("cpu", "cuda", "vulkan", "metal", "gpu")


@dataclass(frozen=True)
class RuntimeConfig:
    """How Taichi was (or will be) started."""

    arch: str = "cpu"
    threads: int | None = None
    cache_dir: str = ""


_config: RuntimeConfig | None = None
_started: RuntimeConfig | None = None
_starts = 0


def _user_cache() -> str:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "taichi-lube")


def cache_root() -> str:
    """Where cached results live: ``$TAICHI_LUBE_CACHE``, else ``$XDG_CACHE_HOME/taichi-lube``."""
    return os.environ.get("TAICHI_LUBE_CACHE") or _user_cache()


def _default_cache_dir() -> str:
    return os.path.join(_user_cache(), "ticache")


def _from_env() -> RuntimeConfig:
    arch = os.environ.get("TAICHI_LUBE_ARCH", "cpu").strip().lower() or "cpu"
    threads_s = os.environ.get("TAICHI_LUBE_THREADS", "").strip()
    threads = None
    if threads_s:
        try:
            threads = int(threads_s)
        except ValueError:
            raise ValueError(
                f"TAICHI_LUBE_THREADS={threads_s!r}: expected a positive whole number"
            ) from None
    return RuntimeConfig(arch, threads, os.environ.get("TAICHI_LUBE_CACHE") or _default_cache_dir())


def _validate(cfg: RuntimeConfig) -> None:
    if cfg.arch not in ARCHES:
        raise ValueError(f"arch={cfg.arch!r}: expected one of {', '.join(ARCHES)}")
    if cfg.threads is not None and (not isinstance(cfg.threads, int) or cfg.threads < 1):
        raise ValueError(f"threads={cfg.threads!r}: expected a positive whole number or None")


def configure(arch: str | None = None, threads: int | None = None, cache_dir: str | None = None) -> None:
    """Choose the Taichi backend before (or between) solves.

    Parameters
    ----------
    arch : {"cpu", "cuda", "vulkan", "metal", "gpu"}, optional
        Backend. A GPU arch that the machine lacks raises ``RuntimeError`` at start-up
        rather than silently falling back to the CPU.
    threads : int, optional
        CPU threads for parallel loops (cpu arch only).
    cache_dir : str, optional
        Folder for Taichi's offline kernel cache.
    """
    global _config
    env = _from_env()
    cfg = RuntimeConfig(
        arch=(arch or env.arch).lower(),
        threads=threads if threads is not None else env.threads,
        cache_dir=cache_dir or env.cache_dir,
    )
    _validate(cfg)
    _config = cfg
    if _started is not None and _started != cfg:
        ti.reset()
        _start(cfg)


def _start(cfg: RuntimeConfig) -> None:
    global _started, _starts
    kwargs = dict(
        arch=getattr(ti, cfg.arch),
        default_fp=ti.f64,
        default_ip=ti.i32,
        offline_cache=True,
        offline_cache_file_path=cfg.cache_dir,
        log_level=ti.WARN,
        enable_fallback=False,
    )
    if cfg.arch == "cpu" and cfg.threads:
        kwargs["cpu_max_num_threads"] = cfg.threads
    os.makedirs(cfg.cache_dir, exist_ok=True)
    # ti.init prints "[Taichi] Starting on arch=..." unconditionally; keep stdout clean
    # for the CLI's machine-readable output.
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            ti.init(**kwargs)
        except Exception as exc:  # Taichi raises RuntimeError for a missing backend
            raise RuntimeError(
                f"could not start Taichi with arch={cfg.arch!r} ({exc}); "
                "use arch='cpu' or a machine that has this backend"
            ) from exc
    _started = cfg
    _starts += 1


def cpu_threads() -> int:
    """The CPU threads the parallel loops can use: ``threads`` if set, else the cores this
    process may run on."""
    cfg = ensure_init()
    if cfg.threads:
        return cfg.threads
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:      # not on Linux
        return os.cpu_count() or 1


def ensure_init() -> RuntimeConfig:
    """Start Taichi if it has not been started; return the configuration in force."""
    if _started is None:
        cfg = _config or _from_env()
        _validate(cfg)
        _start(cfg)
    return _started  # type: ignore[return-value]


def generation() -> tuple:
    """(configuration, start count) of the runtime in force, starting it if need be: what a cache
    of Taichi objects (ndarrays, argument packs) is keyed by, since a restart, even with the same
    configuration, invalidates them."""
    return ensure_init(), _starts


def current() -> RuntimeConfig | None:
    """The configuration Taichi runs with, or None before the first kernel launch."""
    return _started
