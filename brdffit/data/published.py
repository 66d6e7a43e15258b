"""Published per-material BRDF fits in the `.fit` text format (as collected by the BBM project).

Sources: Ngan, Durand, Matusik 2005, "Experimental Analysis of BRDF Models" (7 models × the MERL materials,
`ngan_*.fit`); Löw et al. 2012 (`low_*.fit`); Bagher et al. 2012 (`bagher_sgd.fit`). One entry per line
(docs/formats.md); `#` starts a comment, blank lines are skipped:

    entry := NAME '=' call
    call  := IDENT '(' [arg {',' arg}] ')'
    arg   := call | IDENT '=' value            (positional calls, e.g. Aggregate(Lambertian(...), Model(...)))
    value := NUMBER | '[' [value {',' value}] ']' | call

The expected shape of an entry is `Aggregate(Lambertian(albedo = ...), Model(field = ..., ...))` or a bare
`Model(...)`. The text is tokenized and parsed by hand — never evaluated. `to_registry` maps the seven Ngan
model classes (docs/models.md) and Löw's four (docs/formats.md) onto registry names and parameter names, and
`fit_metric` says which error metric each fit was made with; other classes (Bagher's) are not mappable and are
reported, not refused.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from brdffit.errors import DataError

# ------------------------------------------------------------------------------------------------ mapping
# Ngan class -> (registry name, {published field -> our parameter}); "albedo" of the model is always ks and
# the Lambertian albedo kd (docs/models.md).
NGAN_CLASSES: dict[str, tuple[str, dict[str, str]]] = {
    "NganWard": ("ward", {"albedo": "ks", "roughness": "alpha"}),
    "NganWardDuer": ("ward-duer", {"albedo": "ks", "roughness": "alpha"}),
    "NganBlinnPhong": ("blinn-phong", {"albedo": "ks", "sharpness": "n"}),
    "NganLafortune": ("lafortune", {"albedo": "ks", "Cxy": "cxy", "Cz": "cz", "sharpness": "n"}),
    "NganCookTorrance": ("cook-torrance", {"albedo": "ks", "roughness": "m", "eta": "f0"}),
    "NganAshikhminShirley": (
        "ashikhmin-shirley",
        {"albedo": "ks", "sharpness": "n", "fresnelReflectance": "rs"},
    ),
    "NganHe": ("he", {"albedo": "ks", "roughness": "sigma", "autocorrelation": "tau", "eta": "eta"}),
}
RGB_PARAMS = ("kd", "ks", "A")

# Löw et al. 2012 classes (their supplemental fits as BBM defines them: include/bsdfmodel/low.h, lowsmooth.h;
# brdffit/models/low.py) -> (registry name, {published field -> our parameter}). No unit conversions: the
# fields mean the same in both (IORs are IORs; LowAshikhminShirley's `fresnelReflectance` is an IOR in BBM).
LOW_CLASSES: dict[str, tuple[str, dict[str, str]]] = {
    "LowSmooth": ("low-smooth", {"A": "A", "B": "B", "C": "C", "eta": "eta"}),
    "LowMicrofacetFit": ("low-microfacet", {"A": "A", "B": "B", "C": "C", "eta": "eta"}),
    "LowCookTorrance": ("low-cook-torrance", {"albedo": "ks", "roughness": "m", "eta": "eta"}),
    "LowAshikhminShirley": (
        "low-ashikhmin-shirley",
        {"albedo": "ks", "sharpness": "n", "fresnelReflectance": "eta"},
    ),
}
# Löw et al. 2012's two error metrics: E1 the cosine-weighted L2 of Ngan et al. (our "ngan"), E2 the
# cosine-weighted log error (our "low-e2", brdffit/metrics.py). A Löw file says which by its name: *_E1.fit
# or *_E2.fit.
LOW_FILE_METRICS = {"E1": "ngan", "E2": "low-e2"}
_LOW_FILE = re.compile(r"_(E[12])$")


# ------------------------------------------------------------------------------------------------- tokens
_TOKEN = re.compile(
    r"""\s*(?:
      (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
    | (?P<ident>[A-Za-z_][A-Za-z0-9_]*)
    | (?P<punct>[()\[\],=])
    | (?P<comment>\#.*)
    | (?P<bad>\S)
    )""",
    re.VERBOSE,
)
_ENTRY_NAME = re.compile(r"\s*(?P<name>[^\s=()\[\],#]+)\s*=")


@dataclass(frozen=True)
class _Tok:
    kind: str  # number | ident | punct | end
    text: str
    col: int  # 1-based column


def _tokenize(text: str, start: int, where: str) -> list[_Tok]:
    toks, pos = [], start
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:  # only trailing whitespace is left
            break
        kind = m.lastgroup
        if kind == "comment":
            break
        if kind == "bad":
            raise DataError(f"{where}:{m.start(kind) + 1}: unexpected character {m.group(kind)!r}")
        toks.append(_Tok(kind, m.group(kind), m.start(kind) + 1))
        pos = m.end()
    toks.append(_Tok("end", "end of line", len(text) + 1))
    return toks


@dataclass
class _Call:
    name: str
    args: list  # positional calls
    kwargs: dict  # name -> value (float | list | _Call)


class _Parser:
    """Recursive descent over the tokens of one entry; errors name file:line:column and what was expected."""

    def __init__(self, toks: list[_Tok], where: str):
        self.toks, self.i, self.where = toks, 0, where

    def peek(self) -> _Tok:
        return self.toks[self.i]

    def fail(self, expected: str):
        t = self.peek()
        found = t.text if t.kind == "end" else repr(t.text)
        raise DataError(f"{self.where}:{t.col}: expected {expected}, found {found}")

    def expect(self, text: str) -> _Tok:
        t = self.peek()
        if t.kind != "punct" or t.text != text:
            self.fail(repr(text))
        self.i += 1
        return t

    def call(self) -> _Call:
        t = self.peek()
        if t.kind != "ident":
            self.fail("a model name such as Aggregate(...)")
        self.i += 1
        node = _Call(t.text, [], {})
        self.expect("(")
        if self.peek().text != ")":
            while True:
                self.arg(node)
                if self.peek().text == ",":
                    self.i += 1
                    continue
                break
        self.expect(")")
        return node

    def arg(self, node: _Call):
        t = self.peek()
        if t.kind != "ident":
            self.fail("a field 'name = value' or a nested Model(...)")
        nxt = self.toks[self.i + 1]
        if nxt.text == "(":
            node.args.append(self.call())
            return
        if nxt.text != "=":
            self.i += 1
            self.fail("'=' or '(' after " + repr(t.text))
        if t.text in node.kwargs:
            raise DataError(f"{self.where}:{t.col}: field {t.text!r} given twice in {node.name}(...)")
        self.i += 2
        node.kwargs[t.text] = self.value()

    def value(self):
        t = self.peek()
        if t.kind == "number":
            self.i += 1
            return float(t.text)
        if t.text == "[":
            self.i += 1
            items = []
            if self.peek().text != "]":
                while True:
                    items.append(self.value())
                    if self.peek().text == ",":
                        self.i += 1
                        continue
                    break
            self.expect("]")
            return items
        if t.kind == "ident":
            return self.call()
        self.fail("a number, a [list] or a Model(...)")

    def done(self):
        if self.peek().kind != "end":
            self.fail("end of line")


# ---------------------------------------------------------------------------------------------- entries
@dataclass(frozen=True)
class PublishedFit:
    """One published fit: `model` is the class name (e.g. "NganWard"), `fields` its raw fields (float or
    nested lists of floats), `diffuse` the Lambertian albedo (None without a Lambertian term)."""

    material: str
    model: str
    fields: dict = field(hash=False)
    diffuse: float | list | None = field(hash=False)
    path: str = ""
    line: int = 0

    @property
    def where(self) -> str:
        return f"{self.path}:{self.line}"


def _entry(material: str, root: _Call, where: str) -> tuple[str, dict, object]:
    expected = "Aggregate(Lambertian(albedo = ...), Model(field = value, ...)) or Model(field = value, ...)"
    if root.name == "Aggregate":
        if root.kwargs or len(root.args) != 2 or root.args[0].name != "Lambertian":
            raise DataError(f"{where}: {material}: unexpected Aggregate contents; expected {expected}")
        lam, model = root.args
        if lam.args or set(lam.kwargs) != {"albedo"} or isinstance(lam.kwargs["albedo"], _Call):
            raise DataError(f"{where}: {material}: expected Lambertian(albedo = value)")
        diffuse = lam.kwargs["albedo"]
    else:
        model, diffuse = root, None
    if model.args or any(isinstance(v, _Call) for v in model.kwargs.values()):
        raise DataError(
            f"{where}: {material}: {model.name} takes fields 'name = value' only; expected {expected}"
        )
    if model.name in ("Aggregate", "Lambertian"):
        raise DataError(f"{where}: {material}: no specular model; expected {expected}")
    return model.name, model.kwargs, diffuse


def parse_fit_text(text: str, path: str = "<text>") -> list[PublishedFit]:
    """Parse `.fit` text; `path` names it in error messages (file:line:column: expected …, found …)."""
    fits: list[PublishedFit] = []
    first_line: dict[str, int] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        where = f"{path}:{lineno}"
        m = _ENTRY_NAME.match(line)
        if m is None:
            raise DataError(f"{where}: expected 'material-name = Aggregate(...)', found {stripped[:40]!r}")
        material = m.group("name")
        if material in first_line:
            raise DataError(f"{where}: material {material!r} already given at line {first_line[material]}")
        first_line[material] = lineno
        parser = _Parser(_tokenize(line, m.end(), where), where)
        root = parser.call()
        parser.done()
        model, fields, diffuse = _entry(material, root, where)
        fits.append(PublishedFit(material, model, fields, diffuse, path, lineno))
    return fits


def parse_fit_file(path) -> list[PublishedFit]:
    """All entries of a `.fit` file in file order; `DataError` (file:line, what was expected) if malformed."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(f"{path}: cannot read published fits ({e})") from None
    return parse_fit_text(text, str(path))


# ------------------------------------------------------------------------------------------ to registry
def _number_or_rgb(v, what: str, where: str, rgb: bool):
    if isinstance(v, float):
        return v
    if rgb and isinstance(v, list) and len(v) == 3 and all(isinstance(x, float) for x in v):
        return [float(x) for x in v]
    expected = "a number or [r, g, b]" if rgb else "a number"
    raise DataError(f"{where}: {what} is {v!r}; expected {expected}")


def fit_metric(fit: PublishedFit) -> str | None:
    """The metric a published fit was made with (a brdffit.metrics.METRICS name): "ngan" for Ngan et al.'s
    fits, "ngan" (E1) or "low-e2" (E2) for Löw et al.'s by the file name, None where the source does not state
    it (Bagher et al. 2012's) or for a class without a model."""
    if fit.model in NGAN_CLASSES:
        return "ngan"
    if fit.model in LOW_CLASSES:
        m = _LOW_FILE.search(Path(fit.path).stem)
        if m is None:
            raise DataError(
                f"{fit.where}: {fit.model} is a Löw et al. 2012 fit but the file name does not say its metric; "
                "expected a name ending in _E1.fit (Ngan's L2) or _E2.fit (Löw's log error)"
            )
        return LOW_FILE_METRICS[m.group(1)]
    return BAGHER_METRIC if fit.model == "Bagher" else None


def source_label(fit: PublishedFit) -> str:
    """The publication a fit comes from, as the report names it: "Ngan et al. 2005", "Löw et al. 2012 E1" /
    "Löw et al. 2012 E2" (by the metric of the file), "Bagher et al. 2012"; the file's stem for other classes."""
    if fit.model in NGAN_CLASSES:
        return "Ngan et al. 2005"
    if fit.model in LOW_CLASSES:
        return "Löw et al. 2012 " + ("E1" if fit_metric(fit) == "ngan" else "E2")
    if fit.model == "Bagher":
        return "Bagher et al. 2012"
    return Path(fit.path).stem


def to_registry(fit: PublishedFit) -> tuple[str, dict] | None:
    """(registry model name, params) for a published fit — params name -> float or [r, g, b], with `kd` from
    the Lambertian albedo (0 without one) — or None for a class that has no registry model. Ngan's and Löw's
    classes map through `NGAN_CLASSES` / `LOW_CLASSES`; others by their function in `CLASS_MAPPERS` (e.g.
    `bagher_to_registry`)."""
    mapper = CLASS_MAPPERS.get(fit.model)
    if mapper is not None:
        return mapper(fit)
    entry = NGAN_CLASSES.get(fit.model) or LOW_CLASSES.get(fit.model)
    if entry is None:
        return None
    name, names = entry
    missing = sorted(set(names) - set(fit.fields))
    extra = sorted(set(fit.fields) - set(names))
    if missing or extra:
        problem = (f"lacks {', '.join(missing)}" if missing else "") + (
            f"{'; ' if missing else ''}has unexpected {', '.join(extra)}" if extra else ""
        )
        raise DataError(f"{fit.where}: {fit.model} {problem}; expected fields {', '.join(names)}")
    params = {"kd": [0.0, 0.0, 0.0]}
    if fit.diffuse is not None:
        params["kd"] = _number_or_rgb(fit.diffuse, "Lambertian albedo", fit.where, rgb=True)
    for src, dst in names.items():
        params[dst] = _number_or_rgb(fit.fields[src], f"{fit.model} {src}", fit.where, rgb=dst in RGB_PARAMS)
    return name, params


class PublishedSet(dict):
    """dict (material, registry model name) -> params of the fits made with the Ngan metric (Ngan et al.'s,
    Löw's E1); `by_metric[metric]` is the same mapping per metric for every mapped fit ("ngan", "low-e2"),
    `sources[(material, model, metric)]` its file:line; `unmapped` lists the fits without a registry model."""

    def __init__(self):
        super().__init__()
        self.unmapped: list[PublishedFit] = []
        self.where: dict[tuple[str, str], str] = {}
        self.by_metric: dict[str, dict[tuple[str, str], dict]] = {}
        self.sources: dict[tuple[str, str, str], str] = {}
        self.labels: dict[tuple[str, str, str], str] = {}  # (material, model, metric) -> `source_label`


def load_published(directory) -> PublishedSet:
    """Every mappable fit of the `.fit` files in a directory (sorted by name): (material, model) -> params,
    per metric in `.by_metric`. Unmappable fits are listed in `.unmapped`; the same (material, model, metric)
    twice is a `DataError`."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DataError(f"{directory}: not a directory; expected a folder of published .fit files")
    files = sorted(directory.glob("*.fit"))
    if not files:
        raise DataError(f"{directory}: no .fit files; expected a folder of published .fit files")
    out = PublishedSet()
    for path in files:
        for fit in parse_fit_file(path):
            mapped = to_registry(fit)
            if mapped is None:
                out.unmapped.append(fit)
                continue
            key = (fit.material, mapped[0])
            metric = fit_metric(fit)
            table = out.by_metric.setdefault(metric, {})
            if key in table:
                raise DataError(
                    f"{fit.where}: {key[0]} / {key[1]} already given at {out.sources[key + (metric,)]}"
                )
            table[key] = mapped[1]
            out.sources[key + (metric,)] = fit.where
            out.labels[key + (metric,)] = source_label(fit)
            if metric == "ngan":
                out[key] = mapped[1]
                out.where[key] = fit.where
    return out


# ---------------------------------------------------------------------- Bagher et al. 2012 (bagher_sgd.fit)
# `Bagher(albedo, alpha, p, eta, K, Lambda, c, k, theta0)`, every field per channel ([r, g, b]) and eta the
# pair [[F0 r, g, b], [F1 r, g, b]] of Bagher's modified Schlick Fresnel (BBM include/bsdfmodel/bagher.h);
# our model is `sgd` (brdffit.models.sgd, docs/models.md "Models after Ngan", docs/formats.md).
BAGHER_FIELDS = ("albedo", "alpha", "p", "eta", "K", "Lambda", "c", "k", "theta0")
BAGHER_RGB = ("alpha", "p", "Lambda", "c", "k", "theta0")
# The error Bagher et al. minimised is not stated in bagher_sgd.fit (nor in BBM); it is recorded as unknown,
# and the comparison scores these fits with every metric (docs/formats.md).
BAGHER_METRIC: str | None = None


def _rgb3(v, what: str, where: str) -> list[float]:
    if isinstance(v, list) and len(v) == 3 and all(isinstance(x, float) for x in v):
        return [float(x) for x in v]
    raise DataError(f"{where}: {what} is {v!r}; expected [r, g, b]")


def bagher_to_registry(fit: PublishedFit) -> tuple[str, dict]:
    """('sgd', params) for a `Bagher(...)` fit: alpha, p, Lambda, c, k, theta0 by name; eta[0] -> F0,
    eta[1] -> F1; kd the Lambertian albedo. BBM's D is K·(unnormalised SGD) with K printed per channel; ours
    carries the exact normalisation K(α, p) (`brdffit.terms.ndf_after_ngan.sgd_norm`), so ks = albedo·K/K(α, p) makes
    ks·D the published product exactly (K/K(α, p) = 1 to the printed precision)."""
    import numpy as np

    from brdffit.terms.ndf_after_ngan import sgd_norm

    missing = sorted(set(BAGHER_FIELDS) - set(fit.fields))
    extra = sorted(set(fit.fields) - set(BAGHER_FIELDS))
    if missing or extra:
        parts = [f"lacks {', '.join(missing)}"] if missing else []
        parts += [f"has unexpected {', '.join(extra)}"] if extra else []
        problem = "; ".join(parts)
        raise DataError(f"{fit.where}: Bagher {problem}; expected fields {', '.join(BAGHER_FIELDS)}")
    eta = fit.fields["eta"]
    if not (isinstance(eta, list) and len(eta) == 2):
        raise DataError(f"{fit.where}: Bagher eta is {eta!r}; expected [[F0 r, g, b], [F1 r, g, b]]")
    params = {"kd": [0.0, 0.0, 0.0]}
    if fit.diffuse is not None:
        params["kd"] = _rgb3(fit.diffuse, "Lambertian albedo", fit.where)
    for name in BAGHER_RGB:
        params[name] = _rgb3(fit.fields[name], f"Bagher {name}", fit.where)
    params["F0"] = _rgb3(eta[0], "Bagher eta[0] (F0)", fit.where)
    params["F1"] = _rgb3(eta[1], "Bagher eta[1] (F1)", fit.where)
    albedo = np.asarray(_rgb3(fit.fields["albedo"], "Bagher albedo", fit.where))
    k_pub = np.asarray(_rgb3(fit.fields["K"], "Bagher K", fit.where))
    k_ours = np.asarray(sgd_norm(np.asarray(params["alpha"]), np.asarray(params["p"])))
    params["ks"] = [float(x) for x in albedo * k_pub / k_ours]
    return "sgd", params


CLASS_MAPPERS = {"Bagher": bagher_to_registry}
