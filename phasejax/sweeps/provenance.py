"""What made a dataset: versions of the stack, the resolved job config, the seed."""

from __future__ import annotations

import json
import platform
from importlib.metadata import PackageNotFoundError, version


def _version(package: str) -> str:
    try:
        return version(package)
    except PackageNotFoundError:
        return "not installed"


def provenance(job) -> dict:
    """Dataset attributes that say how to make the same arrays again. The model is its
    name or spec string as the job gives it (`model`); a user's model class (docs/models.md)
    adds its source file and the file's sha256 (`model_file`, `model_sha256`)."""
    from ..config import resolved
    from ..models.loading import is_model_spec, model_source

    config = resolved(job)
    seed = config.get("initial_conditions", {}).get("seed")
    return {**search_engine(job.mapping.solver),
        "phasejax_version": _version("phasejax"), "jax_version": _version("jax"),
        "diffrax_version": _version("diffrax"), "numpy_version": _version("numpy"),
        "python_version": platform.python_version(),
        "config": json.dumps(config, sort_keys=True), "seed": -1 if seed is None else int(seed),
        "job_name": job.name, "model": job.model, **(model_source(job.model) if is_model_spec(job.model) else {}),
    }


def search_engine(solver) -> dict:
    """How the attractor search integrated (a job's `mapping.solver`): `search_engine` the
    method, and its step (`search_dt`, fixed-step methods) or its step control
    (`search_rtol`, `search_atol` and the first step `search_first_step`: the embedded
    pair's, docs/attractors.md, "Adaptive steps")."""
    if solver.fixed_step:
        return {"search_engine": solver.method, "search_dt": float(solver.dt)}
    return {"search_engine": solver.method, "search_rtol": float(solver.rtol), "search_atol": float(solver.atol),
            "search_first_step": float(solver.dt)}


def resume_fingerprint(job) -> dict:
    """What determines a job's arrays beyond its config (the config is compared field by field):
    the phasejax version, and the model's source for a model class (docs/models.md): its
    file's sha256, whether it was given as a file or as an importable module. A resume
    compares them and refuses when one changed, so that no store holds rows of two models."""
    from ..models.loading import is_model_spec, model_source

    out = {"phasejax_version": _version("phasejax")}
    if is_model_spec(job.model):
        out["model_sha256"] = model_source(job.model)["model_sha256"]
    return out
