"""The benchmark scripts refer only to brdffit names that exist.

The scripts in benchmarks/ are run by hand, not by the suite, so a rename inside brdffit breaks them
silently. benchmarks/he_speed.py's fit table used `engine._SPACES` and `engine._he_space` for weeks after
both had gone. This test parses every script (it imports none of them) and resolves, against the installed
brdffit:
- each `from brdffit.X import name`;
- each attribute read through a name bound to a brdffit module or class (`engine.FULL_SET_DTOL`,
  `he.SPACE`, `brdffit.fit.engine.projection`).
"""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("*.py"))


def _is_brdffit(module: str | None) -> bool:
    return module is not None and (module == "brdffit" or module.startswith("brdffit."))


def _member(module, name: str):
    """module.name, or the submodule module.name, or a KeyError."""
    if hasattr(module, name):
        return getattr(module, name)
    try:
        return importlib.import_module(f"{module.__name__}.{name}")
    except ModuleNotFoundError:
        raise KeyError(name) from None


def unresolved(source: str) -> list[str]:
    """'line N: what' for every brdffit reference of a script's source that does not resolve."""
    tree = ast.parse(source)
    bound: dict[str, object] = {}  # local name -> brdffit module or class it is bound to
    problems = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if _is_brdffit(alias.name):
                    mod = importlib.import_module(alias.name)
                    if alias.asname:
                        bound[alias.asname] = mod
                    else:
                        bound["brdffit"] = importlib.import_module("brdffit")
        elif isinstance(node, ast.ImportFrom) and _is_brdffit(node.module) and node.level == 0:
            mod = importlib.import_module(node.module)
            for alias in node.names:
                try:
                    obj = _member(mod, alias.name)
                except KeyError:
                    problems.append(f"line {node.lineno}: from {node.module} import {alias.name}: no such name")
                    continue
                if inspect.ismodule(obj) or inspect.isclass(obj):
                    bound[alias.asname or alias.name] = obj

    def resolve(node):
        if isinstance(node, ast.Name):
            return bound.get(node.id)
        if isinstance(node, ast.Attribute):
            owner = resolve(node.value)
            if owner is None:
                return None
            try:
                obj = _member(owner, node.attr) if inspect.ismodule(owner) else getattr(owner, node.attr)
            except (KeyError, AttributeError):
                name = getattr(owner, "__name__", repr(owner))
                problems.append(f"line {node.lineno}: {name}.{node.attr}: no such attribute")
                return None
            return obj if inspect.ismodule(obj) or inspect.isclass(obj) else None
        return None

    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
            resolve(node)
    return sorted(set(problems))


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_benchmark_references_resolve(script):
    assert unresolved(script.read_text()) == []


def test_a_stale_reference_is_found():
    """The check finds the two kinds of stale reference: a removed name imported, and a removed attribute read."""
    source = (
        "from brdffit.fit import engine\n"
        "from brdffit.models import he, no_such_name\n"
        "engine._SPACES['x'] = engine.projection\n"
        "y = he.SPACE.params, he.NO_SUCH\n"
        "import brdffit.fit.solver as S\n"
        "S.DampedGaussNewton.step, S.DampedGaussNewton.no_such_method\n"
    )
    assert unresolved(source) == [
        "line 2: from brdffit.models import no_such_name: no such name",
        "line 3: brdffit.fit.engine._SPACES: no such attribute",
        "line 4: brdffit.models.he.NO_SUCH: no such attribute",
        "line 6: DampedGaussNewton.no_such_method: no such attribute",
    ]


def test_compile_time_measures_a_fit_program():
    """benchmarks/compile_time.py lowers and compiles the engine's batch fit program (the cheapest model's, on
    quick sets): both stages take time, the program has StableHLO lines and fusions, and Lambert's has no while
    loop (no shape params: no LM run, only the albedos' NNLS)."""
    import importlib.util

    from brdffit.fit import FitConfig

    spec = importlib.util.spec_from_file_location("compile_time", BENCHMARKS / "compile_time.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    lower, comp, lines, whiles, fusions = mod.compile_costs(
        "lambert", FitConfig(coarse_stride=(4, 8, 16), full_stride=(2, 4, 8)))
    assert lower > 0 and comp > 0 and lines > 100 and fusions > 0 and whiles == 0
