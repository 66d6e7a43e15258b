"""Evaluate a small array function (a BRDF, a texture) on `V` vectors of scalars, component by component.

Models in the registry are written on (..., 3) arrays (docs/conventions.md). Inside the tracer, which works on one
ray at a time under `jax.vmap`, such arrays become (N, 3) arrays whose size-3 minor axis XLA's CPU backend
handles poorly (strided slices, small reductions, copies between fusions) — a model evaluation costs ~10×
the same arithmetic on separate (N,) arrays. `scalarize(fn, *vectors)` therefore traces `fn` once for a
single ray ((3,) inputs), and replays its jaxpr with every array held as a NumPy object array of scalar
values: elementwise primitives are applied per element, structural ones (broadcast, reshape, slice,
concatenate, reductions, small dot products, nested jit / custom-derivative calls) rearrange the
elements. The result is the same computation expressed on scalars, which vmap turns into plain (N,)
arithmetic. A function using any other primitive (host callbacks, gathers, control flow), or one whose
replay would exceed MAX_ELEMENTS per array or MAX_SCALAR_OPS in all, raises `NotScalarizable`, and the caller
evaluates it on arrays instead.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend.core import Literal

from brdffit.render.vec import V

F32 = jnp.float32

ELEMENTWISE = {
    "add", "sub", "mul", "div", "rem", "pow", "integer_pow", "max", "min", "neg", "sign", "floor", "ceil",
    "round", "abs", "exp", "exp2", "log", "log1p", "expm1", "tanh", "logistic", "sin", "cos", "tan", "asin",
    "acos", "atan", "atan2", "sinh", "cosh", "asinh", "acosh", "atanh", "sqrt", "rsqrt", "cbrt", "erf",
    "erfc", "erf_inv", "lgamma", "digamma", "is_finite", "nextafter", "select_n", "clamp",
    "convert_element_type", "eq", "ne", "lt", "le", "gt", "ge", "and", "or", "not", "xor", "shift_left",
    "shift_right_logical", "shift_right_arithmetic", "square", "copy", "copy_p", "stop_gradient",
    "reduce_precision", "population_count", "clz",
}  # fmt: skip
REDUCERS = {
    "reduce_sum": jax.lax.add,
    "reduce_max": jax.lax.max,
    "reduce_min": jax.lax.min,
    "reduce_prod": jax.lax.mul,
    "reduce_and": jax.lax.bitwise_and,
    "reduce_or": jax.lax.bitwise_or,
}


#: Largest intermediate array a replay takes on (per ray): a model that builds bigger ones (a table of Λ, a
#: quadrature) is evaluated on arrays instead, where its parameter-only parts are computed once per pass.
MAX_ELEMENTS = 512
#: Most scalar operations a replay may emit (per ray): the replay unrolls every array op into one op per element,
#: so a function whose arrays are small but many (GTR's 96-node Λ quadrature: ~11k scalar ops, against ≤ 350 for
#: every closed-form model in the registry) becomes a program XLA compiles for tens of seconds (24 s for an 8 × 8
#: render of microfacet:gtr:smith-correlated, 1 s on arrays); it is evaluated on arrays instead.
MAX_SCALAR_OPS = 2000


class NotScalarizable(Exception):
    """The function uses a primitive that `scalarize` does not replay."""


def _obj(a) -> np.ndarray:
    """An array -> object array of its 0-d elements: NumPy values for a constant, traced scalars (a[idx]) for a
    traced array (params that are inputs of the replay)."""
    a = a if isinstance(a, jax.core.Tracer) else np.asarray(a)
    out = np.empty(np.shape(a), dtype=object)
    for idx in np.ndindex(np.shape(a)):
        out[idx] = a[idx]
    return out


def _read(env, v):
    if isinstance(v, Literal):
        return _obj(v.val)
    return env[v]


def _elementwise(prim, args, params, budget):
    args = np.broadcast_arrays(*args)
    shape = args[0].shape
    budget[0] -= math.prod(shape)
    if budget[0] < 0:
        raise NotScalarizable(f"more than {MAX_SCALAR_OPS} scalar operations")
    out = np.empty(shape, dtype=object)
    for idx in np.ndindex(shape):
        out[idx] = prim.bind(*(a[idx] for a in args), **params)
    return out


def _reduce(op, a, axes):
    axes = tuple(sorted(axes))
    keep = [i for i in range(a.ndim) if i not in axes]
    moved = np.transpose(a, keep + list(axes))
    out_shape = moved.shape[: len(keep)]
    flat = moved.reshape(out_shape + (-1,))
    out = np.empty(out_shape, dtype=object)
    for idx in np.ndindex(out_shape):
        out[idx] = functools.reduce(op, list(flat[idx]))
    return out


def _dot_general(a, b, params):
    (lc, rc), (lb, rb) = params["dimension_numbers"]
    if lb or rb:
        raise NotScalarizable("dot_general with batch dimensions")
    return np.tensordot(a, b, axes=(tuple(lc), tuple(rc)))


def _eval(jaxpr, consts, args, budget=None):
    """Replay `jaxpr` on object arrays of scalars; `budget` ([scalar ops left], shared with nested calls) caps the
    replay's size (MAX_SCALAR_OPS)."""
    budget = [MAX_SCALAR_OPS] if budget is None else budget
    env = {}
    for v, c in zip(jaxpr.constvars, consts, strict=True):
        env[v] = _obj(c)
    for v, a in zip(jaxpr.invars, args, strict=True):
        env[v] = a
    for eqn in jaxpr.eqns:
        name = eqn.primitive.name
        if any(math.prod(getattr(v.aval, "shape", ())) > MAX_ELEMENTS for v in eqn.outvars):
            raise NotScalarizable(f"{name} makes an array of more than {MAX_ELEMENTS} elements")
        ins = [_read(env, v) for v in eqn.invars]
        p = eqn.params
        if name in ELEMENTWISE:
            outs = [_elementwise(eqn.primitive, ins, p, budget)]
        elif name in REDUCERS:
            outs = [_reduce(REDUCERS[name], ins[0], p["axes"])]
        elif name == "broadcast_in_dim":
            a = ins[0]
            shape = tuple(p["shape"])
            dims = tuple(p["broadcast_dimensions"])
            tmp = [1] * len(shape)
            for src, dst in enumerate(dims):
                tmp[dst] = a.shape[src]
            outs = [np.broadcast_to(a.reshape(tmp), shape).copy()]
        elif name == "reshape":
            outs = [ins[0].reshape(tuple(p["new_sizes"]))]
        elif name == "squeeze":
            outs = [np.squeeze(ins[0], axis=tuple(p["dimensions"]))]
        elif name == "expand_dims":
            outs = [np.expand_dims(ins[0], tuple(p["dimensions"]))]
        elif name == "slice":
            strides = p["strides"] or (1,) * ins[0].ndim
            sl = tuple(
                slice(s, e, st)
                for s, e, st in zip(p["start_indices"], p["limit_indices"], strides, strict=True)
            )
            outs = [ins[0][sl]]
        elif name == "concatenate":
            outs = [np.concatenate(ins, axis=p["dimension"])]
        elif name == "split":
            idx = np.cumsum(p["sizes"])[:-1]
            outs = np.split(ins[0], idx, axis=p["axis"])
        elif name == "transpose":
            outs = [np.transpose(ins[0], p["permutation"])]
        elif name == "rev":
            a = ins[0]
            for d in p["dimensions"]:
                a = np.flip(a, d)
            outs = [a]
        elif name == "iota":
            shape = tuple(p["shape"])
            vals = np.broadcast_to(
                np.arange(shape[p["dimension"]]).reshape(
                    [shape[p["dimension"]] if i == p["dimension"] else 1 for i in range(len(shape))]
                ),
                shape,
            ).astype(p["dtype"])
            outs = [_obj(vals)]
        elif name == "dot_general":
            outs = [_dot_general(ins[0], ins[1], p)]
        elif name in ("pjit", "jit", "closed_call", "core_call", "remat", "checkpoint"):
            cj = p.get("jaxpr") or p.get("call_jaxpr")
            if hasattr(cj, "jaxpr"):
                outs = _eval(cj.jaxpr, cj.consts, ins, budget)
            else:
                outs = _eval(cj, [], ins, budget)
        elif name in ("custom_jvp_call", "custom_vjp_call", "custom_vjp_call_jaxpr"):
            cj = p.get("call_jaxpr") or p.get("fun_jaxpr")
            outs = _eval(cj.jaxpr, cj.consts, ins[len(ins) - len(cj.jaxpr.invars) :], budget)
        else:
            raise NotScalarizable(f"primitive {name!r}")
        for v, o in zip(eqn.outvars, outs, strict=True):
            env[v] = o
    return [_read(env, v) for v in jaxpr.outvars]


