"""A persistent cache of compiled XLA programs, so that a second run skips compilation (docs/cli.md,
"Compilation cache").

Most of the time of a short brdffit run is XLA compiling its programs: a model's fit program (start grid,
coarse Levenberg–Marquardt runs, polish; brdffit.fit.engine) takes 5–25 s to compile on the 2-core machine and
a fraction of that to run on a few materials. JAX can keep compiled executables on disk, keyed on the program,
the compile options and the jax/jaxlib versions, and load them instead of compiling again (JAX's "persistent
compilation cache"). The command line switches it on with `enable()`; `import brdffit` leaves JAX's
configuration alone (as for float64, brdffit.precision), so a library user calls `brdffit.compile_cache.enable()`
to get the same.

Where: the environment variable `BRDFFIT_COMPILE_CACHE` — a directory, or `off` (also `0`, `no`, `false`,
`none`) for no cache — else `$XDG_CACHE_HOME/brdffit/xla`, else `~/.cache/brdffit/xla`. A cache directory JAX
was already given (`JAX_COMPILATION_CACHE_DIR`, `jax.config`) is kept. Only programs that took at least
`MIN_COMPILE_SECONDS` to compile are stored, and the directory is held to `MAX_BYTES` (JAX evicts the least
recently used entries). A directory that cannot be created is no error: the run goes on without the cache.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import jax

#: Programs that compile faster than this are not written (reading a file is then no gain).
MIN_COMPILE_SECONDS = 0.5
#: Upper bound on the cache directory's size; JAX deletes the least recently used entries beyond it.
MAX_BYTES = 2 * 1024**3
_OFF = ("off", "0", "no", "false", "none")

_lock = threading.Lock()
_hits = 0
_listening = False


def default_dir() -> Path | None:
    """The cache directory `enable()` uses without an argument (None: the cache is switched off)."""
    env = os.environ.get("BRDFFIT_COMPILE_CACHE")
    if env is not None:
        return None if env.strip().lower() in _OFF or not env.strip() else Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "brdffit" / "xla"


def _count_hit(event: str, **_kwargs) -> None:
    global _hits
    if event == "/jax/compilation_cache/cache_hits":
        with _lock:
            _hits += 1


def hits() -> int:
    """How many compiled programs this process has loaded from the persistent cache so far."""
    return _hits


def enable(path: str | Path | None = None) -> Path | None:
    """Switch JAX's persistent compilation cache on at `path` (default: `default_dir()`); returns the directory
    in use, or None when the cache is off or the directory cannot be created. Call it before the first
    compilation; a cache directory already set in JAX's configuration is kept."""
    global _listening
    current = jax.config.jax_compilation_cache_dir
    if current:
        where = Path(current)
    else:
        where = Path(path).expanduser() if path is not None else default_dir()
        if where is None:
            return None
        try:
            where.mkdir(parents=True, exist_ok=True)
        except OSError:
            return None
        jax.config.update("jax_compilation_cache_dir", str(where))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
        try:
            import filelock  # noqa: F401  (JAX's eviction of old entries locks the directory with it)
        except ImportError:  # a partial install: the cache works, unbounded
            pass
        else:
            jax.config.update("jax_compilation_cache_max_size", MAX_BYTES)
    with _lock:
        if not _listening:
            jax.monitoring.register_event_listener(_count_hit)
            _listening = True
    return where
