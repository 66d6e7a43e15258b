"""The full-set decrement stop (`brdffit.fit.engine.FULL_SET_DTOL`, docs/fitting.md "Termination") on or off,
one process per setting: NBRDF fits with the default `FitConfig()`, seconds, LM steps and Ngan error of each,
written to OUT.json. The first material of each model compiles (its seconds include that). Alternate the two
settings (off, on, off, on) so that the machine's drift falls on both:

    python benchmarks/stop_rule.py off|on OUT.json MODEL:material,material,... [MODEL:...]

e.g. `he:alum-bronze,blue-acrylic,gold-metallic-paint,orange-paint,red-fabric,chrome,white-diffuse-bball`.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def main(argv):
    import brdffit
    from brdffit.data import SHARED_DATA_MISSING, shared_data_dir
    from brdffit.data.sources import load_materials
    from brdffit.fit import engine

    brdffit.enable_x64()
    if len(argv) < 3 or argv[0] not in ("on", "off"):
        raise SystemExit("usage: stop_rule.py off|on OUT.json MODEL:material,... [MODEL:...]")
    setting, out_path, specs = argv[0], argv[1], argv[2:]
    shared = shared_data_dir()
    if shared is None:
        raise SystemExit(SHARED_DATA_MISSING)
    if setting == "off":
        engine.FULL_SET_DTOL = None  # read when the fitter is traced: before the first fit
    res = {}
    for spec in specs:
        model, mats = spec.split(":")
        for i, name in enumerate(mats.split(",")):
            mat = load_materials(str(shared / "merl_nbrdf" / f"{name}.h5"))[0]
            t = time.perf_counter()
            r = engine.fit_material(mat, model)
            dt = time.perf_counter() - t
            res[f"{model}/{name}"] = dict(t=dt, err=r.error, it=int(r.iterations), first=i == 0)
            print(setting, model, name, f"{dt:.2f} s", r.error, r.iterations, flush=True)
            Path(out_path).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