def _as_scalar(x):
    return jnp.asarray(x, F32) if isinstance(x, np.generic | np.ndarray | float | int) else x.astype(F32)


def params_spec(params):
    """(treedef, leaf specs) of a params pytree: the part of a trace that does not depend on its values."""
    leaves, tree = jax.tree_util.tree_flatten(params)
    return tree, tuple(jax.ShapeDtypeStruct(jnp.shape(x), jnp.result_type(x)) for x in leaves)


@functools.lru_cache(maxsize=256)
def _trace(fn, n_args, tree=None, leaf_specs=()):
    spec = [jax.ShapeDtypeStruct((3,), F32)] * n_args
    if tree is None:
        return jax.make_jaxpr(fn)(*spec)

    def flat(*args):
        return fn(jax.tree_util.tree_unflatten(tree, args[: len(leaf_specs)]), *args[len(leaf_specs) :])

    return jax.make_jaxpr(flat)(*leaf_specs, *spec)


def scalarize(fn, *vectors: V, params=None) -> V:
    """fn((3,) arrays...) -> (3,) evaluated on `V` vectors of scalars; returns a `V` (float32).

    With `params` (a pytree of arrays, concrete or traced), fn is called as fn(params, *vectors): the trace
    depends only on the params' structure and shapes, so one trace serves every value (they are inputs of the
    replay, not constants baked into it)."""
    if params is None:
        closed = _trace(fn, len(vectors))
        leaves = []
    else:
        tree, specs = params_spec(params)
        closed = _trace(fn, len(vectors), tree, specs)
        leaves = [_obj(x) for x in jax.tree_util.tree_leaves(params)]
    args = []
    for v in vectors:
        a = np.empty((3,), dtype=object)
        a[0], a[1], a[2] = v.x, v.y, v.z
        args.append(a)
    (out,) = _eval(closed.jaxpr, closed.consts, leaves + args)
    out = np.broadcast_to(out, (3,))
    return V(*(_as_scalar(out[i]) for i in range(3)))


def scalarizable(fn, n_args: int = 2, params=None) -> bool:
    """Whether `scalarize` can replay fn (tried on concrete inputs; fn(params, ...) when params is given)."""
    try:
        z = V(F32(0.3), F32(0.1), F32(0.9))
        scalarize(fn, *([z] * n_args), params=params)
        return True
    except NotScalarizable:
        return False
