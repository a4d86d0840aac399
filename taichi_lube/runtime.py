"""The one owner of the Taichi runtime.

Everything in taichi_lube that launches a kernel calls :func:`ensure_init` first; nothing
else calls ``ti.init``. The runtime starts lazily on first use with float64 as the default
float type, the version check off and the offline kernel cache in a user cache folder.

Settings, in order of precedence: arguments of :func:`configure` (before the first kernel
launch, or it re-initialises Taichi), then environment variables

- ``TAICHI_LUBE_ARCH``: ``cpu`` (default), ``cuda``, ``vulkan``, ``metal`` or ``gpu``;
- ``TAICHI_LUBE_THREADS``: CPU thread count (default: all cores);
- ``TAICHI_LUBE_CACHE``: kernel cache folder (default ``$XDG_CACHE_HOME/taichi-lube/ticache``);
- ``TAICHI_LUBE_KERNEL_SOURCE=full``: Taichi's own source excerpts in kernel compile errors
  (default: file, line and function only; :func:`_short_source_info`).
"""

from __future__ import annotations

import contextlib
import io
import os
import threading
import weakref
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
        _before_restart()
        ti.reset()
        _start(cfg)


def _before_restart() -> None:
    """What must go while the program in force still lives: the launch contexts recorded by
    every :class:`PreparedLaunch`, and the garbage cycles holding Taichi objects made on it.
    Why: a launch context or a pack destroyed after ``ti.reset`` frees its memory through a
    program that is gone (or through the new one), and the new program's packs, at the same
    addresses, are freed with it: kernels then read another pack's arguments, or crash
    (tests/test_prepared_launch.py)."""
    import gc

    for launch in list(_PREPARED):
        launch._record = None
    gc.collect()


def _short_source_info() -> None:
    """Where a kernel's compile error points: file, line and function, without Taichi's excerpt.

    Why: Taichi 1.7 turns every kernel's Python into its IR afresh in each process, even when
    the compiled kernel comes from the offline cache, and for each AST node it formats the
    source line with a caret underline (``ASTTransformerContext.get_pos_info``, through
    ``textwrap``) in case that node fails to compile. That formatting is about 40% of the
    first solve's compile time in a new process. The one-line form keeps what an error
    message needs to find the node. ``TAICHI_LUBE_KERNEL_SOURCE=full`` keeps Taichi's."""
    if os.environ.get("TAICHI_LUBE_KERNEL_SOURCE", "").strip().lower() == "full":
        return
    try:
        from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
    except ImportError:         # another Taichi layout: leave it as it is
        return
    if getattr(ASTTransformerContext, "_taichi_lube_short", False) or not hasattr(ASTTransformerContext,
                                                                                   "get_pos_info"):
        return

    def get_pos_info(self, node):
        return f'File "{self.file}", line {node.lineno + self.lineno_offset}, in {self.func.func.__name__}:\n'

    ASTTransformerContext.get_pos_info = get_pos_info
    ASTTransformerContext._taichi_lube_short = True


def _freed_by_their_own_runtime() -> None:
    """Argument packs and ndarrays of an earlier runtime left alone when they are collected.

    Why: Taichi 1.7 frees an ``ArgPack``'s or an ``Ndarray``'s memory in its ``__del__``
    through the program in force *then*. One collected after a restart (``ti.init``,
    ``ti.reset``, :func:`configure`) hands the new program a pointer the old one freed with
    itself; the new program frees whatever now lives at that address, a live pack, whose
    kernels then read another pack's arrays or crash the process (tests/test_prepared_launch.py).
    Each object is tagged with the runtime it was made in, and one of an earlier runtime is
    left to the program that already freed it."""
    try:
        from taichi.lang import impl
        from taichi.lang._ndarray import ScalarNdarray
        from taichi.lang.argpack import ArgPack
    except ImportError:         # another Taichi layout: leave it as it is
        return
    for cls in (ArgPack, ScalarNdarray):       # the classes whose __del__ frees through the program
        if getattr(cls, "_taichi_lube_owned", False) or "__del__" not in vars(cls):
            continue

        def __init__(self, *args, _init=cls.__init__, **kwargs):
            self.__dict__["_taichi_lube_owner"] = impl.get_runtime()
            _init(self, *args, **kwargs)

        def __del__(self, _del=cls.__del__):
            owner = self.__dict__.get("_taichi_lube_owner")
            if owner is None or owner is impl.get_runtime():
                _del(self)

        cls.__init__, cls.__del__, cls._taichi_lube_owned = __init__, __del__, True


def _start(cfg: RuntimeConfig) -> None:
    global _started, _starts
    _short_source_info()
    _freed_by_their_own_runtime()
    kwargs = dict(
        arch=getattr(ti, cfg.arch),
        default_fp=ti.f64,
        default_ip=ti.i32,
        offline_cache=True,
        offline_cache_file_path=cfg.cache_dir,
        log_level=ti.WARN,
        enable_fallback=False,
        # IEEE arithmetic, not fast math: a ti.func inlined in two loops must give the same bits
        # in both, or a sweep's iterates would change with its blocks and so its threads; and
        # film.kernels._interior_run computes a fixed node's terms (aP may be 0) and discards them
        # with a select, which fast math's no-inf/no-NaN assumptions would make undefined
        fast_math=False,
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



class PreparedLaunch:
    """``kernel(*args)`` again and again on the same arrays and argument packs, without
    Taichi's per-call handling of them.

    Why: Taichi 1.7 spends about 0.3 ms of Python on each launch of a kernel that takes a
    ``Film`` pack (matching the template instance, checking and setting each array of the
    pack, building the returned vector), as long as a converged solve's sweeps on the engine
    cycle's grid, and the cycle launches its serial solve about 6,000 times a cycle. The
    first call goes through Taichi's own path and records the compiled kernel and the launch
    context that path filled. A later call whose arrays and packs are the same objects (a
    workspace's: they live as long as it does and are updated in place, so the pointers in
    the context stay right) and whose template arguments are equal only sets the scalar
    arguments on that context and launches it. Anything else (other arrays, a restarted
    runtime) takes Taichi's path and records afresh; a kernel whose signature or return this
    does not know always does. Returns what ``kernel(*args)`` returns, a vector as a tuple
    of its entries (tests/test_prepared_launch.py: the same results bit for bit).
    """

    def __init__(self, kernel):
        self.kernel = kernel
        self._record = None     # (generation, the arguments, compiled kernel, launch context)
        self._layout = _launch_layout(getattr(kernel, "_primal", None))
        _PREPARED.add(self)     # a restart drops the record first (_before_restart)

    def __call__(self, *args):
        lay, rec = self._layout, self._record
        if lay is None:
            return self.kernel(*args)
        if (rec is not None and rec[0] == generation()
                and all(args[i] is rec[1][i] for i in lay.objects)
                and all(args[i] == rec[1][i] for i in lay.templates)):
            ctx = rec[3]
            for i, index, setter in lay.scalars:
                getattr(ctx, setter)(index, args[i])
            from taichi.lang import impl

            rt = impl.get_runtime()
            rt.prog.launch_kernel(rec[2], ctx)
            if lay.ret is None:
                return None
            rt.sync()
            get, n = getattr(ctx, lay.ret[0]), lay.ret[1]
            return get((0,)) if n == 0 else tuple(get((0, k)) for k in range(n))
        return self._first(args)

    def _first(self, args):
        """Taichi's own launch, recording the compiled kernel and the context it filled."""
        import numpy as np
        from taichi.lang import impl

        lay = self._layout
        self._record = None
        if any(isinstance(args[i], np.ndarray) and not args[i].flags.c_contiguous for i in lay.objects):
            return self._entries(self.kernel(*args))    # Taichi copies such an array in and out each launch
        rt = impl.get_runtime()
        with _RECORDING:        # one recording at a time: it swaps the runtime's program
            recorder = rt.prog = _Recorder(rt.prog)
            try:
                out = self.kernel(*args)
            finally:
                rt.prog = recorder.prog
        if len(recorder.seen) == 1:     # another thread's launch in between: not this kernel's context alone
            self._record = (generation(), args, *recorder.seen[0])
        return self._entries(out)

    def _entries(self, out):
        """A returned vector as the tuple of its entries, as the recorded launch returns it."""
        ret = self._layout.ret
        if ret is not None and ret[1]:
            return tuple(out[k] for k in range(ret[1]))
        return out


class _Recorder:
    """The runtime's program, passing everything through and keeping each launch's (compiled
    kernel, launch context). A plain class, not one made per call: a class is a reference
    cycle, and the contexts it held would outlive a restart (``_before_restart``)."""

    def __init__(self, prog):
        self.prog, self.seen = prog, []

    def __getattr__(self, name):
        return getattr(self.prog, name)

    def launch_kernel(self, compiled, ctx):
        self.seen.append((compiled, ctx))
        return self.prog.launch_kernel(compiled, ctx)


_RECORDING = threading.Lock()
_PREPARED = weakref.WeakSet()


@dataclass(frozen=True)
class _Layout:
    """A kernel's arguments by kind (positions in the call): ``scalars`` (position, launch
    index, the context's setter), ``objects`` (arrays and packs), ``templates``; ``ret``
    (the context's getter, entries: 0 for a scalar) or None."""

    scalars: tuple
    objects: tuple
    templates: tuple
    ret: tuple | None


def _launch_layout(primal) -> _Layout | None:
    """The :class:`_Layout` of a Taichi kernel, or None where its signature or return has
    something :class:`PreparedLaunch` does not handle."""
    if primal is None:
        return None
    from taichi.lang.argpack import ArgPackType
    from taichi.lang.matrix import MatrixType
    from taichi.lang.util import cook_dtype
    from taichi.types import primitive_types as pt
    from taichi.types.annotations import template
    from taichi.types.ndarray_type import NdarrayType
    from taichi.types.utils import is_signed

    scalars, objects, templates, slot = [], [], [], 0
    for i, arg in enumerate(primal.arguments):
        anno = arg.annotation
        if isinstance(anno, template):
            templates.append(i)
            continue
        if id(anno) in pt.real_type_ids:
            scalars.append((i, (slot,), "set_arg_float"))
        elif id(anno) in pt.integer_type_ids:
            scalars.append((i, (slot,), "set_arg_int" if is_signed(cook_dtype(anno)) else "set_arg_uint"))
        elif isinstance(anno, (ArgPackType, NdarrayType)):
            objects.append(i)
        else:
            return None
        slot += 1
    ret = primal.return_type
    if ret is not None:
        if len(ret) != 1:
            return None
        r = ret[0]
        if id(r) in pt.real_type_ids:
            ret = ("get_struct_ret_float", 0)
        elif isinstance(r, MatrixType) and r.ndim == 1 and id(r.dtype) in pt.real_type_ids:
            ret = ("get_struct_ret_float", r.n)
        else:
            return None
    return _Layout(tuple(scalars), tuple(objects), tuple(templates), ret)
